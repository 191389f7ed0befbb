# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Reference trajectories: smooth moves, their feedforward and references.

* :class:`SmoothMove` -- a seventh-order polynomial move between two states (zero
  velocity, acceleration and jerk at rest), sampled with its derivatives.
* :func:`plan_move` -- the shortest smooth move whose feedforward pressure and
  pressure rate stay inside the finger's limits under the bending model.
* :func:`shortest_feasible` -- the bisection the time-optimal bounds
  (:mod:`~spa_gripper.core.control.time_optimal`) search their settling time with.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Callable, Optional, Tuple, Union

import numpy as np
from spa_gripper.core.model.finger import BendingModel


@dataclass(frozen=True)
class ReferencePoint:
    """A reference sample: angle (rad) and its first three derivatives."""

    position: float
    velocity: float = 0.0
    acceleration: float = 0.0
    jerk: float = 0.0

    @property
    def at_rest(self) -> bool:
        """Return whether the reference stands still (no velocity, acceleration or jerk)."""
        return self.velocity == 0.0 and self.acceleration == 0.0 and self.jerk == 0.0


@dataclass(frozen=True)
class SmoothMove:
    """
    Seventh-order polynomial from (p0, v0, a0, j0) at t0 to rest at p1.

    Zero jerk at both ends keeps the feedforward pressure rate continuous,
    which is what the pump can follow (its pressure rate is bounded).

    Attributes
    ----------
    t0 : float
        Start time, s.
    duration : float
        Length of the move, s.
    coefficients : tuple of float
        Polynomial in normalised time ``s = (t - t0) / duration``, lowest first.

    """

    t0: float
    duration: float
    coefficients: Tuple[float, ...]

    @classmethod
    def between(cls, t0: float, duration: float, start: ReferencePoint,
                target: float) -> 'SmoothMove':
        """Return the move from ``start`` to rest at ``target`` in ``duration`` s."""
        if not math.isfinite(duration) or duration <= 0.0:
            raise ValueError(f'duration must be positive, got {duration}')
        t = duration
        c0 = start.position
        c1 = start.velocity * t
        c2 = start.acceleration * t ** 2 / 2.0
        c3 = start.jerk * t ** 3 / 6.0
        rhs = np.array([target - c0 - c1 - c2 - c3, -c1 - 2.0 * c2 - 3.0 * c3,
                        -2.0 * c2 - 6.0 * c3, -6.0 * c3])
        mat = np.array([[1.0, 1.0, 1.0, 1.0], [4.0, 5.0, 6.0, 7.0],
                        [12.0, 20.0, 30.0, 42.0], [24.0, 60.0, 120.0, 210.0]])
        high = np.linalg.solve(mat, rhs)
        return cls(t0, duration, (c0, c1, c2, c3, *map(float, high)))

    @property
    def end_time(self) -> float:
        """Time the move ends, s."""
        return self.t0 + self.duration

    @property
    def target(self) -> float:
        """Return the final angle, rad."""
        return float(sum(self.coefficients))

    def sample(self, t: float) -> ReferencePoint:
        """Return the reference at time ``t`` (held at the ends)."""
        s = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        if s >= 1.0:
            return ReferencePoint(self.target)
        c0, c1, c2, c3, c4, c5, c6, c7 = self.coefficients
        d = self.duration
        # Horner on the polynomial and its derivatives (this runs every control period).
        pos = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * (c5 + s * (c6 + s * c7))))))
        vel = c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * (5 * c5 + s * (
            6 * c6 + s * 7 * c7)))))
        acc = 2 * c2 + s * (6 * c3 + s * (12 * c4 + s * (20 * c5 + s * (30 * c6 + s * 42 * c7))))
        jerk = 6 * c3 + s * (24 * c4 + s * (60 * c5 + s * (120 * c6 + s * 210 * c7)))
        return ReferencePoint(pos, vel / d, acc / (d * d), jerk / (d * d * d))

    def sample_grid(self, s: np.ndarray) -> Tuple[np.ndarray, ...]:
        """
        Position, velocity, acceleration and jerk at normalised times ``s`` in [0, 1].

        Vectorised (the planner checks a whole move at once); units rad, rad/s,
        rad/s^2, rad/s^3.
        """
        c = np.asarray(self.coefficients)
        d = self.duration
        k = np.arange(8.0)
        powers = s[:, None] ** np.maximum(k - np.arange(4.0)[:, None, None], 0.0)
        # powers[j] holds s^(k - j); the falling factorials k (k-1) ... give the derivatives.
        falling = np.ones((4, 8))
        for j in range(1, 4):
            falling[j] = falling[j - 1] * np.maximum(k - (j - 1), 0.0)
        mask = k[None, :] >= np.arange(4.0)[:, None]
        terms = (falling * mask * c)[:, None, :] * powers
        out = terms.sum(axis=2)
        return out[0], out[1] / d, out[2] / d ** 2, out[3] / d ** 3


