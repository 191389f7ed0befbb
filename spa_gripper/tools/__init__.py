# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Command-line tools of spa_gripper."""
