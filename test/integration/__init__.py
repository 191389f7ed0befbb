# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Integration tests: installed executables as processes, DDS on loopback."""