@dataclass(frozen=True)
class FingerReference:
    """
    What one finger's controller is told: a position point, or a pressure hold.

    Attributes
    ----------
    point : ReferencePoint or None
        Position (rad), velocity (rad/s) and acceleration (rad/s^2) to follow.
    pressure : float or None
        Gauge pressure to hold instead (force control), Pa.

    """

    point: Optional[ReferencePoint] = None
    pressure: Optional[float] = None


def feedforward_pressure(model: BendingModel, ref: ReferencePoint) -> Tuple[float, float]:
    """
    Pressure and pressure rate the bending model needs to follow ``ref``.

    Returns
    -------
    tuple of float
        ``P = (r'' + 2 zeta wn r' + wn**2 r) / b`` (Pa) and its derivative (Pa/s).

    """
    wn, z, b = model.omega_n, model.damping_ratio, model.pressure_gain
    p = (ref.acceleration + 2.0 * z * wn * ref.velocity + wn ** 2 * ref.position) / b
    p_dot = (ref.jerk + 2.0 * z * wn * ref.acceleration + wn ** 2 * ref.velocity) / b
    return p, p_dot


def plan_move(model: BendingModel, t0: float, start: ReferencePoint, target: float,
              max_pressure: float, max_pressure_rate: Union[float, Callable[[float], float]],
              min_pressure: float = 0.0, min_duration: float = 0.05,
              max_duration: float = 20.0) -> SmoothMove:
    """
    Return the shortest smooth move whose feedforward stays inside the limits.

    Parameters
    ----------
    model : BendingModel
        Bending model used for the feedforward.
    t0 : float
        Start time, s.
    start : ReferencePoint
        Reference state at ``t0`` (position, velocity, acceleration).
    target : float
        Final angle, rad.
    max_pressure, min_pressure : float
        Bounds on the feedforward gauge pressure, Pa.
    max_pressure_rate : float or callable
        Bound on ``|dP/dt|`` of the feedforward, Pa/s, or a function of the
        gauge pressure (Pa) giving it (the pump's gain grows with pressure).
    min_duration, max_duration : float
        Search interval for the duration, s.

    Returns
    -------
    SmoothMove
        The move. When none from ``start`` fits, the start's jerk, then its
        acceleration, then its velocity are dropped in turn (a small step in the
        reference, which the loop absorbs, rather than a polynomial that swings past
        the ends); ``max_duration`` long from rest if still nothing fits.

    """
    candidates = (start, replace(start, jerk=0.0), replace(start, acceleration=0.0, jerk=0.0),
                  ReferencePoint(start.position))
    for candidate in candidates:
        move = _shortest_move(model, t0, candidate, target, max_pressure, max_pressure_rate,
                              min_pressure, min_duration, max_duration)
        if move is not None:
            return move
    return SmoothMove.between(t0, max_duration, candidates[-1], target)


