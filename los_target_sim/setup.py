from glob import glob

from setuptools import find_packages, setup

package_name = 'los_target_sim'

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
        'Target motion models and noisy range-bearing sensors (pure core; ROS nodes wrap it).'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_clock = los_target_sim.sim_clock_node:main',
            'target_sim = los_target_sim.target_sim_node:main',
            'range_sensor = los_target_sim.range_sensor_node:main',
        ],
    },
)
