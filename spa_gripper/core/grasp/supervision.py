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
the check): it is deferred once instead of judged on them.  ROS-free: the node feeds it
times and publishes what it decides.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional

from spa_gripper.core.grasp.states import ControllerState

__all__ = ['CheckVerdict', 'LoopSupervisor', 'SampleAction', 'SampleVerdict']

OWN_STALL_FACTOR = 2.0
"""A check more than this many check periods after the last one means the process was held up."""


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
        self.own_stalls = 0               # checks deferred because they came late
        self._last_check: Optional[float] = None
        self._deferred = False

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
        late = self._last_check is not None and \
            now - self._last_check > OWN_STALL_FACTOR * self.check_period
        self._last_check = now
        if late and not self._deferred:
            # Once in a row: a process that is always late still judges every other check.
            self.own_stalls += 1
            self._deferred = True
            return CheckVerdict.DEFERRED
        self._deferred = False
        if now - self.measure_time <= self.stale_window:
            return CheckVerdict.FRESH
        if self.stale:
            return CheckVerdict.STILL_STALE
        self.stale = True
        self.stale_events += 1
        return CheckVerdict.WENT_STALE
