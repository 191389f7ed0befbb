# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Grasping: the coordinator, contact detection, the public states."""
