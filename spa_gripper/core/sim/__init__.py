# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Simulation: the plant, sensors, objects, the firmware model, closed loops, grasp trials."""
