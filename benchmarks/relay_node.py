#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The latency floor: a bare rclpy relay with the controller's topics, QoS and message sizes.

Subscribes ``joint_states`` and ``left/pressure`` (``qos_profile_sensor_data``, as the
controller does) and publishes one pump command (sensor_msgs/JointState, stamped with the
sample) on ``left/pump_command`` (reliable, depth 10) per ``joint_states`` once a pressure
has arrived.  No control, no timers.
Spins the executor ``SPA_GRIPPER_EXECUTOR`` names (``single``: rclpy's SingleThreadedExecutor,
the default here; ``events``: rclpy.experimental.EventsExecutor), always with a timeout:
EventsExecutor's ``spin()`` polls at 100 % of a core and never returns to the interpreter,
so SIGINT would be ignored (see spa_gripper.nodes.common.make_executor).
"""

import os


import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import FluidPressure, JointState


class Relay(Node):
    """Subscribe, publish: nothing else."""

    def __init__(self) -> None:
        super().__init__('relay', namespace='/spa_gripper')
        self.pressure = None
        self.pub = self.create_publisher(
            JointState, 'left/pump_command',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(JointState, 'joint_states', self._on_joints,
                                 qos_profile_sensor_data)
        self.create_subscription(FluidPressure, 'left/pressure', self._on_pressure,
                                 qos_profile_sensor_data)

    def _on_pressure(self, msg: FluidPressure) -> None:
        self.pressure = msg.fluid_pressure

    def _on_joints(self, msg: JointState) -> None:
        if self.pressure is not None:
            # The controller's message: the motor speed (here the echoed angle) answering
            # the sample's stamp.
            self.pub.publish(JointState(header=msg.header, name=['left_pump_motor'],
                                        velocity=[msg.position[0]]))


def main() -> None:
    """Run the relay (the Jazzy main idiom)."""
    rclpy.init()
    node = None
    try:
        node = Relay()
        if os.environ.get('SPA_GRIPPER_EXECUTOR', 'single') == 'events':
            from rclpy.experimental import EventsExecutor
            executor = EventsExecutor()
        else:
            executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
