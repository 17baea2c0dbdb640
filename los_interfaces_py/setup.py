from glob import glob

from setuptools import find_packages, setup

package_name = 'los_interfaces_py'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'los_interfaces_py': ['scenarios/*.yaml', 'dds/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/scenarios', glob('los_interfaces_py/scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='LOS tracking maintainers',
    maintainer_email='maintainers@los-tracking.invalid',
    description=(
        'Shared contract of the LOS tracking graph: scenario files and loader, '
        'measurement convention, topic table and message conversions.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = los_interfaces_py.recorder_node:main',
            'player = los_interfaces_py.player_node:main',
            'los_bag = los_interfaces_py.bag_cli:main',
            'los_scenario = los_interfaces_py.scenario_cli:main',
        ],
    },
)
