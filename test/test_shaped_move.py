# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Near-time-optimal references: the bending model under a bang-bang pressure profile."""

import math

import numpy as np
import pytest
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.shaped_move import plan_shaped_move
from spa_gripper.core.control.trajectory import feedforward_pressure, plan_move, ReferencePoint
from spa_gripper.core.model.pump import PumpGain
from spa_gripper.core.sim.closed_loop import settling_time, simulate, step_metrics, Trace
from spa_gripper.core.sim.plant import FingerTruth, GripperPlant


def _setup(designs, pump, name):
    d = designs[name]
    config = ControllerConfig(d, pump)
    bending = config.model.bending
    gain = PumpGain(pump, d.chamber_volume)
    c = config.plan_rate_fraction * pump.max_motor_speed * gain.rate_coefficient
    return d, config, bending, gain, c


@pytest.mark.parametrize('name', ['design1', 'design2', 'design3', 'design4'])
@pytest.mark.parametrize('move', [(0.0, 90.0), (60.0, 0.0), (90.0, 30.0), (0.0, 10.0)])
def test_it_arrives_at_rest_inside_the_limits(designs, pump, name, move):
    d, config, bending, gain, c = _setup(designs, pump, name)
    ceiling = 0.95 * config.pressure_ceiling
    start, target = map(math.radians, move)
    shaped = plan_shaped_move(bending, 2.0, ReferencePoint(start), target, ceiling, c,
                              pump.atmospheric_pressure)
    if name == 'design4' and (target < start or move == (0.0, 10.0)):
        # The stiff finger behind a pump slow at low pressure: no profile of the family
        # brakes its falls, nor (at the gentle brake's rate) a small rise, and the
        # controller plans a smooth move instead.  At the full rate the small rise has one.
        assert shaped is None
        if target > start:
            assert plan_shaped_move(bending, 2.0, ReferencePoint(start), target, ceiling, c,
                                    pump.atmospheric_pressure, brake=1.0) is not None
        return
    assert shaped is not None
    times = np.arange(2.0, shaped.end_time + 0.5, 0.001)
    points = [shaped.sample(t) for t in times]
    assert points[0].position == pytest.approx(start, abs=1e-9)
    final = shaped.sample(shaped.end_time - 1e-9)
    assert final.position == pytest.approx(target, abs=1e-5)
    assert final.velocity == pytest.approx(0.0, abs=1e-3)
    pressure = np.array([feedforward_pressure(bending, p) for p in points])
    assert pressure[:, 0].min() >= -1.0 and pressure[:, 0].max() <= ceiling + 1.0
    # The rate limit of the isothermal pump at the planning speed (2 % for the
    # interpolation between grid points).
    limit = c * (pump.atmospheric_pressure + pressure[:, 0]) ** 2
    assert np.all(np.abs(pressure[:, 1]) <= 1.02 * limit + 1.0)
    angles = np.array([p.position for p in points])
    assert angles.max() <= max(start, target) + math.radians(1.0) + 1e-9
    assert angles.min() >= min(start, target) - math.radians(1.0) - 1e-9


def test_on_a_grid_point_the_rate_is_the_interval_that_starts_there(designs, pump):
    # The feedforward rate is constant per grid interval; every in-process sample sits on
    # a grid point (the period is two steps), where a time one ulp short took the interval
    # before: which slope a step got was rounding noise.
    from spa_gripper.core.control.shaped_move import GRID_STEP
    d, config, bending, gain, c = _setup(designs, pump, 'design1')
    shaped = plan_shaped_move(bending, 0.3, ReferencePoint(0.0), math.radians(90.0),
                              0.95 * config.pressure_ceiling, c, pump.atmospheric_pressure)
    for k in range(1, int(shaped.duration / GRID_STEP) - 1):
        t = shaped.t0 + k * GRID_STEP
        exact, short = shaped.sample(t), shaped.sample(float(np.nextafter(t, 0.0)))
        assert short.jerk == pytest.approx(exact.jerk, rel=1e-6, abs=1e-6)
        assert short.position == pytest.approx(exact.position, abs=1e-12)


