# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The time-optimal step under the pump's isothermal rate limit (ROS-free)."""

from dataclasses import replace
import math

import numpy as np
import pytest
from scipy import optimize
from scipy.linalg import expm
from spa_gripper.core.control.finger_controller import ControllerConfig
from spa_gripper.core.control.time_optimal import opening_bound, PumpLimits, time_optimal_step
from spa_gripper.core.control.trajectory import shortest_feasible
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.pump import PumpGain

TARGET = math.pi / 2


def _theta_response_matrix(model: BendingModel, dt: float, n: int) -> np.ndarray:
    """Matrix G with theta[1..n] = G @ P[0..n-1] from rest, P held over each step."""
    big = np.zeros((3, 3))
    big[:2, :] = model.state_rows() * dt
    phi_full = expm(big)
    phi, gamma = phi_full[:2, :2], phi_full[:2, 2]
    # Markov parameters h[k] = [1 0] phi^k gamma.
    h = np.empty(n)
    x = gamma.copy()
    for k in range(n):
        h[k] = x[0]
        x = phi @ x
    g = np.zeros((n, n))
    for i in range(n):
        g[i, :i + 1] = h[i::-1]
    return g


def older_lp_bound(model: BendingModel, target: float, max_pressure: float,
                   max_pressure_rate: float, dt: float = 0.01, band: float = 0.02,
                   hold: float = 3.0, horizon: float = 8.0) -> float:
    """
    Return the older lower bound on the ``band`` settling time of a step to ``target``.

    An independent cross-check of :func:`time_optimal_step` (it was the package's bound
    before that one; only this test uses it now).

    The finger follows ``model`` from rest with the gauge pressure as input,
    bounded by ``0 <= P <= max_pressure`` and ``|dP/dt| <= max_pressure_rate``
    (P piecewise constant at ``dt``).  The bound is the smallest time ``N dt``
    from which the angle can stay inside ``target * (1 +- band)`` for
    ``hold`` seconds; each candidate ``N`` is a linear feasibility program.

    Parameters
    ----------
    model : BendingModel
        Bending dynamics (use the truth for a bound on the plant).
    target : float
        Step size, rad (> 0).
    max_pressure : float
        Pressure ceiling, Pa gauge.
    max_pressure_rate : float
        Pressure-rate limit, Pa/s (the pump at full speed).
    dt : float
        Time step, s.
    band : float
        Relative settling band.
    hold : float
        How long the angle must stay in the band, s.
    horizon : float
        Largest settling time searched, s.

    Returns
    -------
    float
        The minimum settling time, s (``inf`` if none within ``horizon``).

    """
    if target <= 0.0:
        raise ValueError('target must be positive')
    hold_steps = int(round(hold / dt))
    max_steps = int(round(horizon / dt))
    n_total = max_steps + hold_steps
    g_full = _theta_response_matrix(model, dt, n_total)
    lo_band, hi_band = target * (1.0 - band), target * (1.0 + band)

    def feasible(n: int) -> bool:
        m = n + hold_steps
        g = g_full[:m, :m]
        rows, rhs = [], []
        # theta[k] for k = n..m (index k-1 in g) inside the band.
        sel = g[n - 1:m]
        rows += [sel, -sel]
        rhs += [np.full(len(sel), hi_band), np.full(len(sel), -lo_band)]
        # Rate limit |P[k] - P[k-1]| <= rate dt, P[-1] = 0.
        diff = np.eye(m) - np.eye(m, k=-1)
        rows += [diff, -diff]
        rhs += [np.full(m, max_pressure_rate * dt)] * 2
        res = optimize.linprog(np.zeros(m), A_ub=np.vstack(rows), b_ub=np.concatenate(rhs),
                               bounds=[(0.0, max_pressure)] * m, method='highs')
        return res.status == 0

    n = shortest_feasible(feasible, 1, max_steps)
    return math.inf if n is None else n * dt


@pytest.fixture(scope='module')
def design2_step(designs, pump):
    d = designs['design2']
    bending = d.bending(omega_n=d.true_natural_frequency)
    limits = PumpLimits(pump, d.chamber_volume, d.safe_pressure)
    return bending, limits, time_optimal_step(bending, TARGET, limits, dt=0.02, hold=2.0,
                                              horizon=4.0)


def test_the_trajectory_keeps_the_exact_limits(design2_step):
    _, limits, step = design2_step
    assert step.feasible
    # Exact isothermal check, independent of the program: the plunger travel each
    # step implies a motor speed within the limit, and the pressure within [0, ceiling].
    gain = limits.gain
    plunger = np.array([gain.plunger_for_pressure(p) for p in step.pressure])
    lead = limits.pump.screw_lead / (2.0 * math.pi)
    speed = np.diff(plunger) / (lead * 0.02)
    assert np.max(np.abs(speed)) <= limits.pump.max_motor_speed * (1.0 + 1e-6)
    assert step.pressure.min() >= -1e-6 and step.pressure.max() <= limits.ceiling * (1 + 1e-9)
    # At rest on the target at the end, in the band from the settling time on.
    assert step.angle[-1] == pytest.approx(TARGET, abs=1e-6)
    assert step.pressure[-1] == pytest.approx(TARGET / design2_step[0].static_gain, rel=1e-6)
    settled = step.time >= step.settling_time - 1e-9
    # (the program counts 1e-7 of the target past the edge as round-off)
    assert np.all(np.abs(step.angle[settled] - TARGET) <= 0.02 * TARGET + 1e-6)
    assert np.abs(step.angle[step.time < step.settling_time - 0.03] - TARGET).max() > \
        0.02 * TARGET


