# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0

"""Build script of the spa_gripper ament_python package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'spa_gripper'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + package_name + '/config/moveit', glob('config/moveit/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*')),
        ('share/' + package_name + '/description/urdf', glob('description/urdf/*.xacro')),
        ('share/' + package_name + '/description/srdf', glob('description/srdf/*.xacro')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='spa_gripper maintainers',
    maintainer_email='maintainers@spa-gripper.org',
    description='Model-based control of a two-finger soft pneumatic gripper.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'model_report = spa_gripper.tools.model_report:main',
            'sim_plant = spa_gripper.nodes.sim_plant:main',
            'controller = spa_gripper.nodes.controller:main',
            'sim_demo = spa_gripper.tools.sim_demo:main',
            'sensor_driver = spa_gripper.nodes.sensor_driver:main',
            'device_emulator = spa_gripper.tools.device_emulator:main',
            'firmware_bench = spa_gripper.tools.firmware_bench:main',
            'calibrate_flex = spa_gripper.tools.calibrate_flex:main',
            'coordinator = spa_gripper.nodes.coordinator:main',
            'bringup = spa_gripper.tools.bringup:main',
            'gripper_container = spa_gripper.tools.gripper_container:main',
            'identify = spa_gripper.tools.identify:main',
            'robust_check = spa_gripper.tools.robust_check:main',
            'reproduce_paper = spa_gripper.tools.reproduce_paper:main',
            'record = spa_gripper.nodes.record:main',
        ],
    },
)
