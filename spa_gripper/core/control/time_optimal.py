# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The time-optimal step under the syringe pump's real limits.

The pump's pressure rate is not a constant: with ``p V = p_atm V0`` (isothermal)
``dP/dt = K p**2 omega`` with ``p`` the absolute pressure and ``omega`` the motor
speed, so ``1/p`` moves linearly with the plunger.  Over one time step at a motor
speed within ``+-omega_max`` the exact limit is ``|1/p[k-1] - 1/p[k]| <= d`` with
``d = K omega_max dt``.  That set is not convex.  It contains the linear set

    P[k] - P[k-1] <= d (2 q[k-1] p[k-1] - q[k-1]**2)      (rising)
    P[k-1] - P[k] <= d (2 q[k] p[k] - q[k]**2)            (falling)

for any linearisation points ``q`` (``p**2`` is convex, so its tangent lies below
it, and ``p[k] p[k-1] >= min(p[k], p[k-1])**2``): every solution of the linear
program is a trajectory the pump can make.  :func:`time_optimal_step` solves that
program for the shortest 2 % settling time, re-linearises at the solution and
repeats until the time stops falling (each round's solution is feasible for the
next, so the time never rises), then checks the final trajectory against the
exact limits (``spa_gripper.core.sim.step_trials.replay_on_plant`` also runs it on
the simulated plant).  The same program with
``p[k] p[k-1]`` bounded above by the chord of ``p**2`` over [p_atm, ceiling] (a
relaxation: it contains every pump trajectory) gives a lower bound: the
discretised optimum lies between the two.