def test_the_plant_makes_it(design2_step):
    # Replayed open loop on the simulated finger (its own gas law and clip), the
    # motor speeds reach the band within two steps of the bound.
    from spa_gripper.core.sim.step_trials import replay_on_plant
    bending, limits, step = design2_step
    replayed = replay_on_plant(step, bending, limits, TARGET)
    assert step.settling_time <= replayed <= step.settling_time + 0.04


def test_relaxations_bracket_the_optimum(design2_step, designs, pump):
    bending, limits, step = design2_step
    ceiling = time_optimal_step(bending, TARGET, limits, dt=0.02, hold=2.0, horizon=4.0,
                                relaxation='ceiling')
    assert ceiling.relaxed_settling_time <= step.relaxed_settling_time <= step.settling_time
    assert ceiling.settling_time == pytest.approx(step.settling_time)


def test_ceiling_relaxation_agrees_with_the_older_lp(design2_step, pump):
    # Cross-check where both apply: a constant rate (the pump's at the ceiling).  The
    # older LP holds the pressure over each step, this one ramps it: a step apart.
    bending, limits, _ = design2_step
    relaxed = time_optimal_step(bending, TARGET, limits, dt=0.02, hold=2.0, horizon=4.0,
                                relaxation='ceiling',
                                max_rounds=1)
    gain = PumpGain(pump, limits.chamber_volume)
    older = older_lp_bound(bending, TARGET, limits.max_pressure,
                           pump.max_motor_speed * gain.gain(limits.max_pressure),
                           dt=0.02, hold=2.0, horizon=4.0)
    assert relaxed.relaxed_settling_time == pytest.approx(older, abs=0.021)


def test_a_slower_motor_takes_longer(design2_step):
    bending, limits, step = design2_step
    from dataclasses import replace
    slow = time_optimal_step(bending, TARGET, replace(limits, motor_speed_fraction=0.5),
                             dt=0.02, hold=2.0, horizon=4.0)
    assert slow.settling_time > step.settling_time
    assert slow.max_speed_ratio <= 1.0 + 1e-6


def test_an_unreachable_target_has_no_bound(design2_step):
    bending, limits, _ = design2_step
    far = 1.2 * limits.ceiling * bending.static_gain
    step = time_optimal_step(bending, far, limits, dt=0.02, hold=1.0, horizon=2.0)
    assert step.settling_time == math.inf and step.relaxed_settling_time == math.inf


@pytest.mark.parametrize('kwargs', [{'target': 0.0}, {'target': -1.0}, {'dt': 0.0},
                                    {'dt': math.nan}, {'relaxation': 'tangent'}])
def test_bad_arguments_are_refused(design2_step, kwargs):
    bending, limits, _ = design2_step
    args = {'target': TARGET, **kwargs}
    target = args.pop('target')
    with pytest.raises(ValueError):
        time_optimal_step(bending, target, limits, **args)


def _free_return_entry(model, start: float, band: float) -> float:
    """When the unforced finger (P = 0 from rest at ``start``) first enters the band, s."""
    wn, zeta = model.omega_n, model.damping_ratio
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    t = np.arange(0.0, 10.0, 1e-4)
    theta = start * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    return float(t[np.argmax(np.abs(theta) < band * start)])


def test_an_opening_with_no_pump_limit_is_the_passive_return(designs, pump):
    # With P free in [0, ceiling], nothing opens faster than venting at once (every P >= 0
    # pushes the finger closed while it falls), and braking with P > 0 then holds it in
    # the band: the bound is the free response's first entry into the band.
    for name in ('design1', 'design4'):
        model = ControllerConfig(designs[name], pump).model.bending
        bound = opening_bound(model, math.radians(60.0), 0.0, 100e3, dt=0.005)
        assert bound == pytest.approx(_free_return_entry(model, math.radians(60.0), 0.02),
                                      abs=0.006)


def test_the_pump_and_a_vacuum_move_the_opening_bound_the_right_way(designs, pump):
    design = designs['design1']
    model = ControllerConfig(design, pump).model.bending
    limits = PumpLimits(pump, design.chamber_volume, design.safe_pressure)
    start = math.radians(60.0)
    free = opening_bound(model, start, 0.0, 100e3)
    vent = opening_bound(model, start, 0.0, 100e3, limits)
    vacuum = opening_bound(model, start, -20e3, 100e3, limits)
    slow = opening_bound(model, start, 0.0, 100e3, replace(limits, motor_speed_fraction=0.3))
    assert free < vent < slow      # a rate limit costs time, a slower motor more
    assert vacuum < vent           # pulling below ambient opens faster


def test_opening_bound_refuses_bad_arguments(designs, pump):
    model = ControllerConfig(designs['design1'], pump).model.bending
    with pytest.raises(ValueError):
        opening_bound(model, 0.0, 0.0, 100e3)
    with pytest.raises(ValueError):
        opening_bound(model, 1.0, 5e3, 100e3)
