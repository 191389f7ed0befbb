# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The physical model: units, the finger, the pump, the full system, presets."""