The bending dynamics are exact for a pressure linear over each step (first-order
hold, the plant's own discretisation); the program is sparse (states as variables),
solved by scipy's HiGHS.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Tuple, Union

import numpy as np

from spa_gripper.core.control.trajectory import shortest_feasible
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.pump import PumpGain, SyringePump


@dataclass(frozen=True)
class PumpLimits:
    """
    The real limits of one finger's pump.

    Attributes
    ----------
    pump : SyringePump
        Pump (motor speed limit, stroke, bore, lead, atmosphere).
    chamber_volume : float
        Finger air volume, m^3.
    max_pressure : float
        Pressure ceiling, Pa gauge (the smaller of it and the full stroke's is used).
    motor_speed_fraction : float
        Share of the motor speed limit the trajectory may use (1: all of it).

    """

    pump: SyringePump
    chamber_volume: float
    max_pressure: float
    motor_speed_fraction: float = 1.0

    @property
    def gain(self) -> PumpGain:
        """Isothermal pump gain of this finger."""
        return PumpGain(self.pump, self.chamber_volume)

    @property
    def ceiling(self) -> float:
        """Highest reachable gauge pressure: the ceiling or the full stroke's, Pa."""
        return min(self.max_pressure, self.pump.max_pressure_by_stroke(self.chamber_volume))

    @property
    def max_motor_speed(self) -> float:
        """Motor speed the trajectory may use, rad/s."""
        return self.pump.max_motor_speed * self.motor_speed_fraction

    @property
    def rate_coefficient(self) -> float:
        """K in ``dP/dt = K p_abs**2 omega``, 1/(Pa rad)."""
        return self.gain.rate_coefficient

    def pressure_rate(self, gauge: float) -> float:
        """Largest |dP/dt| at gauge pressure ``gauge``, Pa/s."""
        return self.gain.gain(gauge) * self.max_motor_speed


@dataclass(frozen=True)
class TimeOptimalStep:
    """
    The result of :func:`time_optimal_step`.

    Attributes
    ----------
    settling_time : float
        Shortest 2 % settling time found under the exact limits, s (achievable:
        the trajectory below makes it).
    relaxed_settling_time : float
        The same under the relaxed rate limit, s: a lower bound on the optimum
        (the true optimum lies in between).
    time : numpy.ndarray
        Sample times, s.
    pressure : numpy.ndarray
        The optimal gauge pressure, Pa, at ``time``.
    angle : numpy.ndarray
        The bending model's angle under it, rad.
    motor_speed : numpy.ndarray
        Motor speed over each step (``len(time) - 1``), rad/s, from the exact
        isothermal relation.
    max_speed_ratio : float
        Largest ``|motor_speed| / limit`` (<= 1 + 1e-6 when feasible).
    rounds : int
        Linearisation rounds used.

    Notes
    -----
    The motor has no lag here: a lag only shrinks what the pump can do, so the
    time stays a lower bound for a lagging motor.
    :func:`spa_gripper.core.sim.step_trials.replay_on_plant` runs ``motor_speed``
    on the simulated finger (its own gas law, stroke and speed clip) as the check.

    """

    settling_time: float
    relaxed_settling_time: float
    time: np.ndarray
    pressure: np.ndarray
    angle: np.ndarray
    motor_speed: np.ndarray
    max_speed_ratio: float
    rounds: int

    @property
    def feasible(self) -> bool:
        """Return True when the trajectory keeps the exact motor-speed limit."""
        return self.max_speed_ratio <= 1.0 + 1e-6


# Band violation (relative to the target) still counted as inside: solver round-off.
_SLACK_TOLERANCE = 1e-7


class _StepProgram:
    """The sparse linear program of one step (see the module docstring)."""

    def __init__(self, model: BendingModel, target: float, limits: PumpLimits, dt: float,
                 band: float, hold_steps: int) -> None:
        from scipy.linalg import expm  # lazily: the nodes never plan a bound

        self.model, self.target, self.limits, self.dt = model, target, limits, dt
        self.band, self.hold_steps = band, hold_steps
        big = np.zeros((4, 4))
        big[:2, :3] = model.state_rows()
        big[2, 3] = 1.0
        phi = expm(big * dt)
        # x[k+1] = A x[k] + g P[k] + r (P[k+1] - P[k]), exact for P linear over the step.
        self.a = phi[:2, :2]
        self.g = phi[:2, 2]
        self.r = phi[:2, 3] / dt
        self.p_atm = limits.pump.atmospheric_pressure
        self.ceiling = limits.ceiling
        self.step_inverse = limits.rate_coefficient * limits.max_motor_speed * dt
        self.relaxed_step = limits.pressure_rate(self.ceiling) * dt
        self.static_pressure = target / model.static_gain

    def solve(self, n: int, points: Union[np.ndarray, str],
              polish: bool = False) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """
        Return (P[0..m], theta[0..m]) settling by step ``n`` (P[0] = theta[0] = 0), or None.

        ``points``: absolute pressures to linearise the rate limit at (a restriction),
        or ``'chord'`` or ``'ceiling'`` for the relaxations.
        ``polish``: among the solutions, the one closest to the target over the band
        (L1): the bare feasibility program returns a vertex that rides the band's
        edge with the motor reversing at full speed every step.
        """
        from scipy import optimize, sparse

        m = n + self.hold_steps
        # Variables: P[1..m], theta[1..m], omega[1..m]  (P[0] = theta[0] = omega[0] = 0).
        ip, it, io = 0, m, 2 * m
        nv = 3 * m
        rows, cols, vals = [], [], []
        a, g, r = self.a, self.g, self.r
        # Dynamics, 2 m equalities: theta[k+1] - a00 theta[k] - a01 omega[k]
        #   - (g0 - r0) P[k] - r0 P[k+1] = 0 (terms at k = 0 vanish).
        for k in range(m):
            for row_state, (var0, coeffs) in enumerate(((it, a[0]), (io, a[1]))):
                row = 2 * k + row_state
                rows.append(row)
                cols.append(var0 + k)
                vals.append(1.0)
                rows.append(row)
                cols.append(ip + k)
                vals.append(-r[row_state])
                if k > 0:
                    rows += [row, row, row]
                    cols += [it + k - 1, io + k - 1, ip + k - 1]
                    vals += [-coeffs[0], -coeffs[1], -(g[row_state] - r[row_state])]
        a_eq = sparse.csr_matrix((vals, (rows, cols)), shape=(2 * m, nv))
        b_eq = np.zeros(2 * m)
        # Rate limits, 2 m inequalities on consecutive pressures, each
        # next_up P[k+1] + prev_up P[k] <= const_up (rising) and the falling twin.
        rows, cols, vals, rhs = [], [], [], []
        d = self.step_inverse
        p_atm = self.p_atm
        chord_slope = d * (2.0 * p_atm + self.ceiling)
        for k in range(m):
            up, down = 2 * k, 2 * k + 1
            if isinstance(points, str) and points == 'ceiling':
                # |P[k+1] - P[k]| <= the rate at the ceiling: the loose relaxation.
                next_up, prev_up, const_up = 1.0, -1.0, self.relaxed_step
                next_down, prev_down, const_down = -1.0, 1.0, self.relaxed_step
            elif isinstance(points, str):
                # p^2 below its chord on [p_atm, p_ceiling], and p[k] p[k-1] below the
                # larger one squared: a relaxation (every pump trajectory satisfies it).
                next_up, prev_up, const_up = 1.0 - chord_slope, -1.0, d * p_atm ** 2
                next_down, prev_down, const_down = -1.0, 1.0 - chord_slope, d * p_atm ** 2
            else:
                # The tangent of p^2 at q: a restriction (see the module docstring).
                q0 = points[min(k, len(points) - 1)]
                q1 = points[min(k + 1, len(points) - 1)]
                next_up, prev_up = 1.0, -1.0 - 2.0 * d * q0
                const_up = d * (2.0 * q0 * p_atm - q0 * q0)
                next_down, prev_down = -1.0 - 2.0 * d * q1, 1.0
                const_down = d * (2.0 * q1 * p_atm - q1 * q1)
            rows += [up, down]
            cols += [ip + k, ip + k]
            vals += [next_up, next_down]
            if k > 0:
                rows += [up, down]
                cols += [ip + k - 1, ip + k - 1]
                vals += [prev_up, prev_down]
            rhs += [const_up, const_down]
        # Settled means in the band from step n on and at rest on the target by the end
        # of the hold (no pressure swing in its last steps, which the band cannot see).
        # The band is elastic: one slack s >= 0 (rad) widens it and the program minimises
        # s; s ~ 0 is feasible.  A feasible program solves much faster than HiGHS proves
        # an infeasible one.
        lo_band = self.target * (1.0 - self.band)
        hi_band = self.target * (1.0 + self.band)
        band_rows = np.arange(n - 1, m)
        count = band_rows.size
        slack = nv
        # Polishing: e[j] >= |theta[j] - target| over the band, minimised.
        errors = nv + 1
        nt = nv + 1 + (count if polish else 0)
        pairs = [(1.0, hi_band, slack), (-1.0, -lo_band, slack)]
        if polish:
            pairs += [(1.0, self.target, None), (-1.0, -self.target, None)]
        for index, (sign, bound, extra) in enumerate(pairs):
            base = 2 * m + index * count
            rows += list(base + np.arange(count))
            cols += list(it + band_rows)
            vals += [sign] * count
            rows += list(base + np.arange(count))
            cols += [slack] * count if extra is not None else list(errors + np.arange(count))
            vals += [-1.0] * count
            rhs += [bound] * count
        a_ub = sparse.csr_matrix((vals, (rows, cols)),
                                 shape=(2 * m + len(pairs) * count, nt))
        a_eq = sparse.hstack([a_eq, sparse.csr_matrix((2 * m, nt - nv))])
        terminal = sparse.csr_matrix(
            ([1.0, 1.0, 1.0], ([0, 1, 2], [ip + m - 1, it + m - 1, io + m - 1])),
            shape=(3, nt))
        a_eq = sparse.vstack([a_eq, terminal]).tocsr()
        b_eq = np.concatenate((b_eq, [self.static_pressure, self.target, 0.0]))
        # Scaling: pressures in units of the ceiling (rad per Pa is ~1e-5: unscaled, HiGHS's
        # tolerances left the dynamics off by 1e-4 rad per step), the rate rows with them.
        scale = self.ceiling
        columns = np.ones(nt)
        columns[ip:ip + m] = scale
        column_scale = sparse.diags(columns)
        row_scale = np.ones(a_ub.shape[0])
        row_scale[:2 * m] = 1.0 / scale
        a_ub = sparse.diags(row_scale) @ a_ub @ column_scale
        b_ub = np.array(rhs) * row_scale
        a_eq = (a_eq @ column_scale).tocsr()
        b_eq[2 * m] /= scale
        a_eq = sparse.diags(np.concatenate((np.ones(2 * m), [1.0 / scale, 1.0, 1.0]))) @ a_eq
        bounds = [(0.0, 1.0)] * m + [(None, None)] * (2 * m)
        cost = np.zeros(nt)
        if polish:
            bounds += [(0.0, _SLACK_TOLERANCE * self.target)] + [(0.0, None)] * count
            cost[errors:] = 1.0
        else:
            bounds += [(0.0, None)]
            cost[slack] = 1.0
        res = optimize.linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq,
                               bounds=bounds, method='highs',
                               options={'primal_feasibility_tolerance': 1e-9})
        if res.status != 0 or res.x[slack] > _SLACK_TOLERANCE * self.target:
            return None
        return (np.concatenate(([0.0], res.x[ip:ip + m] * scale)),
                np.concatenate(([0.0], res.x[it:it + m])))

    def shortest(self, lo: int, hi: int, points: Union[np.ndarray, str]):
        """Smallest n in (lo, hi] with a solution (bisection), and it; (None, None) if none."""
        solutions = {}

        def feasible(n: int) -> bool:
            solutions[n] = self.solve(n, points)
            return solutions[n] is not None

        n = shortest_feasible(feasible, lo, hi)
        return (None, None) if n is None else (n, solutions[n])


