# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The pump-command rule every consumer applies (the plant, the serial link).

A pump command answers one measurement.  It is applied only while that measurement is
younger than ``deadline``; a command that arrives already too old, or one still in force
when its measurement ages past the deadline, holds the pump at zero, and both are
counted.  A zero command is always applied (stopping is always safe).  However late the
transport delivers a command, no non-zero speed acts beyond ``deadline`` after the last
measurement its controller saw.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import List, Optional

__all__ = ['COMMAND_DEADLINE', 'CommandGateCounters', 'PumpCommandGate']

COMMAND_DEADLINE = 0.1
"""Default deadline, s: half the device's 200 ms command watchdog, ten 100 Hz periods."""


@dataclass
class CommandGateCounters:
    """What the gate refused, over its life."""

    accepted: int = 0
    late_refused: int = 0      # non-zero commands that arrived past their deadline
    expired: int = 0           # non-zero commands zeroed when their measurement aged out
    timed_out: int = 0         # non-zero commands zeroed for want of a newer one


class PumpCommandGate:
    """
    Per finger, the speed in force under the deadline rule.

    Parameters
    ----------
    fingers : int
        Number of fingers.
    deadline : float
        A non-zero command applies only while ``now - measured_at <= deadline``, s
        (inf: no deadline).
    max_speed : float
        Motor speed limit, rad/s; commands are clipped to it.
    timeout : float, optional
        Also zero a command received longer ago than this, s (a watchdog on the
        command stream itself; None: none).

    """

    def __init__(self, fingers: int, deadline: float, max_speed: float,
                 timeout: Optional[float] = None) -> None:
        if fingers < 1:
            raise ValueError(f'fingers must be >= 1, got {fingers}')
        if not deadline > 0.0:   # inf: no deadline
            raise ValueError(f'command deadline must be > 0 s, got {deadline}')
        if not (math.isfinite(max_speed) and max_speed > 0.0):
            raise ValueError(f'max_speed must be > 0 rad/s, got {max_speed}')
        if timeout is not None and not (math.isfinite(timeout) and timeout > 0.0):
            raise ValueError(f'command timeout must be > 0 s, got {timeout}')
        self.deadline = float(deadline)
        self.max_speed = float(max_speed)
        self.timeout = timeout
        self.counters = CommandGateCounters()
        self._speeds = [0.0] * fingers
        self._measured = [-math.inf] * fingers
        self._received = [-math.inf] * fingers

    @property
    def fingers(self) -> int:
        """Return the number of fingers."""
        return len(self._speeds)

    def take(self, finger: int, speed: float, measured_at: float, now: float) -> float:
        """
        Take a command for finger index ``finger``; return the speed now in force, rad/s.

        Parameters
        ----------
        finger : int
            Finger index.
        speed : float
            Motor speed, rad/s (positive pressurizes); clipped to ``max_speed``.
        measured_at : float
            When the measurement it answers was taken, s, on the clock of ``now``
            (NaN: unknown, so a non-zero speed is refused).
        now : float
            Current time, s.

        Raises
        ------
        ValueError
            For a non-finite speed or an unknown finger; nothing changes.

        """
        if not 0 <= finger < self.fingers:
            raise ValueError(f'finger index {finger} outside 0..{self.fingers - 1}')
        speed = float(speed)
        if not math.isfinite(speed):
            raise ValueError(f'pump command must be finite, got {speed}')
        speed = min(max(speed, -self.max_speed), self.max_speed)
        self._received[finger] = now
        if speed != 0.0 and not now - measured_at <= self.deadline:   # NaN is refused too
            self.counters.late_refused += 1
            self._speeds[finger] = 0.0
            return 0.0
        self.counters.accepted += 1
        self._speeds[finger] = speed
        self._measured[finger] = measured_at
        return speed

    def speed(self, finger: int, now: float) -> float:
        """Return finger ``finger``'s speed in force at ``now``, rad/s (0 once expired)."""
        if self._speeds[finger] != 0.0:
            if now - self._measured[finger] > self.deadline:
                self.counters.expired += 1
                self._speeds[finger] = 0.0
            elif self.timeout is not None and now - self._received[finger] > self.timeout:
                self.counters.timed_out += 1
                self._speeds[finger] = 0.0
        return self._speeds[finger]

    def speeds(self, now: float) -> List[float]:
        """Return every finger's speed in force at ``now``, rad/s."""
        return [self.speed(i, now) for i in range(self.fingers)]

    def received_age(self, finger: int, now: float) -> float:
        """Seconds since finger ``finger``'s last command arrived (inf before the first)."""
        return now - self._received[finger]

    def zero(self) -> None:
        """Hold every pump at zero now (a link going down, a device not accepted)."""
        self._speeds = [0.0] * self.fingers
