from glob import glob

from setuptools import find_packages, setup

package_name = 'los_robot_sim'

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
        'Robot kinematics (paper eq. 27) with optional turn-rate limit '
        '(pure core; ROS nodes wrap it).'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'command_link = los_robot_sim.command_link_node:main',
            'robot_sim = los_robot_sim.robot_sim_node:main',
        ],
    },
)
