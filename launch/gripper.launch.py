# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Bring up the gripper with a full ROS 2 install: ``ros2 launch spa_gripper gripper.launch.py``.

A thin mirror of the tested ``bringup`` executable (spa_gripper/tools/bringup.py):
arguments sim (true|false), design (design1..design4), port, namespace, seed,
object (simulated, '' for none) and object_offset (m), prefix (of the joint and frame
names, as the robot description's macro gives it), params_file (a ros__parameters
file for every node after the preset, e.g. identify's output; default: none), autostart
(true|false: the managed sensor_driver configures and activates itself, or waits for a
lifecycle manager; separate processes only), and composed (true|false): every node in
one ``gripper_container`` process, as ``bringup --composed`` (the container builds the
nodes bringup would start).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    """Sim plant or serial driver, two controllers and the coordinator."""
    sim = LaunchConfiguration('sim')
    design = LaunchConfiguration('design')
    port = LaunchConfiguration('port')
    namespace = LaunchConfiguration('namespace')
    seed = LaunchConfiguration('seed')
    params_file = LaunchConfiguration('params_file')
    naming = {'prefix': ParameterValue(LaunchConfiguration('prefix'), value_type=str)}
    composed = LaunchConfiguration('composed')
    separate = PythonExpression(["'", sim, "' == 'true' and '", composed, "' != 'true'"])
    hardware_separate = PythonExpression(["'", sim, "' != 'true' and '", composed,
                                          "' != 'true'"])
    config = os.path.join(get_package_share_directory('spa_gripper'), 'config')
    hardware_yaml = os.path.join(config, 'hardware.yaml')
    common = {'design_preset': design}
    # bringup's --object/--object-offset, only when an object is named.
    object_arguments = [PythonExpression(
        ["'--object=' + '", LaunchConfiguration('object'), "' if '",
         LaunchConfiguration('object'), "' else '--object-offset=0.0'"]),
        PythonExpression(["'--object-offset=' + '", LaunchConfiguration('object_offset'),
                          "' if '", LaunchConfiguration('object'),
                          "' else '--object-offset=0.0'"])]
    nodes = [
        Node(package='spa_gripper', executable='sim_plant', namespace=namespace,
             parameters=[common, naming, {
                 'seed': seed,
                 'object': ParameterValue(LaunchConfiguration('object'), value_type=str),
                 'object_offset': ParameterValue(LaunchConfiguration('object_offset'),
                                                 value_type=float)}, params_file],
             condition=IfCondition(separate)),
        Node(package='spa_gripper', executable='sensor_driver', namespace=namespace,
             parameters=[hardware_yaml, naming,
                         {'port': port, 'autostart': LaunchConfiguration('autostart')},
                         params_file],
             condition=IfCondition(hardware_separate)),
        Node(package='spa_gripper', executable='coordinator', namespace=namespace,
             parameters=[common, naming, params_file], condition=UnlessCondition(composed)),
        # No name, namespace or parameters here: the container gives each node its own.
        Node(package='spa_gripper', executable='gripper_container', output='screen',
             arguments=[PythonExpression(["'--sim' if '", sim, "' == 'true' else '--hardware'"]),
                        '--design', design, '--port', port, '--namespace',
                        PythonExpression(["'/' + '", namespace, "'.lstrip('/')"]),
                        '--seed', seed, '--params-file', params_file,
                        PythonExpression(["'--prefix=' + '", LaunchConfiguration('prefix'), "'"]),
                        *object_arguments],
             condition=IfCondition(composed)),
    ]
    for finger in ('left', 'right'):
        nodes.append(Node(package='spa_gripper', executable='controller',
                          name=f'controller_{finger}', namespace=namespace,
                          parameters=[common, naming, {'finger': finger}, params_file],
                          condition=UnlessCondition(composed)))
    return LaunchDescription([
        DeclareLaunchArgument('sim', default_value='true'),
        DeclareLaunchArgument('design', default_value='design1'),
        DeclareLaunchArgument('port', default_value='/dev/ttyACM0'),
        DeclareLaunchArgument('namespace', default_value='spa_gripper'),
        DeclareLaunchArgument('seed', default_value='0'),
        DeclareLaunchArgument('object', default_value='',
                              description='simulated object: tomato, strawberry, egg, sponge'),
        DeclareLaunchArgument('object_offset', default_value='0.0',
                              description='object offset toward the right finger, m'),
        DeclareLaunchArgument('prefix', default_value='',
                              description='prefix of every joint and frame name (e.g. left_)'),
        DeclareLaunchArgument('params_file', default_value=os.path.join(config,
                                                                        'no_overrides.yaml'),
                              description='ros__parameters file for every node'),
        DeclareLaunchArgument('composed', default_value='false'),
        DeclareLaunchArgument('autostart', default_value='true'),
        *nodes,
    ])
