# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The coordinator's common move on its paced clock (core/grasp/motion.py)."""

import math

import pytest
from spa_gripper.core.control.shaped_move import ShapedMove
from spa_gripper.core.control.trajectory import ReferencePoint, SmoothMove
from spa_gripper.core.grasp.motion import SEPTIC_PEAK_SPEED_RATIO, SynchronizedMotion
from spa_gripper.core.model.pump import PumpGain

LAG_START, LAG_STOP = math.radians(2.0), math.radians(6.0)


@pytest.fixture
def motion(designs, pump):
    d = designs['design1']
    return SynchronizedMotion(d.bending(), PumpGain(pump, d.chamber_volume),
                              0.9 * d.safe_pressure, d.max_angle, LAG_START, LAG_STOP, True)


def test_fingers_that_keep_up_run_the_clock_at_full_pace_to_the_goal(motion, pump):
    motion.plan(ReferencePoint(0.0), math.radians(60.0), 0.8 * pump.max_motor_speed,
                shaped=True)
    assert isinstance(motion.move, ShapedMove) and motion.direction == 1.0
    t = 0.0
    while not motion.finished:
        on_the_reference = motion.sample().position
        point, pace = motion.advance([on_the_reference, on_the_reference], 0.01, t)
        t += 0.01
        assert pace == 1.0 and motion.paused_since is None
    assert motion.time == pytest.approx(motion.move.duration, abs=0.011)
    assert point.position == pytest.approx(math.radians(60.0), abs=1e-6)
    assert motion.mark_done(t) == t and motion.mark_done(t + 1.0) == t


def test_the_slowest_free_finger_holds_the_clock_and_the_wait_is_timed(motion, pump):
    motion.plan(ReferencePoint(0.0), math.radians(60.0), 0.8 * pump.max_motor_speed,
                shaped=True)
    for k in range(20):
        motion.advance([motion.sample().position] * 2, 0.01, 0.01 * k)
    before = motion.time
    behind = motion.sample().position - 1.5 * LAG_STOP
    point, pace = motion.advance([motion.sample().position, behind], 0.01, 1.0)
    assert pace == 0.0 and motion.time == before
    assert point.velocity == 0.0 and point.acceleration == 0.0
    assert motion.paused_since == 1.0
    assert not motion.waiting_longer_than(2.0, 3.0)
    motion.advance([motion.sample().position, behind], 0.01, 4.5)
    assert motion.waiting_longer_than(4.5, 3.0)
    motion.advance([motion.sample().position] * 2, 0.01, 4.6)   # caught up: it runs again
    assert motion.paused_since is None and motion.time > before


def test_an_opening_stays_inside_the_angle_range_and_a_grasp_speed_bounds_the_move(
        motion, pump):
    motion.plan(ReferencePoint(math.radians(40.0)), 0.0, 0.8 * pump.max_motor_speed,
                min_pressure=-math.inf, shaped=True)
    assert motion.direction == -1.0
    t = 0.0
    while not motion.finished:
        point, _ = motion.advance([motion.sample().position] * 2, 0.01, t)
        t += 0.01
        assert 0.0 <= point.position <= motion.max_angle
    # An approach at 0.3 rad/s peak: a smooth move no shorter than the speed allows.
    motion.plan(ReferencePoint(0.0), math.radians(60.0), 0.6 * pump.max_motor_speed,
                max_speed=0.3)
    assert isinstance(motion.move, SmoothMove)
    assert motion.move.duration >= SEPTIC_PEAK_SPEED_RATIO * math.radians(60.0) / 0.3 - 1e-9
    assert motion.time == 0.0 and motion.done_time is None
    motion.stop()
    assert motion.move is None