def time_optimal_step(model: BendingModel, target: float, limits: PumpLimits,
                      dt: float = 0.01, band: float = 0.02, hold: float = 3.0,
                      horizon: float = 8.0, max_rounds: int = 8,
                      relaxation: str = 'chord') -> TimeOptimalStep:
    """
    Time-optimal ``band`` settling of a step from rest under the pump's exact limits.

    Parameters
    ----------
    model : BendingModel
        Bending dynamics (the truth, for a bound on that finger).
    target : float
        Step size, rad (> 0).
    limits : PumpLimits
        Pressure ceiling, stroke, motor speed and the isothermal pump gain.
    dt : float
        Time step, s.
    band : float
        Relative settling band.
    hold : float
        How long the angle must stay in the band, s.
    horizon : float
        Longest settling time searched, s.
    max_rounds : int
        Most re-linearisation rounds.
    relaxation : {'chord', 'ceiling'}
        The relaxation giving ``relaxed_settling_time``: ``p**2`` bounded by its
        chord over [p_atm, ceiling] (the tighter), or the pump's rate at the
        ceiling everywhere (the older linear-program bound, which
        test_time_optimal.py keeps as a cross-check).

    Returns
    -------
    TimeOptimalStep
        The achievable minimum (``settling_time``), the relaxed lower bound and
        the trajectory; ``settling_time`` is ``inf`` when nothing settles within
        ``horizon``.

    """
    if not target > 0.0:
        raise ValueError(f'target must be positive, got {target}')
    if relaxation not in ('chord', 'ceiling'):
        raise ValueError(f"relaxation must be 'chord' or 'ceiling', got {relaxation!r}")
    if not 0.0 < dt <= 0.05:
        raise ValueError(f'dt must lie in (0, 0.05] s, got {dt}')
    program = _StepProgram(model, target, limits, dt, band, int(round(hold / dt)))
    max_steps = int(round(horizon / dt))
    relaxed_n, _ = program.shortest(0, max_steps, relaxation)
    if relaxed_n is None:
        empty = np.zeros(0)
        return TimeOptimalStep(math.inf, math.inf, empty, empty, empty, empty, math.inf, 0)
    # First linearisation at ambient everywhere (the pump's slowest rate), then at
    # each solution in turn.
    points = np.full(max_steps + program.hold_steps + 1, program.p_atm)
    n, best = program.shortest(relaxed_n - 1, max_steps, points)
    rounds = 1
    if n is None:
        empty = np.zeros(0)
        return TimeOptimalStep(math.inf, relaxed_n * dt, empty, empty, empty, empty,
                               math.inf, rounds)
    while rounds < max_rounds and n > relaxed_n:
        rounds += 1
        new_n, new_best = program.shortest(relaxed_n - 1, n, best[0] + program.p_atm)
        if new_n is None or new_n >= n:
            # The old solution is feasible for the new linearisation; equal n: converged.
            if new_n is not None:
                best = new_best
            break
        n, best = new_n, new_best
    polished = program.solve(n, best[0] + program.p_atm, polish=True)
    pressure, angle = polished if polished is not None else best
    time = np.arange(pressure.size) * dt
    p_abs = pressure + program.p_atm
    speed = (1.0 / p_abs[:-1] - 1.0 / p_abs[1:]) / (limits.rate_coefficient * dt)
    ratio = float(np.max(np.abs(speed)) / limits.max_motor_speed)
    return TimeOptimalStep(n * dt, relaxed_n * dt, time, pressure, angle, speed, ratio, rounds)


