# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Thin rclpy nodes of spa_gripper: parameters in, frozen config to the core, messages out."""
