# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Control: LQI gains, estimator, finger controller, baselines, trajectories, robustness."""
