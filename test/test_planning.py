# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""How a move is planned, clocked and replanned (core/control/planning.py)."""

import math

import numpy as np
import pytest
from spa_gripper.core.control import planning
from spa_gripper.core.control.planning import (
    pace_for_lag, PacedClock, PLAN_CEILING_SHARE, plan_reference_move, ReplanReason,
    ReplanSupervision, swings_past)
from spa_gripper.core.control.shaped_move import ShapedMove
from spa_gripper.core.control.trajectory import feedforward_pressure, ReferencePoint, SmoothMove
from spa_gripper.core.model.pump import PumpGain

START, STOP = math.radians(1.0), math.radians(3.0)


def test_the_pace_is_full_below_the_start_lag_none_beyond_the_stop_and_linear_between():
    assert pace_for_lag(-1.0, START, STOP) == 1.0
    assert pace_for_lag(START, START, STOP) == 1.0
    assert pace_for_lag(0.5 * (START + STOP), START, STOP) == pytest.approx(0.5)
    assert pace_for_lag(STOP, START, STOP) == 0.0
    assert pace_for_lag(10.0, START, STOP) == 0.0


def test_a_paced_clock_runs_slows_stops_and_never_passes_its_end():
    clock = PacedClock(START, STOP)
    assert clock.advance(0.0, 0.1) == 1.0 and clock.time == pytest.approx(0.1)
    assert clock.advance(0.5 * (START + STOP), 0.1) == pytest.approx(0.5)
    assert clock.time == pytest.approx(0.15)
    assert clock.advance(STOP, 5.0) == 0.0 and clock.time == pytest.approx(0.15)
    clock.advance(0.0, 5.0, end=1.0)
    assert clock.time == 1.0
    clock.restart()
    assert clock.time == 0.0


def _peak_pressure(model, move) -> float:
    if isinstance(move, ShapedMove):
        return float(np.max(move.pressure))
    grid = np.linspace(move.t0, move.t0 + move.duration, 400)
    return max(feedforward_pressure(model, move.sample(t))[0] for t in grid)


@pytest.fixture
def finger(designs, pump):
    d = designs['design1']
    return d.bending(), PumpGain(pump, d.chamber_volume), 0.95 * d.safe_pressure, \
        0.9 * pump.max_motor_speed


def test_a_reference_move_is_shaped_where_one_fits_inside_the_ceiling_share(finger):
    model, gain, ceiling, speed = finger
    move = plan_reference_move(model, 0.0, ReferencePoint(0.0), math.radians(60.0),
                               ceiling=ceiling, full_speed=speed, pump_gain=gain, shaped=True)
    assert isinstance(move, ShapedMove)
    assert _peak_pressure(model, move) <= PLAN_CEILING_SHARE * ceiling * (1.0 + 1e-9)
    assert move.sample(move.duration + 1.0).position == pytest.approx(math.radians(60.0))


def test_a_smooth_move_keeps_its_own_ceiling_share(finger):
    model, gain, ceiling, speed = finger
    for share in (PLAN_CEILING_SHARE, 1.0, 0.6):
        move = plan_reference_move(model, 0.0, ReferencePoint(0.0), math.radians(60.0),
                                   ceiling=ceiling, full_speed=speed, pump_gain=gain,
                                   shaped=False, smooth_ceiling_share=share)
        assert isinstance(move, SmoothMove)
        assert _peak_pressure(model, move) <= share * ceiling * 1.01


def test_the_effective_pressure_plan_scales_the_ceiling_by_the_gain_ratio(finger):
    # A finger found 20 % weak: planned in effective pressure 0.8 P, its ceiling is 0.8 of
    # the true one, and the move slows rather than asking for more.
    model, gain, ceiling, speed = finger
    nominal = plan_reference_move(model, 0.0, ReferencePoint(0.0), math.radians(60.0),
                                  ceiling=ceiling, full_speed=speed, pump_gain=gain,
                                  shaped=True)
    weak = plan_reference_move(model, 0.0, ReferencePoint(0.0), math.radians(60.0),
                               ceiling=ceiling, full_speed=speed, pump_gain=gain, shaped=True,
                               ratio=0.8)
    assert _peak_pressure(model, weak) <= 0.8 * PLAN_CEILING_SHARE * ceiling * (1.0 + 1e-9)
    assert weak.duration >= nominal.duration


