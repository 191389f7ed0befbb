# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Is the gripper ready: measurements fresh, both controllers running and hearing references.

:class:`GripperHealth` keeps, per finger, when it was last measured, what its controller
reports and when it last commanded its pump, and answers the coordinator's questions: what
it still waits for at start-up, what stops a request now (a lasting problem, or a spell
shorter than ``controller_grace`` that a request may wait out), and what faults a running
operation.  ROS-free; the coordinator feeds it and decides.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Dict, List, Optional, Sequence, Tuple

from spa_gripper.core.grasp.states import ControllerState

__all__ = ['FingerHealth', 'GripperHealth']


@dataclass
class FingerHealth:
    """What one finger's measurements and controller last showed."""

    stamp: float = -math.inf                 # last measurement, s
    controller: Optional[ControllerState] = None
    controller_since: float = -math.inf      # since when its state is what it is, s
    output_stamp: float = -math.inf          # last pump command seen, s
    listening: bool = True                   # the controller receives our references


class GripperHealth:
    """
    Freshness and controller health of the fingers.

    Parameters
    ----------
    fingers : sequence of str
        Finger names.
    stale_timeout : float
        Measurements older than this are stale, s.
    controller_grace : float
        How long a controller may be not running (or measurements stale, beyond
        ``stale_timeout``) before it counts against a request or an operation, s.
    controller_timeout : float
        A controller with no pump command for this long is not responding, s.
    rest_grace : float, optional
        The grace while the gripper is at rest (no operation running: nothing moves, the
        pumps hold), s; default ``controller_grace``.  At rest it covers a controller's
        silence too: no pump command counts after ``controller_timeout`` while an operation
        runs, after the longer of the two at rest (a publisher held up by a joining
        participant looks like a crash until it speaks again).

    """

    def __init__(self, fingers: Sequence[str], stale_timeout: float, controller_grace: float,
                 controller_timeout: float, rest_grace: Optional[float] = None) -> None:
        self.fingers: Dict[str, FingerHealth] = {f: FingerHealth() for f in fingers}
        self.stale_timeout = stale_timeout
        self.controller_grace = controller_grace
        self.controller_timeout = controller_timeout
        self.rest_grace = controller_grace if rest_grace is None else rest_grace
        self.pumps_released_at = -math.inf
        """When the gripper last left FAULT or STOPPED (the controllers' grace starts there), s."""

    # -- what the coordinator hears -------------------------------------------------------
    def measured(self, finger: str, t: float) -> None:
        """Note a measurement of ``finger`` at ``t`` (s)."""
        self.fingers[finger].stamp = t

    def controller_report(self, finger: str, state: ControllerState, t: float) -> None:
        """Take ``finger``'s controller state at ``t`` (s)."""
        h = self.fingers[finger]
        state = ControllerState(state)
        if state != h.controller:
            h.controller = state
            h.controller_since = t

    def controller_output(self, finger: str, t: float) -> None:
        """Note that ``finger``'s controller commanded its pump at ``t`` (s)."""
        self.fingers[finger].output_stamp = t

    def reference_listeners(self, finger: str, count: int) -> None:
        """Note how many subscribers ``finger``'s reference has (the transport's match count)."""
        self.fingers[finger].listening = count > 0

    # -- what it answers -------------------------------------------------------------------
    def measured_within(self, t: float, age: float) -> bool:
        """Whether every finger's newest measurement is at most ``age`` s old at ``t``."""
        return all(t - h.stamp <= age for h in self.fingers.values())

    def fresh(self, t: float) -> bool:
        """Whether every finger was measured within ``stale_timeout`` of ``t``."""
        return self.measured_within(t, self.stale_timeout)

    def grace(self, at_rest: bool) -> float:
        """Return the grace in force: ``rest_grace`` at rest, else ``controller_grace``, s."""
        return self.rest_grace if at_rest else self.controller_grace

    def silence_limit(self, at_rest: bool) -> float:
        """Return how long a controller may send no pump command before it is a fault, s."""
        return max(self.controller_timeout, self.rest_grace) if at_rest \
            else self.controller_timeout

    def controller_problems(self, t: float, tolerate_held: bool, immediate: bool = False,
                            at_rest: bool = False) -> List[str]:
        """
        Return what is wrong with the controllers at ``t`` (empty when all run).

        ``tolerate_held`` accepts HELD_AT_ZERO (the gripper is in FAULT or STOPPED);
        ``immediate`` ignores the grace (a request, not a running operation); ``at_rest``
        takes ``rest_grace`` for a controller's state and its silence.
        """
        grace = self.grace(at_rest)
        limit = self.controller_timeout if immediate else self.silence_limit(at_rest)
        out = []
        for f, h in self.fingers.items():
            silent = t - h.output_stamp
            if silent > limit:
                out.append(f'{f} controller not responding: no pump command '
                           + ('seen yet' if math.isinf(silent) else f'for {silent:.2f} s'))
                continue
            ok = (h.controller is not None and h.controller.controlling) or (
                tolerate_held and h.controller == ControllerState.HELD_AT_ZERO)
            if ok:
                continue
            held_for = t - max(h.controller_since, self.pumps_released_at)
            if immediate or held_for >= grace:
                name = h.controller.value if h.controller is not None else 'no state'
                out.append(f'{f} controller {name}' +
                           ('' if immediate else f' for {held_for:.2f} s'))
        return out

    def readiness_problems(self, t: float,
                           at_rest: bool = False) -> Tuple[List[str], List[str]]:
        """Return what stops a request now: (lasting problems, spells within the grace)."""
        grace = self.grace(at_rest)
        lasting, transient = [], []
        for f, h in self.fingers.items():
            age = t - h.stamp
            if age > self.stale_timeout:
                text = f'no fresh measurements from {f} for {age:.2f} s'
                (lasting if age > self.stale_timeout + grace else transient).append(text)
        # Leaving FAULT or STOPPED, a controller holding its pump at zero is expected.
        lasting += self.controller_problems(t, tolerate_held=True, at_rest=at_rest)
        if not lasting:
            transient += self.controller_problems(t, tolerate_held=True, immediate=True)
        return lasting, transient

    def grace_left(self, t: float, at_rest: bool = False) -> float:
        """Return how long the present short spells may still last before they count, s."""
        grace = self.grace(at_rest)
        left = 0.0
        limit = self.silence_limit(at_rest)
        for h in self.fingers.values():
            if t - h.stamp > self.stale_timeout:
                left = max(left, h.stamp + self.stale_timeout + grace - t)
            if t - h.output_stamp > self.controller_timeout:
                left = max(left, h.output_stamp + limit - t)
            ok = h.controller is not None and (
                h.controller.controlling or h.controller == ControllerState.HELD_AT_ZERO)
            if not ok:
                since = max(h.controller_since, self.pumps_released_at)
                left = max(left, since + grace - t)
        return max(left, 0.0)

    def waiting_for(self, t: float) -> List[str]:
        """Return what start-up still waits for at ``t`` (empty: ready)."""
        out = []
        for f, h in self.fingers.items():
            if h.controller is None or not h.controller.controlling:
                name = h.controller.value if h.controller is not None else 'no report yet'
                out.append(f'{f} controller ({name})')
            elif t - h.output_stamp > self.controller_timeout:
                out.append(f'{f} controller pump commands')
            elif not h.listening:
                out.append(f'{f} controller to receive {f}/reference')
            if t - h.stamp > self.stale_timeout:
                out.append(f'{f} measurements')
        return out
