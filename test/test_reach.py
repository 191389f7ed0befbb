# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The reach monitor: a target out of reach under the ceiling, judged per target."""

import math

from spa_gripper.core.control.reach import (
    PINNED_SHARE, ReachMonitor, UNREACHABLE_AFTER, UNREACHABLE_MARGIN)

CEILING = 100e3
TARGET = math.radians(60.0)
SHORT = TARGET - 3.0 * UNREACHABLE_MARGIN


def _pinned(monitor: ReachMonitor, seconds: float, theta: float = SHORT, t0: float = 0.0,
            pressure: float = CEILING) -> float:
    t = t0
    while t <= t0 + seconds + 1e-9:
        monitor.judge(TARGET, 0.0, theta, pressure, CEILING, t)
        t += 0.01
    return t


def test_a_finger_pinned_short_of_a_resting_target_is_reported_after_the_wait():
    monitor = ReachMonitor()
    monitor.aim(TARGET)
    _pinned(monitor, 0.9 * UNREACHABLE_AFTER)
    assert monitor.unreachable is None
    _pinned(monitor, 0.2 * UNREACHABLE_AFTER, t0=0.9 * UNREACHABLE_AFTER)
    assert monitor.unreachable == SHORT


def test_below_the_pinned_share_or_on_a_moving_reference_it_is_only_slow():
    monitor = ReachMonitor()
    monitor.aim(TARGET)
    _pinned(monitor, 2.0 * UNREACHABLE_AFTER, pressure=0.95 * PINNED_SHARE * CEILING)
    assert monitor.unreachable is None
    for k in range(300):
        monitor.judge(TARGET, 0.1, SHORT, CEILING, CEILING, 0.01 * k)
    assert monitor.unreachable is None


def test_the_verdict_lasts_until_the_finger_arrives_or_the_target_changes():
    monitor = ReachMonitor()
    monitor.aim(TARGET)
    t = _pinned(monitor, 1.5 * UNREACHABLE_AFTER)
    monitor.aim(TARGET)   # the same target again (a stream repeating its point)
    monitor.judge(TARGET, 0.0, SHORT, 0.5 * CEILING, CEILING, t)   # pressure let off
    assert monitor.unreachable == SHORT
    monitor.judge(TARGET, 0.0, TARGET, CEILING, CEILING, t + 0.01)   # got there after all
    assert monitor.unreachable is None
    _pinned(monitor, 1.5 * UNREACHABLE_AFTER, t0=t)
    monitor.aim(TARGET - math.radians(10.0))
    assert monitor.unreachable is None
    monitor.aim(None)
    assert monitor.unreachable is None
