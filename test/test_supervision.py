# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""A controller's supervision: freshness, the reported state, the watchdog (ROS-free)."""

import pytest
from spa_gripper.core.grasp.states import ControllerState
from spa_gripper.core.grasp.supervision import (
    CheckVerdict, LoopSupervisor, SampleAction, SampleVerdict, StallDeferral)

WINDOW = 0.05   # 5 periods at 100 Hz
PERIOD = 0.025  # half the window


def _fresh(now: float = 1.0) -> LoopSupervisor:
    watch = LoopSupervisor(WINDOW, PERIOD)
    watch.pressure(now)
    assert watch.sample(now, pumps_stopped=False) == SampleVerdict(SampleAction.STEP, True)
    return watch


def test_a_sample_waits_for_a_fresh_pressure():
    watch = LoopSupervisor(WINDOW, PERIOD)
    assert watch.sample(1.0, False).action is SampleAction.WAIT   # no pressure yet
    watch.pressure(1.0)
    assert watch.sample(1.0 + WINDOW + 0.001, False).action is SampleAction.WAIT
    assert watch.stale and watch.state is ControllerState.STARTING


def test_the_first_fresh_sample_resumes_and_the_next_steps():
    watch = _fresh()
    watch.pressure(1.01)
    assert watch.sample(1.01, False) == SampleVerdict(SampleAction.STEP, False)
    assert watch.stepped(unreachable=False) is ControllerState.RUNNING
    assert watch.stepped(unreachable=True) is ControllerState.TARGET_UNREACHABLE


def test_a_stopped_gripper_holds_at_zero_and_still_counts_as_fresh():
    watch = _fresh()
    watch.pressure(1.01)
    assert watch.sample(1.01, pumps_stopped=True).action is SampleAction.HOLD_AT_ZERO
    assert watch.check(1.02) is CheckVerdict.FRESH


def test_measurements_go_stale_once_and_stay_stale_until_a_fresh_sample():
    watch = _fresh()
    times = [1.0 + 0.02 * k for k in range(1, 6)]   # ages 20, 40, 60, 80, 100 ms
    verdicts = [watch.check(t) for t in times]
    assert verdicts[:2] == [CheckVerdict.FRESH, CheckVerdict.FRESH]   # inside the window
    assert verdicts[2:] == [CheckVerdict.WENT_STALE, CheckVerdict.STILL_STALE,
                            CheckVerdict.STILL_STALE]
    assert watch.stale and watch.stale_events == 1
    watch.pressure(1.12)
    assert watch.sample(1.12, False) == SampleVerdict(SampleAction.STEP, True)
    assert watch.check(1.13) is CheckVerdict.FRESH


def test_a_late_check_is_deferred_once_in_a_row():
    # The process itself was held up for 0.2 s: the samples queued behind the check are
    # read first; a process that is always late still judges every other check.
    watch = _fresh()
    assert watch.check(1.0 + PERIOD) is CheckVerdict.FRESH
    assert watch.check(1.0 + PERIOD + 0.2) is CheckVerdict.DEFERRED
    assert watch.check(1.0 + 2 * PERIOD + 0.2 + 0.2) is CheckVerdict.WENT_STALE
    assert watch.own_stalls == 1


def test_enter_says_whether_the_state_changed():
    watch = LoopSupervisor(WINDOW, PERIOD)
    assert not watch.enter(ControllerState.STARTING)
    assert watch.enter(ControllerState.RUNNING)
    assert not watch.enter(ControllerState.RUNNING)
    assert watch.state is ControllerState.RUNNING


@pytest.mark.parametrize('window, period', [(0.0, 0.01), (0.05, -1.0), (float('nan'), 0.01)])
def test_bad_windows_are_refused(window, period):
    with pytest.raises(ValueError):
        LoopSupervisor(window, period)


def test_a_late_tick_defers_the_judgement_for_the_recovery():
    stalls = StallDeferral(stall_gap=0.05, recovery=0.1)
    assert stalls.tick(0.00) and stalls.tick(0.01)
    assert not stalls.tick(0.41)              # held up 0.4 s
    assert not any(stalls.tick(t) for t in (0.42, 0.46, 0.50))
    assert stalls.tick(0.52)                  # the recovery has passed
    assert (stalls.stalls, stalls.deferrals) == (1, 1)
    assert stalls.longest_stall == pytest.approx(0.4)


def test_a_loop_always_late_still_judges_every_other_tick():
    stalls = StallDeferral(stall_gap=0.05)
    verdicts = [stalls.tick(0.1 * k) for k in range(6)]
    assert verdicts == [True, False, True, False, True, False]
    assert (stalls.stalls, stalls.deferrals) == (5, 3)


def test_a_stall_deferral_refuses_a_meaningless_gap():
    with pytest.raises(ValueError, match='stall_gap'):
        StallDeferral(stall_gap=0.0)
    with pytest.raises(ValueError, match='recovery'):
        StallDeferral(stall_gap=0.05, recovery=-1.0)
