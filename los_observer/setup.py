from glob import glob

from setuptools import find_packages, setup

package_name = 'los_observer'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='LOS tracking maintainers',
    maintainer_email='maintainers@los-tracking.invalid',
    description=(
        'Observer: local EKFs, cross-covariance, scalar-weighted fusion, n-step predictor, '
        'LOS guidance law and the offline simulator.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'los_offline_sim = los_observer.simulation.cli:main',
            'observer = los_observer.observer.node:main',
            'los_graph = los_observer.bringup.launcher:main',
            'group_host = los_observer.bringup.group_host:main',
            'los_bag_report = los_observer.evaluation.bag_report:main',
            'los_evaluate = los_observer.evaluation.cli:main',
            'los_sweep = los_observer.evaluation.sweep_cli:main',
            'los_bench_observer = los_observer.benchmarks.observer_bench:main',
            'los_bench_latency = los_observer.benchmarks.latency_bench:main',
            'los_bench_rate = los_observer.benchmarks.rate_bench:main',
            'los_bench_scale = los_observer.benchmarks.scale_bench:main',
        ],
    },
)
