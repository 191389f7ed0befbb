# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The hardware link: the serial protocol, the host side of the link, calibration."""
