# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
ROS-free core of spa_gripper: physics, control, plant and framing.

Nothing in this package imports rclpy, so every piece is unit-testable
without a ROS graph.
"""
