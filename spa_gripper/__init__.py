# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Model-based control of a two-finger soft pneumatic gripper (ROS 2 Jazzy)."""

__version__ = '0.1.0'
