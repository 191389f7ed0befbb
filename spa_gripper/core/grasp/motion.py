# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The coordinator's synchronised motion, ROS-free: one common move for both fingers.

:class:`SynchronizedMotion` plans the move (the policy of
:func:`~spa_gripper.core.control.planning.plan_reference_move`) and runs it on its own
:class:`~spa_gripper.core.control.planning.PacedClock`, which slows while the slowest free
finger lags it by more than ``sync_lag_start`` and stops at ``sync_lag_stop``: a finger
held back is waited for instead of being left behind.  What a move means (a command, a
grasp's approach, a release) is the coordinator's business; this class only moves.
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple, Union

from spa_gripper.core.control.planning import PacedClock, plan_reference_move
from spa_gripper.core.control.shaped_move import ShapedMove
from spa_gripper.core.control.trajectory import ReferencePoint, SmoothMove
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.pump import PumpGain

__all__ = ['SynchronizedMotion', 'SEPTIC_PEAK_SPEED_RATIO', 'SHORTEST_MOVE']

SEPTIC_PEAK_SPEED_RATIO = 2.1875
"""Peak over mean speed of a 7th-order rest-to-rest move (its profile's slope at mid-move)."""

SHORTEST_MOVE = 0.05
"""s: the shortest synchronised move planned."""

WAITING_PACE = 0.1
"""A clock held back to under this pace counts as waiting (the pace only tends to zero as the
lag tends to ``sync_lag_stop``)."""


class SynchronizedMotion:
    """
    The common move of both fingers and its paced clock.

    Parameters
    ----------
    model : BendingModel
        The design's bending model (the move is its response).
    pump_gain : PumpGain
        The pump's isothermal gain.
    ceiling : float
        The pressure ceiling, Pa.
    max_angle : float
        The largest angle a reference may ask for, rad.
    sync_lag_start, sync_lag_stop : float
        The lag of the slowest free finger at which the clock starts to slow, and stops, rad.
    shaped_moves : bool
        Whether moves that ask for it are tried as shaped moves first.

    Attributes
    ----------
    move : ShapedMove or SmoothMove or None
        The move under way (None: none).
    goal : float
        Its target, rad.
    done_time : float or None
        When its clock first reached its end, s (None: not yet).
    paused_since : float or None
        Since when the clock has been held back to under :data:`WAITING_PACE` (None: it runs).

    """

    def __init__(self, model: BendingModel, pump_gain: PumpGain, ceiling: float,
                 max_angle: float, sync_lag_start: float, sync_lag_stop: float,
                 shaped_moves: bool) -> None:
        self.model = model
        self.pump_gain = pump_gain
        self.ceiling = ceiling
        self.max_angle = max_angle
        self.shaped_moves = shaped_moves
        self.clock = PacedClock(sync_lag_start, sync_lag_stop)
        self.move: Optional[Union[SmoothMove, ShapedMove]] = None
        self.goal = 0.0
        self.done_time: Optional[float] = None
        self.paused_since: Optional[float] = None

    def plan(self, start: ReferencePoint, target: float, full_speed: float,
             max_speed: Optional[float] = None, min_pressure: float = 0.0,
             shaped: bool = False, smooth_full_speed: Optional[float] = None) -> None:
        """
        Plan a move from ``start`` to ``target`` (rad) and restart the clock.

        ``full_speed`` (rad/s) is the motor speed the plan may use, ``smooth_full_speed``
        the smooth fallback's (default the same); ``max_speed`` (rad/s) bounds the
        reference's peak speed (a grasp's approach); ``min_pressure`` (Pa) is the smooth
        fallback's lowest feedforward (``-inf`` for an opening).  The smooth fallback may
        use the whole ceiling: the controllers' own plans keep the ceiling share.
        """
        self.clock.restart()
        shortest = SHORTEST_MOVE if max_speed is None else max(
            SHORTEST_MOVE, SEPTIC_PEAK_SPEED_RATIO * abs(target - start.position) / max_speed)
        self.move = plan_reference_move(
            self.model, 0.0, start, target, ceiling=self.ceiling, full_speed=full_speed,
            pump_gain=self.pump_gain, shaped=shaped and self.shaped_moves,
            smooth_ceiling_share=1.0, smooth_full_speed=smooth_full_speed,
            min_pressure=min_pressure, min_duration=shortest,
            max_duration=max(20.0, 2.0 * shortest))
        self.goal = target
        self.done_time = None
        self.paused_since = None

    def stop(self) -> None:
        """Drop the move (the fingers' holds are the coordinator's)."""
        self.move = None

    @property
    def time(self) -> float:
        """Return the move's own clock, s."""
        return self.clock.time

    @property
    def finished(self) -> bool:
        """Whether the clock has reached the move's end."""
        return self.clock.time >= self.move.duration

    @property
    def direction(self) -> float:
        """+1 for a closing move, -1 for an opening one."""
        return 1.0 if self.goal >= self.move.sample(0.0).position else -1.0

    def sample(self) -> ReferencePoint:
        """Return the move's reference at its clock."""
        return self.move.sample(self.clock.time)

    def first_point(self) -> ReferencePoint:
        """Return the move's reference at its start."""
        return self.move.sample(0.0)

    def mark_done(self, t: float) -> float:
        """Note ``t`` (s) as the end of the move's clock unless noted before; return it."""
        if self.done_time is None:
            self.done_time = t
        return self.done_time

    def advance(self, free_angles: Sequence[float], dt: float,
                t: float) -> Tuple[ReferencePoint, float]:
        """
        Advance the clock by ``dt`` (s) at the pace the free fingers keep; return the point.

        The slowest of ``free_angles`` (rad; the fingers not touching) sets the pace; the
        point's velocity and acceleration scale with it, and its position stays inside
        [0, ``max_angle``] (a shaped release lands on 0 from the model's response, a
        rounding error below it, which the controllers would refuse as out of range).
        """
        ref = self.move.sample(self.clock.time)
        direction = self.direction
        lags = [direction * (ref.position - theta) for theta in free_angles]
        pace = self.clock.advance(max(lags) if lags else 0.0, dt)
        if pace >= WAITING_PACE:
            self.paused_since = None
        elif self.paused_since is None:
            self.paused_since = t
        ref = self.move.sample(self.clock.time)
        position = min(max(ref.position, 0.0), self.max_angle)
        return ReferencePoint(position, ref.velocity * pace, ref.acceleration * pace), pace

    def waiting_longer_than(self, t: float, timeout: float) -> bool:
        """Whether the clock has been held back for more than ``timeout`` s at ``t``."""
        return self.paused_since is not None and t - self.paused_since > timeout
