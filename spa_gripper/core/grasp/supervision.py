# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
A controller's supervision: are its measurements fresh, and which state does it report.

The controller node runs one control step per fresh sample; :class:`LoopSupervisor` says,
per sample, whether to step, to hold the pump at zero (the gripper is in FAULT or STOPPED)
or to wait (no fresh pressure to pair the angle with), and, per watchdog check, whether
the measurements have gone stale.  It keeps the state the node publishes
(:class:`~spa_gripper.core.grasp.states.ControllerState`).  A check that comes late means
the process itself was held up (the samples that came meanwhile are still queued behind
the check): it is deferred once instead of judged on them (:class:`StallDeferral`, which
the coordinator's loop uses too).  ROS-free: the node feeds it times and publishes what it
decides.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional

from spa_gripper.core.grasp.states import ControllerState

__all__ = ['CheckVerdict', 'LoopSupervisor', 'SampleAction', 'SampleVerdict', 'StallDeferral']

OWN_STALL_FACTOR = 2.0
"""A check more than this many check periods after the last one means the process was held up."""


class StallDeferral:
    """
    Whether a periodic loop may judge the ages of what it receives, tick by tick.

    A tick that comes more than ``stall_gap`` after the previous one means the loop itself
    was held up: what arrived meanwhile is still queued behind it, so ages say nothing yet
    about the senders.  The judgement then waits ``recovery`` s (0: only this tick), once in
    a row: a loop that is always late still judges every other tick.

    Parameters
    ----------
    stall_gap : float
        A gap between ticks longer than this is a stall of the loop, s.
    recovery : float
        How long the judgement waits after a stall, s.

    """

    def __init__(self, stall_gap: float, recovery: float = 0.0) -> None:
        if not (stall_gap > 0.0 and recovery >= 0.0):
            raise ValueError(f'stall_gap must be positive and recovery not negative, got '
                             f'{stall_gap} and {recovery}')
        self.stall_gap = stall_gap
        self.recovery = recovery
        self.stalls = 0                 # ticks that came late
        self.deferrals = 0              # judgements deferred
        self.longest_stall = 0.0        # the longest gap between ticks, s
        self._last: Optional[float] = None
        self._deferred = False
        self._judge_from = -math.inf

    def tick(self, now: float) -> bool:
        """Take a tick at ``now`` (s); return whether ages may be judged at it."""
        gap = 0.0 if self._last is None else now - self._last
        self._last = now
        late = gap > self.stall_gap
        if late:
            self.stalls += 1
            self.longest_stall = max(self.longest_stall, gap)
        if late and not self._deferred:
            self.deferrals += 1
            self._deferred = True
            self._judge_from = now + self.recovery
            return False
        if now >= self._judge_from:
            self._deferred = False
        return now >= self._judge_from


class SampleAction(enum.Enum):
    """What to do with one angle sample."""

    WAIT = 'wait'
    """No fresh pressure to pair it with: nothing is commanded."""
    HOLD_AT_ZERO = 'hold at zero'
    """The gripper holds the pumps at zero (FAULT or STOPPED): command zero."""
    STEP = 'step'
    """Run a control step and command its output."""


@dataclass(frozen=True)
class SampleVerdict:
    """
    The supervisor's answer to one sample.

    Attributes
    ----------
    action : SampleAction
        What to do with it.
    resumed : bool
        The first fresh sample after a stale spell (or the first of all): the controller's
        estimation restarts before it is used.

    """

    action: SampleAction
    resumed: bool = False


class CheckVerdict(enum.Enum):
    """The outcome of one watchdog check."""

    FRESH = 'fresh'
    """Measurements younger than the stale window."""
    DEFERRED = 'deferred'
    """The check itself came late (the process was held up): judged at the next one."""
    WENT_STALE = 'went stale'
    """The measurements have just gone stale: command zero (a stale event)."""
    STILL_STALE = 'still stale'
    """Still stale: command zero again."""


class LoopSupervisor:
    """
    Freshness and the reported state of one controller.

    Parameters
    ----------
    stale_window : float
        Measurements older than this are stale, s.
    check_period : float
        Period of the watchdog check, s.

    """

    def __init__(self, stale_window: float, check_period: float) -> None:
        if not (stale_window > 0.0 and check_period > 0.0):
            raise ValueError('stale_window and check_period must be positive, got '
                             f'{stale_window} and {check_period}')
        self.stale_window = stale_window
        self.check_period = check_period
        self.state = ControllerState.STARTING
        self.stale = True                 # no fresh measurement yet
        self.measure_time = -math.inf     # the last sample that was used, s
        self.pressure_time = -math.inf    # the last pressure, s
        self.stale_events = 0             # times the measurements went stale
        self._stalls = StallDeferral(OWN_STALL_FACTOR * check_period)

    @property
    def own_stalls(self) -> int:
        """Return how many checks were deferred because they came late."""
        return self._stalls.deferrals

    def enter(self, state: ControllerState) -> bool:
        """Take ``state`` as the one reported; return whether it changed."""
        changed = state != self.state
        self.state = state
        return changed

    def pressure(self, now: float) -> None:
        """Note a pressure measurement at ``now`` (s)."""
        self.pressure_time = now

    def sample(self, now: float, pumps_stopped: bool) -> SampleVerdict:
        """
        Judge an angle sample that arrived at ``now`` (s).

        Parameters
        ----------
        now : float
            Arrival time, s.
        pumps_stopped : bool
            Whether the gripper holds the pumps at zero (FAULT, STOPPED).

        """
        if now - self.pressure_time > self.stale_window:
            return SampleVerdict(SampleAction.WAIT)
        resumed, self.stale = self.stale, False
        self.measure_time = now
        if pumps_stopped:
            return SampleVerdict(SampleAction.HOLD_AT_ZERO, resumed)
        return SampleVerdict(SampleAction.STEP, resumed)

    def stepped(self, unreachable: bool) -> ControllerState:
        """Return the state after a control step: RUNNING, or TARGET_UNREACHABLE."""
        return ControllerState.TARGET_UNREACHABLE if unreachable else ControllerState.RUNNING

    def check(self, now: float) -> CheckVerdict:
        """Run the watchdog check at ``now`` (s)."""
        if not self._stalls.tick(now):
            return CheckVerdict.DEFERRED
        if now - self.measure_time <= self.stale_window:
            return CheckVerdict.FRESH
        if self.stale:
            return CheckVerdict.STILL_STALE
        self.stale = True
        self.stale_events += 1
        return CheckVerdict.WENT_STALE
