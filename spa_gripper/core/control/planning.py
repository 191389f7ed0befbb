# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
How a reference move is planned, clocked and replanned, ROS-free.

One policy serves both a finger's :class:`~spa_gripper.core.control.finger_controller.
FingerController` (its setpoint moves) and the
:class:`~spa_gripper.core.grasp.coordinator.Coordinator` (the common move of both fingers):

* :func:`plan_reference_move` -- a shaped move (the model's response to a feasible pressure)
  where one fits inside :data:`PLAN_CEILING_SHARE` of the ceiling, else the shortest smooth
  move inside the limits;
* :class:`PacedClock` -- a move's own clock, which slows while its follower lags and stops
  at a lag limit, so a finger held back is waited for instead of being left behind;
* :class:`ReplanSupervision` -- which replans a move under way has had and whether one is
  due (:class:`ReplanReason`: a motor found slow, a finger found weak; each once a move).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math
from typing import Optional, Set, Union

import numpy as np
from spa_gripper.core.control.shaped_move import plan_shaped_move, ShapedMove
from spa_gripper.core.control.trajectory import plan_move, ReferencePoint, SmoothMove
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.pump import PumpGain

__all__ = ['PLAN_CEILING_SHARE', 'MoveProfile', 'ReplanReason', 'plan_reference_move',
           'pace_for_lag', 'PacedClock', 'ReplanSupervision', 'swings_past']

PLAN_CEILING_SHARE = 0.95
"""Share of the pressure ceiling a planned move's feedforward may use (the loop keeps the rest)."""
REPLAN_BEFORE = 0.7
"""Share of a planned move's clock before which a motor found slow replans the move, s / s
(tuning: benchmarks/README.md)."""
MAX_REPLAN_ATTEMPTS = 5
"""Most replans of one move refused for swinging past the target before it is left as is."""
WEAK_FINGER_MARGIN = 0.45
"""How far a planned move's pressure may exceed the ceiling at the gain learnt since, 1:
beyond it the move is replanned once under the ceiling the finger has (tuning:
benchmarks/README.md)."""
SWING_MARGIN = math.radians(1.0)
"""rad: how far a replanned reference may leave [start, target] before it counts as swinging."""

Move = Union[ShapedMove, SmoothMove]


class MoveProfile(enum.StrEnum):
    """How a move is planned (the ``reference_profile`` and ``move_profile`` parameters)."""

    SHAPED = 'shaped'
    """Near-time-optimal: the model's response to a bang-bang pressure with rounded corners."""
    SMOOTH = 'smooth'
    """A 7th-order polynomial sized by the limits: slower, least overshoot."""
    SHAPED_FALLS = 'shaped_falls'
    """Shaped only when the angle falls (a controller's setpoints)."""


class ReplanReason(enum.StrEnum):
    """Why a move under way is planned again (each at most once per move)."""

    SLOW_MOTOR = 'slow motor'
    """The motor lags more than the plan assumed."""
    WEAK_FINGER = 'weak finger'
    """The finger bends less per pascal than the plan assumed."""


def plan_reference_move(model: BendingModel, t0: float, start: ReferencePoint, target: float,
                        *, ceiling: float, full_speed: float, pump_gain: PumpGain,
                        shaped: bool, ratio: float = 1.0,
                        smooth_ceiling_share: float = PLAN_CEILING_SHARE,
                        smooth_full_speed: Optional[float] = None, min_pressure: float = 0.0,
                        min_duration: float = 0.05, max_duration: float = 20.0,
                        refuse_out_of_reach: bool = False) -> Optional[Move]:
    """
    Plan a move from ``start`` to rest at ``target``: shaped where one fits, else smooth.

    Parameters
    ----------
    model : BendingModel
        The bending model the move is the response of (the feedforward's).
    t0 : float
        Start time, s.
    start : ReferencePoint
        The reference in force at ``t0``.
    target : float
        Final angle, rad.
    ceiling : float
        The pressure ceiling (gauge), Pa; the shaped move uses :data:`PLAN_CEILING_SHARE`
        of it, the smooth one ``smooth_ceiling_share``.
    full_speed : float
        The motor speed the plan may use, rad/s.
    pump_gain : PumpGain
        The pump's isothermal gain (pressure rate per motor speed).
    shaped : bool
        Whether a shaped move is tried first.
    ratio : float
        The finger's static-gain ratio: the plan runs in effective pressure ``ratio * P``
        (the ceiling and the atmosphere scale by it, the pump's rate by its inverse).
    smooth_ceiling_share : float
        Share of ``ceiling`` the smooth fallback may use.
    smooth_full_speed : float, optional
        The motor speed of the smooth fallback, rad/s (default ``full_speed``).
    min_pressure : float
        The lowest feedforward pressure of the smooth fallback, Pa (``-inf``: an opening
        the finger's passive return makes).
    min_duration, max_duration : float
        The smooth fallback's duration search interval, s.
    refuse_out_of_reach : bool
        Return None instead of a smooth move whose target's static pressure is beyond the
        ceiling (a replan on a gain learnt early, biased low: the move under way stands).

    Returns
    -------
    ShapedMove or SmoothMove or None
        The move (None only with ``refuse_out_of_reach``).

    """
    g = ratio
    cap = g * ceiling * PLAN_CEILING_SHARE
    move = plan_shaped_move(model, t0, start, target, cap,
                            full_speed * pump_gain.rate_coefficient / g,
                            g * pump_gain.pump.atmospheric_pressure) if shaped else None
    if move is not None:
        return move
    if refuse_out_of_reach and target / model.static_gain > cap:
        return None
    speed = full_speed if smooth_full_speed is None else smooth_full_speed

    def rate(effective: float) -> float:
        # The isothermal rate limit c (p_atm + P)^2 in effective pressure g P.
        return g * speed * pump_gain.gain(effective / g)

    return plan_move(model, t0, start, target, g * ceiling * smooth_ceiling_share, rate,
                     min_pressure=min_pressure, min_duration=min_duration,
                     max_duration=max_duration)


def pace_for_lag(lag: float, lag_start: float, lag_stop: float) -> float:
    """Return the pace of a move's clock (1 to 0) for a follower ``lag`` rad behind it."""
    return min(1.0, max(0.0, (lag_stop - lag) / (lag_stop - lag_start)))


@dataclass
class PacedClock:
    """
    A move's own clock, paced to its follower.

    It runs at full pace until the follower lags ``lag_start`` (rad), slows linearly
    and stops at ``lag_stop``; ``time`` is where the move stands, s.
    """

    lag_start: float
    lag_stop: float
    time: float = 0.0

    def restart(self) -> None:
        """Back to the move's start."""
        self.time = 0.0

    def advance(self, lag: float, elapsed: float, end: float = math.inf) -> float:
        """Advance ``elapsed`` s at the pace for ``lag`` (rad), to ``end`` s at most; return it."""
        pace = pace_for_lag(lag, self.lag_start, self.lag_stop)
        self.time = min(self.time + pace * elapsed, end)
        return pace


def swings_past(angles: np.ndarray, start: float, target: float,
                margin: float = SWING_MARGIN) -> bool:
    """Return whether reference ``angles`` leave [start, target] by more than ``margin`` (rad)."""
    return bool(angles.max() > max(start, target) + margin or
                angles.min() < min(start, target) - margin)


@dataclass
class ReplanSupervision:
    """
    The replans of the planned move under way.

    What it was planned with, which reasons have replanned it (each once a move), and the
    refused attempts.

    Attributes
    ----------
    planned_fraction : float or None
        Share of the motor's top speed the move was planned with (None: no move yet).
    done : set of ReplanReason
        The reasons the move has been replanned for (or given up on).
    attempts : int
        Replans of this move refused for swinging past the target.
    peaks : numpy.ndarray or None
        The move's effective pressure from each grid time to its end, at most, Pa.
    peak_step : float
        The grid step of ``peaks``, s.

    """

    planned_fraction: Optional[float] = None
    done: Set[ReplanReason] = field(default_factory=set)
    attempts: int = 0
    peaks: Optional[np.ndarray] = None
    peak_step: float = 0.0

    def adopted(self, replan: Optional[ReplanReason], fraction: float, pressures: np.ndarray,
                step: float) -> None:
        """Note a move adopted: a new one (``replan`` None) or one replanned for ``replan``."""
        self.planned_fraction = fraction
        if replan is None:
            self.done.clear()
            self.attempts = 0
        else:
            self.done.add(replan)
        self.peaks = np.maximum.accumulate(pressures[::-1])[::-1]
        self.peak_step = step

    def refused(self, replan: ReplanReason) -> None:
        """Note a replan refused for swinging past its target; give up after the last try."""
        self.attempts += 1
        if self.attempts >= MAX_REPLAN_ATTEMPTS:
            self.done.add(replan)

    def due(self, clock: float, duration: float, fraction: float, ratio: float,
            ceiling: float, weak_check: bool) -> Optional[ReplanReason]:
        """
        Return why the move should be replanned now, if it should.

        Only in the first :data:`REPLAN_BEFORE` of the move's ``clock`` (s, of ``duration``):
        for a motor found slow (the plan ``fraction`` now in use below the planned one;
        only toward the slower rate), or, with ``weak_check``, for a finger whose effective
        ceiling (its gain ``ratio`` times ``ceiling``, Pa) the move's remaining peak
        exceeds by more than :data:`WEAK_FINGER_MARGIN`.
        """
        if clock >= REPLAN_BEFORE * duration:
            return None
        if ReplanReason.SLOW_MOTOR not in self.done and self.planned_fraction is not None \
                and fraction < self.planned_fraction:
            return ReplanReason.SLOW_MOTOR
        if ReplanReason.WEAK_FINGER in self.done or self.peaks is None or not weak_check:
            return None
        k = min(int(clock / self.peak_step), self.peaks.size - 1)
        if self.peaks[k] > (1.0 + WEAK_FINGER_MARGIN) * ratio * ceiling * PLAN_CEILING_SHARE:
            return ReplanReason.WEAK_FINGER
        return None
