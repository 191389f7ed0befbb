# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Smooth moves and their planning under the limits (core/control/trajectory.py)."""

import math

import numpy as np
import pytest
from spa_gripper.core.control.trajectory import (
    feedforward_pressure, plan_move, ReferencePoint, SmoothMove)


def test_smooth_move_boundary_conditions():
    start = ReferencePoint(0.2, 0.5, -1.0, 3.0)
    move = SmoothMove.between(1.0, 2.0, start, 1.2)
    s0 = move.sample(1.0)
    assert (s0.position, s0.velocity, s0.acceleration, s0.jerk) == pytest.approx(
        (0.2, 0.5, -1.0, 3.0))
    s1 = move.sample(3.0 - 1e-9)
    assert (s1.position, s1.velocity, s1.acceleration) == pytest.approx((1.2, 0, 0), abs=1e-6)
    assert move.sample(10.0).position == pytest.approx(1.2)


def test_plan_respects_its_limits(designs, pump):
    bending = designs['design1'].bending()
    move = plan_move(bending, 0.0, ReferencePoint(0.0), math.pi / 2, 80e3, 60e3)
    for t in np.linspace(0.0, move.duration, 200):
        p, p_dot = feedforward_pressure(bending, move.sample(t))
        assert -1e3 <= p <= 80e3 * 1.01
        assert abs(p_dot) <= 60e3 * 1.01
