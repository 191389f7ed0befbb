# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The step metrics of the fast simulation (core/sim/closed_loop.py)."""

import math

import pytest
from spa_gripper.core.sim.closed_loop import settling_time


def test_settling_time_definition():
    t = [0.0, 0.1, 0.2, 0.3, 0.4]
    assert settling_time(t, [0.0, 0.5, 1.1, 0.99, 1.0], 1.0) == pytest.approx(0.3)
    assert settling_time(t, [1.0] * 5, 1.0) == 0.0
    assert settling_time(t, [0.0, 1.0, 1.0, 1.0, 0.5], 1.0) == math.inf