def test_moves_that_cannot_reach_the_bound_skip_its_families_and_plan_the_same(
        designs, pump, monkeypatch):
    # A profile family that holds at the ceiling cannot arrive when even its shortest member
    # overshoots; skipping it (no Newton, no grid search) must give the very same plan.
    from spa_gripper.core.control import shaped_move
    tried = []
    solve = shaped_move._solve
    monkeypatch.setattr(shaped_move, '_solve',
                        lambda free, *a, **k: tried.append(free) or solve(free, *a, **k))
    for name in ('design1', 'design2', 'design3'):
        d, config, bending, gain, c = _setup(designs, pump, name)
        for start, target in ((0.0, 30.0), (20.0, 50.0), (0.0, 60.0), (60.0, 30.0)):
            args = (bending, 0.0, ReferencePoint(math.radians(start)), math.radians(target),
                    0.95 * config.pressure_ceiling, c, pump.atmospheric_pressure)
            tried.clear()
            skipped = plan_shaped_move(*args)
            families = list(tried)
            monkeypatch.setattr(shaped_move, '_SKIP_HOLDS_PAST_TARGET', False)
            full = plan_shaped_move(*args)
            monkeypatch.setattr(shaped_move, '_SKIP_HOLDS_PAST_TARGET', True)
            assert (skipped is None) == (full is None)
            if full is not None:
                assert skipped.duration == full.duration
                np.testing.assert_array_equal(skipped.pressure, full.pressure)
            if (name, start, target) == ('design1', 0.0, 30.0):
                assert ('hold1', 'second') not in families   # it was skipped here


@pytest.mark.parametrize('name', ['design1', 'design3', 'design4'])
def test_it_settles_sooner_than_the_smooth_move(designs, pump, name):
    d, config, bending, gain, c = _setup(designs, pump, name)
    ceiling = 0.95 * config.pressure_ceiling
    shaped = plan_shaped_move(bending, 0.0, ReferencePoint(0.0), math.pi / 2, ceiling, c,
                              pump.atmospheric_pressure)
    smooth = plan_move(bending, 0.0, ReferencePoint(0.0), math.pi / 2, ceiling,
                       lambda p: c / gain.rate_coefficient * gain.gain(p))
    t = np.arange(0.0, 4.0, 0.001)
    settle = [settling_time(t, [m.sample(x).position for x in t], math.pi / 2)
              for m in (shaped, smooth)]
    # The gentle brake (BRAKE) costs the reference some of its lead; the closed loop
    # gains it back in overshoot (benchmarks/step_response.py).
    assert settle[0] < 0.95 * settle[1]


def test_a_moving_start_is_carried_without_a_jump(designs, pump):
    d, config, bending, gain, c = _setup(designs, pump, 'design1')
    start = ReferencePoint(math.radians(40.0), -0.4, 0.0)
    shaped = plan_shaped_move(bending, 0.0, start, math.radians(10.0),
                              0.95 * config.pressure_ceiling, c, pump.atmospheric_pressure)
    assert shaped is not None
    first = shaped.sample(0.0)
    assert (first.position, first.velocity) == pytest.approx((start.position, -0.4), abs=1e-9)


def test_what_it_cannot_plan_is_left_to_the_smooth_move(designs, pump):
    d, config, bending, gain, c = _setup(designs, pump, 'design1')
    ceiling = 0.95 * config.pressure_ceiling
    args = (ceiling, c, pump.atmospheric_pressure)
    assert plan_shaped_move(bending, 0.0, ReferencePoint(0.3), 0.3 + 1e-3, *args) is None
    beyond = 1.05 * ceiling * bending.static_gain
    assert plan_shaped_move(bending, 0.0, ReferencePoint(0.0), beyond, *args) is None
    assert plan_shaped_move(bending, 0.0, ReferencePoint(0.0), 1.0, ceiling, 0.0,
                            pump.atmospheric_pressure) is None


@pytest.mark.parametrize('profile', ['shaped', 'shaped_falls'])
def test_the_controller_follows_a_shaped_move(designs, pump, profile):
    # A finger on the model: shaped rises settle sooner than smooth ones; shaped_falls
    # only changes the fall.
    d = designs['design1']
    results = {}
    for kind in ('smooth', profile):
        plant = GripperPlant(d, pump, ('left',), truths=[FingerTruth.nominal(d)], seed=2)
        ctrl = FingerController(ControllerConfig(d, pump, reference_profile=kind))
        trace = simulate(plant, {'left': ctrl}, 9.0,
                         lambda t: math.pi / 2 if 0.5 <= t < 4.5 else 0.0)['left']
        first = trace.time < 4.5
        rise = step_metrics(Trace(*(getattr(trace, k)[first] for k in Trace.__annotations__)),
                            math.pi / 2, 0.5)
        fall = trace.time >= 4.5
        fall_settle = settling_time(trace.time[fall] - 4.5, trace.theta[fall] + 1.0, 1.0,
                                    band=0.02 * math.pi / 2)
        results[kind] = (rise, fall_settle)
    rise, fall = results[profile]
    assert abs(math.degrees(rise.final) - 90.0) < 0.3 and rise.overshoot < 0.03
    if profile == 'shaped':
        assert rise.settling_time < 0.9 * results['smooth'][0].settling_time
    else:
        assert rise.settling_time == pytest.approx(results['smooth'][0].settling_time)
    assert fall < 0.8 * results['smooth'][1]


def test_a_bad_profile_name_is_refused(designs, pump):
    with pytest.raises(ValueError):
        ControllerConfig(designs['design1'], pump, reference_profile='fast')
