# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Readiness: fresh measurements, running controllers, references heard (ROS-free)."""

import pytest

from spa_gripper.core.grasp.health import GripperHealth
from spa_gripper.core.grasp.states import ControllerState

STALE, GRACE, TIMEOUT = 0.05, 0.5, 0.3


def _running(t: float = 1.0) -> GripperHealth:
    health = GripperHealth(('left', 'right'), STALE, GRACE, TIMEOUT)
    for f in ('left', 'right'):
        health.controller_report(f, ControllerState.RUNNING, 0.0)
        health.controller_output(f, t)
        health.measured(f, t)
    return health


def test_start_up_waits_for_each_missing_piece_by_name():
    health = GripperHealth(('left', 'right'), STALE, GRACE, TIMEOUT)
    assert health.waiting_for(0.0) == [
        'left controller (no report yet)', 'left measurements',
        'right controller (no report yet)', 'right measurements']
    health = _running()
    health.reference_listeners('right', 0)
    assert health.waiting_for(1.0) == ['right controller to receive right/reference']
    health.reference_listeners('right', 1)
    assert health.waiting_for(1.0) == []


def test_a_short_spell_can_be_waited_out_and_a_long_one_refuses():
    health = _running()
    health.controller_report('left', ControllerState.STALE, 1.0)
    for f in ('left', 'right'):
        health.measured(f, 1.1)
    lasting, transient = health.readiness_problems(1.1)
    assert lasting == [] and transient == ['left controller STALE']
    assert abs(health.grace_left(1.1) - 0.4) < 1e-9
    for f in ('left', 'right'):
        health.controller_output(f, 1.55)
        health.measured(f, 1.6)
    lasting, _ = health.readiness_problems(1.6)
    assert lasting == ['left controller STALE for 0.60 s']


def test_stale_measurements_within_the_grace_are_a_spell_beyond_it_a_refusal():
    health = _running()
    assert health.fresh(1.04) and not health.fresh(1.06)
    assert health.readiness_problems(1.2)[1] == ['no fresh measurements from left for 0.20 s',
                                                 'no fresh measurements from right for 0.20 s']
    lasting, _ = health.readiness_problems(1.6)
    assert 'no fresh measurements from left for 0.60 s' in lasting


def test_a_silent_controller_is_not_responding_and_held_at_zero_is_tolerated_when_asked():
    health = _running()
    assert health.controller_problems(1.4, tolerate_held=False) == [
        'left controller not responding: no pump command for 0.40 s',
        'right controller not responding: no pump command for 0.40 s']
    health = _running()
    health.controller_report('left', ControllerState.HELD_AT_ZERO, 1.0)
    assert health.controller_problems(1.0, tolerate_held=True, immediate=True) == []
    assert health.controller_problems(1.0, tolerate_held=False, immediate=True) == [
        'left controller HELD_AT_ZERO']


def test_at_rest_a_controller_spell_has_the_longer_rest_grace_but_a_crash_does_not():
    health = GripperHealth(('left', 'right'), STALE, GRACE, TIMEOUT, rest_grace=1.5)
    for f in ('left', 'right'):
        health.controller_report(f, ControllerState.RUNNING, 0.0)
    health.controller_report('left', ControllerState.STALE, 1.0)
    for t in (1.6, 2.4):
        for f in ('left', 'right'):
            health.controller_output(f, t)
            health.measured(f, t)
        problems = health.controller_problems(t, tolerate_held=False)
        at_rest = health.controller_problems(t, tolerate_held=False, at_rest=True)
        assert problems == [f'left controller STALE for {t - 1.0:.2f} s']
        assert at_rest == ([] if t < 2.5 else problems)
    assert abs(health.grace_left(2.4, at_rest=True) - 0.1) < 1e-9


def test_at_rest_a_silent_controller_has_the_rest_grace_and_a_request_waits_it_out():
    # A publisher held up by a joining participant (Fast DDS's shared-memory port check
    # under LOCALHOST) is silent as long as a crashed one: at rest neither faults before
    # rest_grace; while an operation runs, after controller_timeout.
    health = GripperHealth(('left', 'right'), STALE, GRACE, TIMEOUT, rest_grace=1.5)
    for f in ('left', 'right'):
        health.controller_report(f, ControllerState.RUNNING, 0.0)
        health.controller_output(f, 1.0)
        health.measured(f, 1.6)
    health.controller_output('right', 1.6)
    assert health.controller_problems(1.6, tolerate_held=False) == [
        'left controller not responding: no pump command for 0.60 s']
    assert health.controller_problems(1.6, tolerate_held=False, at_rest=True) == []
    lasting, transient = health.readiness_problems(1.6, at_rest=True)
    assert lasting == [] and transient == [
        'left controller not responding: no pump command for 0.60 s']
    assert health.grace_left(1.6, at_rest=True) == pytest.approx(0.9)
    assert health.grace_left(1.6) == 0.0
    # Past rest_grace it is a fault at rest too, and a request is refused.
    health.measured('left', 2.6)
    assert health.controller_problems(2.6, tolerate_held=False, at_rest=True) == [
        'left controller not responding: no pump command for 1.60 s']
    assert health.readiness_problems(2.6, at_rest=True)[0] == [
        'left controller not responding: no pump command for 1.60 s']
