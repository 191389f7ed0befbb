# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Which damping ratio a controller designs on when the coordinator publishes a measured one.

The coordinator's calibration fits each finger's damping ratio and publishes it, repeated
every second (0: it has none).  :class:`CalibratedDamping` is the controller's side of that
exchange: it turns each value heard into at most one retune (a repeat, or a value refused
once, asks for nothing), remembers the controller's own ``model_damping_ratio`` so that a 0
after a measured ratio puts it back, and keeps what was taken or refused.  ROS-free: the
controller node feeds it, builds the retune it asks for and reports the verdict back.
"""

from __future__ import annotations

import math
from typing import Optional

__all__ = ['CalibratedDamping']


class CalibratedDamping:
    """
    The coordinator's measured damping ratio, as one controller follows it.

    Parameters
    ----------
    own : float
        The controller's own ``model_damping_ratio`` (0: the design's), 1.

    """

    def __init__(self, own: float) -> None:
        self.own = own
        """The controller's own ratio, put back when the coordinator has none, 1."""
        self.taken = 0.0
        """The coordinator's ratio in force (0: none, the controller runs on its own), 1."""
        self.pending: Optional[float] = None
        """The coordinator's ratio whose retune is being built, 1."""
        self.refused = math.nan
        """The last coordinator ratio refused (nan: none; nan never equals a value), 1."""

    def offer(self, value: float, own_now: float) -> Optional[float]:
        """
        Take the coordinator's ``value``; return the ratio to retune on, or None.

        Parameters
        ----------
        value : float
            The coordinator's measured ratio (0: it has none), 1.
        own_now : float
            The controller's ``model_damping_ratio`` now (its own while no measured ratio
            is in force or pending: a hand-set value counts), 1.

        Returns
        -------
        float or None
            The ``model_damping_ratio`` to design on (``value``, or the controller's own
            for a 0), then pending until :meth:`took` or :meth:`refuse`; None when there
            is nothing to do (the value in force or pending, or one refused already).

        Raises
        ------
        ValueError
            For a value that is not a ratio (not finite, or negative): refused, once.

        """
        in_force = self.taken if self.pending is None else self.pending
        if value == in_force or value == self.refused:
            return None
        if not math.isfinite(value) or value < 0.0:
            self.refused = value
            raise ValueError(f'{value!r} is not a damping ratio')
        if not (self.taken or self.pending):
            self.own = own_now
        self.pending = value
        return value if value > 0.0 else self.own

    def took(self) -> float:
        """Mark the pending retune in force; return the coordinator's ratio it followed."""
        value, self.pending = self._pending(), None
        self.taken = value
        return value

    def refuse(self) -> float:
        """Mark the pending retune failed (its design or its validation); return its ratio."""
        value, self.pending = self._pending(), None
        self.refused = value
        return value

    def _pending(self) -> float:
        if self.pending is None:
            raise RuntimeError('no retune pending')
        return self.pending