def test_a_target_beyond_the_ceiling_is_refused_only_when_asked(finger):
    model, gain, ceiling, speed = finger
    beyond = 1.1 * PLAN_CEILING_SHARE * ceiling * model.static_gain
    assert plan_reference_move(model, 0.0, ReferencePoint(0.0), beyond, ceiling=ceiling,
                               full_speed=speed, pump_gain=gain, shaped=True,
                               refuse_out_of_reach=True) is None
    move = plan_reference_move(model, 0.0, ReferencePoint(0.0), beyond, ceiling=ceiling,
                               full_speed=speed, pump_gain=gain, shaped=True)
    assert isinstance(move, SmoothMove)


def test_swinging_past_is_leaving_the_span_by_more_than_the_margin():
    angles = np.array([0.0, 0.5, 1.0])
    assert not swings_past(angles, 0.0, 1.0)
    assert not swings_past(angles + 0.5 * planning.SWING_MARGIN, 0.0, 1.0)
    assert swings_past(angles + 2.0 * planning.SWING_MARGIN, 0.0, 1.0)
    assert swings_past(angles - 2.0 * planning.SWING_MARGIN, 1.0, 0.0)


def test_a_move_is_replanned_once_for_a_slow_motor_and_only_early():
    replans = ReplanSupervision()
    replans.adopted(None, 0.9, np.array([1e3, 2e3, 1e3]), 0.1)
    assert replans.due(0.1, 1.0, 0.9, 1.0, 50e3, True) is None
    assert replans.due(0.1, 1.0, 0.75, 1.0, 50e3, True) is ReplanReason.SLOW_MOTOR
    assert replans.due(planning.REPLAN_BEFORE, 1.0, 0.75, 1.0, 50e3, True) is None
    replans.adopted(ReplanReason.SLOW_MOTOR, 0.75, np.array([1e3, 2e3, 1e3]), 0.1)
    assert replans.due(0.1, 1.0, 0.5, 1.0, 50e3, True) is None   # once a move
    replans.adopted(None, 0.75, np.array([1e3]), 0.1)             # a new move: again
    assert replans.due(0.0, 1.0, 0.5, 1.0, 50e3, True) is ReplanReason.SLOW_MOTOR


def test_a_move_asking_beyond_the_learnt_ceiling_is_replanned_once_for_a_weak_finger():
    ceiling = 50e3
    limit = (1.0 + planning.WEAK_FINGER_MARGIN) * PLAN_CEILING_SHARE * ceiling
    replans = ReplanSupervision()
    replans.adopted(None, 0.9, np.array([0.8 * limit, 1.0, 1.0]), 0.1)
    assert replans.due(0.0, 1.0, 0.9, 1.0, ceiling, True) is None
    # The gain learnt since puts the effective ceiling lower: the same peak is too much.
    assert replans.due(0.0, 1.0, 0.9, 0.7, ceiling, True) is ReplanReason.WEAK_FINGER
    assert replans.due(0.0, 1.0, 0.9, 0.7, ceiling, False) is None   # no gain adaptation
    # Past the peak (the rest of the move asks little): nothing to replan.
    assert replans.due(0.15, 1.0, 0.9, 0.7, ceiling, True) is None
    replans.adopted(ReplanReason.WEAK_FINGER, 0.9, np.array([0.8 * limit]), 0.1)
    assert replans.due(0.0, 1.0, 0.9, 0.7, ceiling, True) is None


def test_replans_that_swing_past_are_given_up_after_the_last_attempt():
    replans = ReplanSupervision()
    replans.adopted(None, 0.9, np.array([1.0]), 0.1)
    for _ in range(planning.MAX_REPLAN_ATTEMPTS - 1):
        replans.refused(ReplanReason.SLOW_MOTOR)
        assert replans.due(0.0, 1.0, 0.5, 1.0, 50e3, True) is ReplanReason.SLOW_MOTOR
    replans.refused(ReplanReason.SLOW_MOTOR)
    assert replans.due(0.0, 1.0, 0.5, 1.0, 50e3, True) is None