def _shortest_move(model: BendingModel, t0: float, start: ReferencePoint, target: float,
                   max_pressure: float,
                   max_pressure_rate: Union[float, Callable[[float], float]],
                   min_pressure: float, min_duration: float,
                   max_duration: float) -> Optional[SmoothMove]:
    """Return the shortest move from ``start`` inside the limits, or None (see plan_move)."""
    grid = np.linspace(0.0, 1.0, 81)
    rate_at = max_pressure_rate if callable(max_pressure_rate) else (
        lambda _p: max_pressure_rate)

    # A start state that already breaks a bound (measurement noise, a move cut short)
    # must not make every duration infeasible: tolerate what the start already needs.
    p_start, p_dot_start = feedforward_pressure(model, start)
    slack = 0.01 * max(abs(max_pressure), 1.0)
    upper = max(max_pressure, p_start) + slack
    lower = min(min_pressure, p_start) - slack

    wn, z, b = model.omega_n, model.damping_ratio, model.pressure_gain
    # The ends, widened by a degree and, on the side the start moves toward, by what its
    # velocity carries in half a second (on both sides, a start moving down let a move
    # up overshoot its target by as much: seen as 17 % on a square wave's rise).
    reach = math.radians(1.0)
    high_end = max(start.position, target) + reach + 0.5 * max(start.velocity, 0.0)
    low_end = min(start.position, target) - reach + 0.5 * min(start.velocity, 0.0)

    # Whether the rate limit takes an array (numpy arithmetic) or only scalars (max(), ...):
    # found out once, not on every candidate duration.
    try:
        vectorised = np.asarray(rate_at(grid), dtype=float).shape == grid.shape
    except (TypeError, ValueError):
        vectorised = False

    def rates(p: np.ndarray) -> np.ndarray:
        if vectorised:
            return np.asarray(rate_at(p), dtype=float)
        return np.array([rate_at(float(v)) for v in p])

    def fits(duration: float) -> bool:
        # The whole move at once: feedforward pressure and rate on the grid (vectorised).
        pos, vel, acc, jerk = SmoothMove.between(t0, duration, start, target).sample_grid(grid)
        # No excursion past the ends: a start's acceleration and jerk stretched over a long
        # move swing the polynomial far beyond them (seen: 60 -> 0 deg rising to 84 deg).
        if pos.max() > high_end or pos.min() < low_end:
            return False
        p = (acc + 2.0 * z * wn * vel + wn * wn * pos) / b
        if p.max() > upper or p.min() < lower:
            return False
        p_dot = (jerk + 2.0 * z * wn * acc + wn * wn * vel) / b
        rate = rates(p)
        rate[0] = max(rate[0], abs(p_dot_start))
        return bool(np.all(np.abs(p_dot) <= rate))

    if abs(target - start.position) < 1e-9 and start.velocity == 0.0:
        return SmoothMove.between(t0, min_duration, start, target)
    # Feasibility is not monotonic in the duration when the start state moves (a long
    # move stretches the start's acceleration and jerk over a long horizon), so scan a
    # log grid and refine between the first feasible point and the one before it.
    durations = np.geomspace(min_duration, max_duration, 48)
    feasible = [d for d in durations if fits(d)]
    if not feasible:
        return None
    hi = float(feasible[0])
    index = int(np.searchsorted(durations, hi))
    lo = float(durations[index - 1]) if index > 0 else hi
    for _ in range(8):
        if hi - lo < 0.005 * hi:
            break
        mid = 0.5 * (lo + hi)
        if fits(mid):
            hi = mid
        else:
            lo = mid
    return SmoothMove.between(t0, hi, start, target)


def shortest_feasible(feasible: Callable[[int], bool], lo: int, hi: int) -> Optional[int]:
    """
    Return the smallest ``n`` in ``(lo, hi]`` with ``feasible(n)``, by bisection.

    ``feasible`` must be monotone (once true, true for every larger ``n``); ``hi`` is
    tried first, and None comes back when even it is infeasible.
    """
    if not feasible(hi):
        return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return hi
