# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Near-time-optimal references: the bending model driven by a bang-bang pressure profile.

The time-optimal step (:mod:`spa_gripper.core.control.time_optimal`) drives the pressure
at the pump's full rate to the ceiling, holds it, drops it at full rate below the
final pressure (braking) and brings it up at full rate to the final pressure, where
the finger arrives at rest.  :func:`plan_shaped_move` builds that profile directly:
the ramps follow the isothermal rate ``dP/dt = c (p_atm + P)**2`` (``1/p`` linear in
time, exact), and two of its free parameters (the hold times and the turning
pressures) are solved by Newton's method so that the bending model arrives at the
target at rest.  The brake runs at a share of the rate (:data:`BRAKE`), the landing at
another (:data:`LANDING`), and a moving average (:data:`SMOOTHING`) rounds the corners;
arrival is judged where the smoothed input turns constant.  Falls mirror it (floor
first, then a brake toward the ceiling).  The reference is the model's response to the
profile, so its feedforward pressure is the profile itself, inside the pressure and rate
limits by construction.

It needs numpy only (the nodes plan with it; no scipy); a plan from rest takes 1.3-9 ms here
(Design 4's 90 deg step 9.1 ms; `python benchmarks/profile_hot_paths.py` for the rest).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import itertools
import math
from typing import Optional, Sequence, Tuple

import numpy as np

from spa_gripper.core.control.trajectory import feedforward_pressure, ReferencePoint
from spa_gripper.core.model.finger import BendingModel

GRID_STEP = 0.005
"""Sampling period of the stored reference, s."""
_TOLERANCE = 1e-7   # arrival residual: rad (angle x wn) and rad/s
LANDING = 0.5
"""Share of the rate the last ramp (the landing on the final pressure) uses: a soft landing
gives a finger off the model time to be caught (tuning: benchmarks/README.md)."""

BRAKE = 0.35
"""Share of the rate the middle ramp (the brake) uses: where the profile turns from driving
the finger to stopping it, the loop keeps pressure-rate headroom to correct a finger off the
model (tuning: benchmarks/README.md)."""
SMOOTHING = 0.04
"""Width of the moving average over the profile, s: rounds its corners (see plan_shaped_move)."""


_SKIP_HOLDS_PAST_TARGET = True   # off only to check that the skip changes no plan (tests)


def small_matrix_exponential(m: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small-norm matrix (Taylor with scaling and squaring)."""
    norm = float(np.max(np.sum(np.abs(m), axis=1)))
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    a = m / (2 ** squarings)
    out = np.eye(m.shape[0])
    term = np.eye(m.shape[0])
    for k in range(1, 14):
        term = term @ a / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out


class _Discretised:
    """The bending model over one step ``h`` with the pressure linear over it (exact)."""

    def __init__(self, model: BendingModel, h: float) -> None:
        big = np.zeros((4, 4))
        big[:2, :3] = model.state_rows()
        big[2, 3] = 1.0
        phi = small_matrix_exponential(big * h)
        self.phi = phi
        self.a = (float(phi[0, 0]), float(phi[0, 1]), float(phi[1, 0]), float(phi[1, 1]))
        self.g = (float(phi[0, 2]), float(phi[1, 2]))
        self.r = (float(phi[0, 3]) / h, float(phi[1, 3]) / h)
        self._g_column, self._r_column = np.array(self.g), np.array(self.r)
        self._powers = np.eye(2)[None, :, :]

    def powers(self, n: int) -> np.ndarray:
        """A^0 .. A^(n-1) of the step's state transition, stacked (2 x 2 each)."""
        while self._powers.shape[0] < n:
            # Doubling: A^(m + j) = A^m A^j for the m powers held.
            m = self._powers.shape[0]
            self._powers = np.concatenate((self._powers, self._powers @ self._powers[-1]
                                           @ self.phi[:2, :2]))
            assert self._powers.shape[0] == 2 * m
        return self._powers[:n]

    def final(self, theta: float, omega: float, pressure: np.ndarray) -> np.ndarray:
        """Return the state after the pressure samples (vectorised: A^N x0 + sum A^j u)."""
        n = pressure.size - 1
        if n <= 0:
            return np.array([theta, omega])
        powers = self.powers(n + 1)
        g, r = self._g_column, self._r_column
        inputs = g[None, :] * pressure[:-1, None] + r[None, :] * np.diff(pressure)[:, None]
        # u_k enters at step k and is carried n - 1 - k steps.
        carried = np.einsum('kij,kj->i', powers[n - 1::-1][:n], inputs)
        return powers[n] @ np.array([theta, omega]) + carried

    def states(self, theta: float, omega: float, pressure: Sequence[float]) -> np.ndarray:
        """Propagate over the pressure samples: the state at each, (n, 2) (rad, rad/s)."""
        a00, a01, a10, a11 = self.a
        g0, g1 = self.g
        r0, r1 = self.r
        out = [(theta, omega)]
        for k in range(len(pressure) - 1):
            p, dp = pressure[k], pressure[k + 1] - pressure[k]
            theta, omega = (a00 * theta + a01 * omega + g0 * p + r0 * dp,
                            a10 * theta + a11 * omega + g1 * p + r1 * dp)
            out.append((theta, omega))
        return np.array(out)


@dataclass(frozen=True)
class _Profile:
    """Ramp to ``first``, hold ``hold1``, ramp to ``second``, hold ``hold2``, ramp to ``final``."""

    start: float
    first: float
    hold1: float
    second: float
    hold2: float
    final: float
    c: float        # rate coefficient, 1/(Pa s)
    p_atm: float
    landing: float = 1.0   # share of the rate the last ramp uses
    brake: float = 1.0     # share of the rate the middle ramp (the brake) uses

    def _ramp_time(self, a: float, b: float, c: Optional[float] = None) -> float:
        return abs(1.0 / (self.p_atm + a) - 1.0 / (self.p_atm + b)) / (c or self.c)

    @cached_property
    def marks(self) -> Tuple[float, ...]:
        """Segment boundaries, s from the start."""
        d = (self._ramp_time(self.start, self.first), self.hold1,
             self._ramp_time(self.first, self.second, self.c * self.brake), self.hold2,
             self._ramp_time(self.second, self.final, self.c * self.landing))
        # Summed in order, as numpy's cumsum does (the plans stay bit for bit the same).
        return tuple(itertools.accumulate(d, initial=0.0))

    @property
    def duration(self) -> float:
        """Time until the last ramp ends, s."""
        return self.marks[-1]

    def _ramp(self, t: np.ndarray, a: float, b: float, c: Optional[float] = None) -> np.ndarray:
        c = c or self.c
        ua, ub = 1.0 / (self.p_atm + a), 1.0 / (self.p_atm + b)
        sign = 1.0 if ub > ua else -1.0
        dur = abs(ua - ub) / c
        return 1.0 / (ua + sign * c * np.minimum(t, dur)) - self.p_atm

    def pressure(self, t: np.ndarray) -> np.ndarray:
        """Gauge pressure at increasing times ``t`` (s from the start), Pa."""
        m = self.marks
        out = np.full(t.shape, self.final, dtype=float)
        pieces = ((self.start, self.first), None, (self.first, self.second), None,
                  (self.second, self.final))
        holds = (None, self.first, None, self.second, None)
        # Segment k holds the samples with m[k] <= t < m[k + 1]: on sorted times, a slice.
        edges = np.searchsorted(t, m, side='left')
        for k in range(5):
            i, j = int(edges[k]), int(edges[k + 1])
            if i >= j:
                continue
            if pieces[k] is not None:
                share = self.landing if k == 4 else (self.brake if k == 2 else 1.0)
                out[i:j] = self._ramp(t[i:j] - m[k], *pieces[k], self.c * share)
            else:
                out[i:j] = holds[k]
        return out


@dataclass(frozen=True)
class ShapedMove:
    """
    A reference sampled every :data:`GRID_STEP` from ``t0``, at rest on ``target`` after.

    Same interface as :class:`~spa_gripper.core.control.trajectory.SmoothMove`:
    ``sample(t)``, ``duration``, ``end_time``, ``target``.  Between samples the angle
    is a cubic Hermite interpolant; acceleration and jerk come from the bending model
    and the profile's pressure, so the feedforward pressure is the profile's.

    Attributes
    ----------
    t0, duration : float
        Start and length, s.
    angle, rate, pressure : numpy.ndarray
        Angle (rad), angular rate (rad/s) and feedforward pressure (Pa) on the grid.
    model : BendingModel
        The model the reference was made with.

    """

    t0: float
    duration: float
    angle: np.ndarray
    rate: np.ndarray
    pressure: np.ndarray
    model: BendingModel
    final: float

    @property
    def end_time(self) -> float:
        """Time the move ends, s."""
        return self.t0 + self.duration

    @property
    def target(self) -> float:
        """Return the final angle, rad."""
        return self.final

    def sample(self, t: float) -> ReferencePoint:
        """Return the reference at time ``t`` (held at the ends)."""
        s = t - self.t0
        if s >= self.duration:
            return ReferencePoint(self.final)
        s = max(s, 0.0)
        h = GRID_STEP
        # On a grid point, the interval that starts there, whatever the rounding of t: the
        # feedforward rate is piecewise constant, and a time one ulp short of a point took
        # the interval before it (the control period is two grid steps, so every in-process
        # sample sits on a point: which slope each one got was floating-point noise).
        k = min(int(s / h + 1e-9), self.angle.size - 2)
        u = (s - k * h) / h
        y0, y1 = self.angle[k], self.angle[k + 1]
        v0, v1 = self.rate[k] * h, self.rate[k + 1] * h
        u2, u3 = u * u, u * u * u
        pos = (2 * u3 - 3 * u2 + 1) * y0 + (u3 - 2 * u2 + u) * v0 + \
            (-2 * u3 + 3 * u2) * y1 + (u3 - u2) * v1
        vel = ((6 * u2 - 6 * u) * y0 + (3 * u2 - 4 * u + 1) * v0 +
               (-6 * u2 + 6 * u) * y1 + (3 * u2 - 2 * u) * v1) / h
        p = self.pressure[k] + u * (self.pressure[k + 1] - self.pressure[k])
        p_dot = (self.pressure[k + 1] - self.pressure[k]) / h
        wn, z, b = self.model.omega_n, self.model.damping_ratio, self.model.pressure_gain
        acc = b * p - 2.0 * z * wn * vel - wn * wn * pos
        jerk = b * p_dot - 2.0 * z * wn * acc - wn * wn * vel
        return ReferencePoint(pos, vel, acc, jerk)


def plan_shaped_move(model: BendingModel, t0: float, start: ReferencePoint, target: float,
                     max_pressure: float, rate_coefficient: float,
                     atmospheric_pressure: float, min_pressure: float = 0.0,
                     min_step: float = math.radians(0.5),
                     landing: float = LANDING, brake: float = BRAKE,
                     smoothing: float = SMOOTHING) -> Optional[ShapedMove]:
    """
    Return the near-time-optimal reference from ``start`` to rest at ``target``.

    Parameters
    ----------
    model : BendingModel
        Bending model of the feedforward (the controller's).
    t0 : float
        Start time, s.
    start : ReferencePoint
        Reference state at ``t0`` (its feedforward pressure is where the profile starts).
    target : float
        Final angle, rad.
    max_pressure, min_pressure : float
        Bounds on the feedforward gauge pressure, Pa.
    rate_coefficient : float
        ``c`` in the pressure-rate limit ``|dP/dt| <= c (p_atm + P)**2``, 1/(Pa s)
        (the pump's isothermal gain at the motor speed the plan may use).
    atmospheric_pressure : float
        p_atm, Pa.
    min_step : float
        Moves smaller than this (rad) return None: the caller's smooth move is better
        for them (a bang-bang profile of a tiny step is all corners).
    landing : float
        Share of the rate the last ramp uses (:data:`LANDING`).
    brake : float
        Share of the rate the middle ramp, the brake, uses (:data:`BRAKE`).
    smoothing : float
        Width of the moving average that rounds the profile's corners, s
        (:data:`SMOOTHING`; 0 keeps the bang-bang corners).

    Returns
    -------
    ShapedMove or None
        None when no profile of the family arrives (the target's pressure outside the
        bounds, a tiny move, a start the profile cannot take): plan a smooth move.

    """
    final_pressure = target / model.static_gain
    if not (min_pressure <= final_pressure <= max_pressure) or \
            abs(target - start.position) < min_step or rate_coefficient <= 0.0:
        return None
    p0 = min(max(feedforward_pressure(model, start)[0], min_pressure), max_pressure)
    rising = target > start.position
    near, far = (max_pressure, min_pressure) if rising else (min_pressure, max_pressure)
    sim = _Discretised(model, GRID_STEP)
    wn = model.omega_n
    taps = max(1, int(round(smoothing / GRID_STEP)))

    def smoothed(profile: _Profile) -> np.ndarray:
        # The profile on the grid, up to the first sample after which the smoothed input
        # is constant (the final pressure): that sample's state is the arrival.  (Judged
        # any later, an error at the end would be damped out and look like arrival.)
        end = int(profile.duration / GRID_STEP) + taps + 1
        raw = profile.pressure(np.arange(end + 1) * GRID_STEP)
        if taps == 1:
            return raw
        # A causal moving average: the corners of the bang-bang profile become ramps of
        # the pressure rate that the motor (which lags its command) and the filter follow.
        padded = np.concatenate((np.full(taps - 1, raw[0]), raw))
        total = np.cumsum(np.concatenate(([0.0], padded)))
        return (total[taps:] - total[:-taps]) / taps

    def arrive(profile: _Profile) -> Tuple[float, float]:
        theta, omega = sim.final(start.position, start.velocity, smoothed(profile))
        return (theta - target) * wn, omega

    scale = max(abs(max_pressure - min_pressure), 1.0)
    # The four families (see the module docstring), the likelier first; the first that
    # arrives is taken (their regimes hardly overlap: a hold at a bound or not).
    families = (
        ('hold1', 'second'),   # to the near bound, hold, turn at a free pressure
        ('first', 'second'),   # turn at a free pressure twice, no holds
        ('hold1', 'hold2'),    # to the near bound, hold, to the far bound, hold
        ('first', 'hold2'),    # turn at a free pressure, to the far bound, hold
    )
    # The families that hold at the near bound cannot arrive when even their shortest
    # member (no hold, the hardest brake) carries the finger past the target: skipping
    # them saves the Newton and grid search that would fail (a 30 deg step: Design 1 8.3
    # -> 2.1 ms, Design 2 20.6 -> 7.4 ms; the same plans on 2016 cases of the four designs,
    # gains x0.7-1.3, starts 0-100 deg at rest or moving, targets 5-120 deg).
    shortest = _Profile(p0, near, 0.0, far, 0.0, final_pressure, rate_coefficient,
                        atmospheric_pressure, landing, brake)
    past = arrive(shortest)[0]
    holds_fit = not (past > 0.0 if rising else past < 0.0) or not _SKIP_HOLDS_PAST_TARGET
    best: Optional[_Profile] = None
    for free in families:
        if 'hold1' in free and not holds_fit:
            continue
        best = _solve(free, p0, near, far, final_pressure, rising, rate_coefficient,
                      atmospheric_pressure, arrive, scale, landing, wn, brake)
        if best is not None:
            break
    if best is None:
        return None
    pressure = smoothed(best)
    states = sim.states(start.position, start.velocity, pressure)
    angle, rate = states[:, 0], states[:, 1]
    # No swing past the ends (a start moving away from the target may carry on a little,
    # as far as its momentum takes it in half a second).
    reach = math.radians(1.0)
    high = max(start.position, target) + reach + 0.5 * max(start.velocity, 0.0)
    low = min(start.position, target) - reach + 0.5 * min(start.velocity, 0.0)
    if angle.max() > high or angle.min() < low:
        return None
    # A profile that holds at the final pressure with the finger already at rest (a fall
    # to the floor can) ends when the motion does.
    busy = np.nonzero((np.abs(angle - target) > 1e-6) | (np.abs(rate) > 1e-6) |
                      (np.abs(pressure - final_pressure) > 1e-3))[0]
    duration = (int(busy[-1]) + 1) * GRID_STEP if busy.size else 0.0
    if duration <= 0.0:
        return None
    return ShapedMove(t0, duration, angle, rate, pressure, model, target)


def _solve(free: Tuple[str, str], p0: float, near: float, far: float, final: float,
           rising: bool, c: float, p_atm: float, arrive, scale: float,
           landing: float, wn: float, brake: float = 1.0) -> Optional[_Profile]:
    """Newton on the two free parameters of one family; None if it does not converge."""
    lo_first, hi_first = (max(p0, final), near) if rising else (near, min(p0, final))
    lo_second, hi_second = (far, final) if rising else (final, far)
    # Holds up to four radians of the natural period: a longer one only waits for the
    # passive response to die out (a degenerate "solution" that arrives by waiting).
    longest = 4.0 / wn
    bounds = {'hold1': (0.0, longest), 'hold2': (0.0, longest), 'first': (lo_first, hi_first),
              'second': (lo_second, hi_second)}
    if any(b[0] > b[1] for b in bounds.values()):
        return None
    guess = {'hold1': 0.05, 'hold2': 0.05, 'first': 0.5 * (lo_first + hi_first),
             'second': 0.5 * (lo_second + hi_second)}
    units = {'hold1': 1.0, 'hold2': 1.0, 'first': scale, 'second': scale}

    def build(v: np.ndarray) -> _Profile:
        values = {'hold1': 0.0, 'hold2': 0.0, 'first': near, 'second': far}
        for name, x in zip(free, v):
            values[name] = x * units[name]
        return _Profile(p0, values['first'], values['hold1'], values['second'],
                        values['hold2'], final, c, p_atm, landing, brake)

    lo = np.array([bounds[n][0] / units[n] for n in free])
    hi = np.array([bounds[n][1] / units[n] for n in free])

    def residual(v: np.ndarray) -> np.ndarray:
        return np.array(arrive(build(v)))

    def newton(v: np.ndarray, iterations: int) -> Optional[np.ndarray]:
        r = residual(v)
        for _ in range(iterations):
            if np.max(np.abs(r)) < _TOLERANCE:
                return v
            jac = np.empty((2, 2))
            for j in range(2):
                dv = np.zeros(2)
                dv[j] = 1e-6 if v[j] + 1e-6 <= hi[j] else -1e-6
                jac[:, j] = (residual(v + dv) - r) / dv[j]
            try:
                step = np.linalg.solve(jac, r)
            except np.linalg.LinAlgError:
                return None
            # Damped: a parameter moves by at most a quarter of its range per iteration,
            # and the step halves until the residual falls (or the step is tiny).
            step = np.clip(step, -0.25 * (hi - lo), 0.25 * (hi - lo))
            norm = float(np.max(np.abs(r)))
            for _ in range(6):
                trial = np.clip(v - step, lo, hi)
                r_trial = residual(trial)
                if float(np.max(np.abs(r_trial))) < norm:
                    break
                step = 0.5 * step
            else:
                return None    # stuck (a bound, or no solution in this family)
            v, r = trial, r_trial
        return v if np.max(np.abs(r)) < _TOLERANCE else None

    first_guess = np.array([guess[n] / units[n] for n in free])
    found = newton(first_guess, 12)
    if found is None:
        # A coarse grid over the family seeds Newton from its best two points.
        axes = [np.linspace(lo[j], hi[j], 5) for j in range(2)]
        seeds = [np.array([a, b]) for a in axes[0] for b in axes[1]]
        seeds.sort(key=lambda v: float(np.max(np.abs(residual(v)))))
        for seed in seeds[:2]:
            found = newton(seed, 12)
            if found is not None:
                break
    return build(found) if found is not None else None