def opening_bound(model: BendingModel, start: float, floor: float, ceiling: float,
                  limits: Optional[PumpLimits] = None, dt: float = 0.01, band: float = 0.02,
                  hold: float = 2.0, horizon: float = 8.0) -> float:
    """
    Shortest ``band`` settling of an opening from rest at ``start`` to 0.

    The pressure starts at the static pressure of ``start`` and stays in ``[floor,
    ceiling]``; ``floor`` 0 is venting to ambient, below 0 a bounded vacuum.  Without
    ``limits`` it may jump anywhere at every step (a bound for every pump); with them its
    rate is the pump's ``K p_abs**2 omega_max`` with ``p_abs**2`` bounded by its chord
    over the pressure range (a relaxation: every pump trajectory is in it, so the result
    is still a lower bound).  The angle must stay within ``band * start`` of 0 for
    ``hold`` s from the settling time on.

    Parameters
    ----------
    model : BendingModel
        Bending dynamics (the truth, for a bound on that finger).
    start : float
        Angle the opening starts from at rest, rad (> 0).
    floor, ceiling : float
        Gauge pressure bounds, Pa (``floor <= 0 < ceiling``).
    limits : PumpLimits, optional
        The pump whose rate limits the pressure (None: no rate limit).
    dt : float
        Time step, s (the pressure is held over each).
    band : float
        Relative settling band.
    hold : float
        How long the angle must stay in the band, s.
    horizon : float
        Longest settling time searched, s.

    Returns
    -------
    float
        The settling time, s (a multiple of ``dt``; ``inf`` beyond ``horizon``).

    Raises
    ------
    ValueError
        For a non-positive ``start`` or bounds that do not contain 0.

    """
    from scipy import optimize, sparse
    from scipy.linalg import expm

    if not start > 0.0:
        raise ValueError(f'start must be positive, got {start}')
    if not floor <= 0.0 < ceiling:
        raise ValueError(f'need floor <= 0 < ceiling, got [{floor}, {ceiling}] Pa')
    big = np.zeros((3, 3))
    big[:2, :] = model.state_rows()
    phi = expm(big * dt)
    a, g = phi[:2, :2], phi[:2, 2]          # x[k+1] = a x[k] + g P[k]
    hold_steps = int(round(hold / dt))
    x0 = np.array([start, 0.0])
    tolerance = band * start
    p0 = start / model.static_gain
    if limits is not None:
        # |P[k] - P[k-1]| <= d p_abs**2 <= d (c1 P + c0) on the chord of p_abs**2 over
        # [floor, max(ceiling, p0)], taken at the larger of the two pressures.
        p_atm = limits.pump.atmospheric_pressure
        lo, hi = p_atm + floor, p_atm + max(ceiling, p0)
        d = limits.rate_coefficient * limits.max_motor_speed * dt
        c1, c0 = d * (lo + hi), d * ((lo + hi) * p_atm - lo * hi)

    def feasible(n: int) -> bool:
        m = n + hold_steps
        # Variables: theta[1..m], omega[1..m], P[0..m-1]; 2 m dynamics equalities.
        it, io, ip = 0, m, 2 * m
        rows, cols, vals, rhs = [], [], [], np.zeros(2 * m)
        for k in range(m):
            for s, var0 in ((0, it), (1, io)):
                row = 2 * k + s
                rows += [row, row]
                cols += [var0 + k, ip + k]
                vals += [1.0, -g[s]]
                if k == 0:
                    rhs[row] = a[s] @ x0
                else:
                    rows += [row, row]
                    cols += [it + k - 1, io + k - 1]
                    vals += [-a[s, 0], -a[s, 1]]
        eq = sparse.csr_matrix((vals, (rows, cols)), shape=(2 * m, 3 * m))
        ub, ub_rhs = None, None
        if limits is not None:
            # Falling: P[k-1] - P[k] <= c1 P[k-1] + c0; rising: P[k] - P[k-1] <= c1 P[k] + c0.
            rows, cols, vals, ub_rhs = [], [], [], np.zeros(2 * m)
            for k in range(m):
                rows += [2 * k, 2 * k + 1]
                cols += [ip + k, ip + k]
                vals += [-1.0, 1.0 - c1]
                if k == 0:
                    ub_rhs[0] = c0 + (c1 - 1.0) * p0
                    ub_rhs[1] = c0 + p0
                else:
                    rows += [2 * k, 2 * k + 1]
                    cols += [ip + k - 1, ip + k - 1]
                    vals += [1.0 - c1, -1.0]
                    ub_rhs[2 * k] = ub_rhs[2 * k + 1] = c0
            ub = sparse.csr_matrix((vals, (rows, cols)), shape=(2 * m, 3 * m))
        bounds = [(None, None)] * (2 * m) + [(floor, ceiling)] * m
        for k in range(max(n, 1), m + 1):
            bounds[it + k - 1] = (-tolerance, tolerance)
        result = optimize.linprog(np.zeros(3 * m), A_ub=ub, b_ub=ub_rhs, A_eq=eq, b_eq=rhs,
                                  bounds=bounds, method='highs')
        return result.status == 0

    n = shortest_feasible(feasible, 0, int(round(horizon / dt)))
    return math.inf if n is None else n * dt
