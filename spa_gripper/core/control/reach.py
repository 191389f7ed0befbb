# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The reach monitor, ROS-free: a target the finger cannot reach under the pressure ceiling.

A finger short of a resting reference, its pressure pinned at the ceiling the governor holds,
is not a slow finger but a target out of reach.  :class:`ReachMonitor` notes it (the angle the
finger does reach) so the controller reports it instead of missing the target silently; the
verdict lasts until the finger gets there or the target changes.
"""

from __future__ import annotations

import math
from typing import Optional

__all__ = ['ReachMonitor', 'UNREACHABLE_AFTER', 'UNREACHABLE_MARGIN', 'PINNED_SHARE']

UNREACHABLE_AFTER = 1.0
"""s a finger must stay pinned at the pressure ceiling short of a resting reference before
the target is reported unreachable."""

UNREACHABLE_MARGIN = math.radians(1.0)
"""rad short of the reference that counts as a miss (noise and the ceiling's approach stay
inside it)."""

PINNED_SHARE = 0.98
"""Share of the pressure ceiling at which a finger counts as pinned there (the governor
holds it just below)."""

_SAME_TARGET = 1e-9   # rad: a target this close to the judged one is the same target


class ReachMonitor:
    """
    Whether the finger reaches its target under the ceiling, judged per target.

    Attributes
    ----------
    unreachable : float or None
        The angle the finger reaches (filtered, rad) while its target is out of reach;
        None while none is known.

    """

    def __init__(self) -> None:
        self.unreachable: Optional[float] = None
        self._pinned_since: Optional[float] = None
        self._target: Optional[float] = None   # the target the verdict is about, rad

    def aim(self, target: Optional[float]) -> None:
        """
        Take ``target`` (rad; None: no target) as the one judged.

        A new target is judged afresh; the same one again (a stream repeating its point)
        keeps the verdict.
        """
        if target is None or self._target is None or abs(target - self._target) > _SAME_TARGET:
            self.forget()
        self._target = target

    def forget(self) -> None:
        """Drop the verdict: the target is judged afresh (a retune, whose ceiling may differ)."""
        self.unreachable, self._pinned_since = None, None

    def judge(self, reference: float, reference_velocity: float, theta: float,
              pressure: float, ceiling: float, t: float) -> None:
        """
        Note one period.

        Unreachable: the reference at rest, the finger short of it by more than
        ``UNREACHABLE_MARGIN``, the pressure at ``PINNED_SHARE`` of the ceiling, for
        ``UNREACHABLE_AFTER`` s.

        Parameters
        ----------
        reference, reference_velocity : float
            The reference in force, rad and rad/s.
        theta : float
            The finger's (filtered) angle, rad.
        pressure : float
            Gauge pressure, Pa.
        ceiling : float
            The pressure ceiling, Pa.
        t : float
            Time, s.

        """
        short = reference - theta > UNREACHABLE_MARGIN
        pinned = short and reference_velocity == 0.0 and pressure >= PINNED_SHARE * ceiling
        if not pinned:
            self._pinned_since = None
            if not short:
                self.unreachable = None
            return
        if self._pinned_since is None:
            self._pinned_since = t
        if t - self._pinned_since >= UNREACHABLE_AFTER:
            self.unreachable = theta
