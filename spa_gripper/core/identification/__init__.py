# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Identification: records, bags, damping fits, subspace models, synthetic data, step runs."""
