# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Identification, W_T and the robust-stability test on seeded data with known truth (no ROS)."""

import math

import control
import numpy as np
import pytest
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.gains import LqiWeights
from spa_gripper.core.control.robustness import (
    bending_response, closed_loop, fit_weight, frequency_grid, multiplicative_deviations,
    robust_check, RobustnessWeight, weight_from_parameters)
from spa_gripper.core.errors import IdentificationError, RobustnessError
from spa_gripper.core.identification import bags
from spa_gripper.core.identification.damping import (
    fit_any_start, fit_second_order, free_response, nrmse_fit, simulate_bending, summarize_fits,
    summarize_parameter)
from spa_gripper.core.identification.records import load_csv, save_csv, StepExperiment
from spa_gripper.core.identification.step_protocol import (
    ABORTED, DONE, StepProtocol, StepProtocolConfig)
from spa_gripper.core.identification.subspace import identify_subspace
from spa_gripper.core.identification.synthetic import simulate_step_experiments
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.presets import load_robustness
from spa_gripper.core.model.units import STANDARD_ATMOSPHERE
from spa_gripper.core.sim.plant import GripperPlant


@pytest.fixture(scope='module')
def family(designs, pump):
    """Seven noisy step runs of the Design 1 family (the paper's P1-P7) and their truths."""
    return simulate_step_experiments(designs['design1'], pump, count=7, seed=11)


@pytest.fixture(scope='module')
def identified(family):
    runs, _ = family
    return [fit_second_order(r) for r in runs], [identify_subspace(r) for r in runs]


def test_damping_and_frequency_are_recovered(family, identified):
    runs, truths = family
    fits, _ = identified
    for fit, truth in zip(fits, truths):
        assert abs(fit.damping_ratio - truth.damping_ratio) <= 0.02, fit.name
        assert abs(fit.natural_frequency / truth.omega_n - 1.0) <= 0.02, fit.name
        assert abs(fit.static_gain / truth.static_gain - 1.0) <= 0.02, fit.name
        assert fit.fit_percent > 95.0
    summary = summarize_fits(fits)
    true_zetas = [t.damping_ratio for t in truths]
    assert summary.damping_ratio.nominal == pytest.approx(np.mean(true_zetas), abs=0.01)
    assert summary.damping_ratio.ci_low < np.mean(true_zetas) < summary.damping_ratio.ci_high
    # The family is drawn from zeta 0.6 +- 0.1: the observed perturbation cannot exceed it much.
    assert 0.0 < summary.damping_ratio.perturbation <= 0.12


def test_fit_with_fixed_wn_and_gain_only_moves_zeta(family):
    runs, truths = family
    fit = fit_second_order(runs[0], natural_frequency=truths[0].omega_n,
                           static_gain=truths[0].static_gain, fit_natural_frequency=False,
                           fit_static_gain=False, fit_dead_time=False)
    assert fit.fitted == ('damping_ratio',)
    assert fit.natural_frequency == truths[0].omega_n
    assert abs(fit.damping_ratio - truths[0].damping_ratio) <= 0.02


@pytest.mark.parametrize('zeta', [0.45, 0.6, 1.3])
def test_a_record_that_starts_moving_is_fitted_whatever_its_start(zeta):
    # A finger still swinging at the first sample (0.1 rad off, 0.5 rad/s), a flex offset
    # and a pressure already high there: no sample is a rest, and the fit still finds it.
    wn, gain = 4.0, 3.0e-5
    t = np.arange(0.0, 5.0, 0.01)
    pressure = 4.0e3 + np.where(t < 1.0, 10.0e3 * t, np.where(t < 2.5, 10.0e3, 25.0e3))
    angle = simulate_bending(t, pressure, wn, zeta, gain, 0.0, 0.0, 0.0) + \
        free_response(t, wn, zeta, 0.1, 0.5) + math.radians(0.7)
    fit = fit_any_start(StepExperiment('swinging', t, pressure, angle, pressure, 'pressure'),
                        0.9 * wn)
    assert fit.damping_ratio == pytest.approx(zeta, rel=1e-3)
    assert fit.natural_frequency == pytest.approx(wn, rel=1e-3)
    assert fit.static_gain == pytest.approx(gain, rel=1e-3)
    assert fit.fit_percent > 99.9
    # The same record read from its first sample as a rest (fit_second_order) is worse off.
    rest = fit_second_order(StepExperiment('swinging', t, pressure, angle, pressure,
                                           'pressure'), 0.9 * wn, gain, fit_dead_time=False)
    assert abs(rest.damping_ratio - zeta) > 10 * abs(fit.damping_ratio - zeta)


def test_free_response_starts_where_it_is_told_and_decays():
    t = np.linspace(0.0, 20.0, 2001)
    for zeta in (0.3, 1.0, 2.0):
        e = free_response(t, 2.0, zeta, 0.2, -0.1)
        assert e[0] == pytest.approx(0.2)
        start = free_response(np.array([0.0, 1e-7]), 2.0, zeta, 0.2, -0.1)
        assert (start[1] - start[0]) / 1e-7 == pytest.approx(-0.1, abs=1e-4)
        assert abs(e[-1]) < 1e-3
        # It solves e'' + 2 zeta wn e' + wn^2 e = 0.
        d1, d2 = np.gradient(e, t), np.gradient(np.gradient(e, t), t)
        assert np.max(np.abs((d2 + 4.0 * zeta * d1 + 4.0 * e)[5:-5])) < 2e-3


def test_summary_confidence_interval_is_student_t():
    # Mean 2, sample std 1 over 4 values: half width t(0.975, 3) / 2 = 1.5912.
    s = summarize_parameter([1.0, 2.0, 3.0, 2.0 + math.sqrt(0.0)] + [], 0.95)
    values = np.array([1.0, 2.0, 3.0, 2.0])
    half = 3.182446305284263 * values.std(ddof=1) / 2.0
    assert s.nominal == pytest.approx(2.0)
    assert s.ci_high - s.nominal == pytest.approx(half, rel=1e-9)
    assert s.perturbation == pytest.approx(1.0)
    with pytest.raises(IdentificationError):
        summarize_parameter([])


def test_n4sid_fits_the_estimation_data(family, identified):
    runs, _ = family
    _, models = identified
    for run, model in zip(runs, models):
        assert model.fit_percent >= 90.0, model.name
        best = max(model.fits_by_order.values())
        # The stated criterion: the lowest order within 0.5 pp of the best.
        assert model.order == min(o for o, f in model.fits_by_order.items() if f >= best - 0.5)
        assert np.max(np.abs(np.linalg.eigvals(model.a))) < 1.0
        # The model's DC gain is the run's static gain.
        dc = model.frequency_response(np.array([1e-4]))[0].real
        u = run.uniform(model.dt)
        gain = (u.angle[-50:].mean() - u.angle[0]) / (u.pressure[-50:].mean() - u.pressure[0])
        assert dc == pytest.approx(gain, rel=0.03)


def test_weight_bounds_every_deviation_and_is_stable_minimum_phase(designs, identified):
    fits, models = identified
    summary = summarize_fits(fits)
    nominal = BendingModel(summary.natural_frequency.nominal, summary.damping_ratio.nominal,
                           summary.static_gain.nominal)
    omega = frequency_grid(nominal.omega_n, high=5.0)
    deviations = multiplicative_deviations([m.frequency_response(omega) for m in models],
                                           bending_response(nominal, omega))
    weight = fit_weight(omega, deviations, high_frequency_gain=2.0)
    assert np.all(weight.magnitude(omega) >= deviations)
    assert np.all(np.roots(weight.denominator).real < 0.0)
    assert np.all(np.roots(weight.numerator).real < 0.0)
    assert weight.high_frequency_gain >= 2.0
    # Tight, not a blanket: within a factor of three of the envelope on most of the grid.
    ratio = weight.magnitude(omega) / deviations.max(axis=0)
    assert np.median(ratio) < 3.0


def test_weight_validation():
    with pytest.raises(RobustnessError, match='stable'):
        RobustnessWeight((1.0,), (1.0, -1.0))
    with pytest.raises(RobustnessError, match='minimum phase'):
        RobustnessWeight((1.0, -2.0), (1.0, 1.0))
    with pytest.raises(RobustnessError, match='proper'):
        RobustnessWeight((1.0, 1.0, 1.0), (1.0, 1.0))
    with pytest.raises(RobustnessError, match='finite'):
        RobustnessWeight((math.nan,), (1.0,))
    with pytest.raises(RobustnessError, match='together'):
        weight_from_parameters([1.0], [])
    assert weight_from_parameters([], None) is None
    with pytest.raises(RobustnessError):
        fit_weight(np.array([1.0, 2.0, 3.0, 4.0]), np.array([[0.1, 0.2, math.nan, 0.1]]))


def test_closed_loop_model_is_the_implemented_controller(designs, pump):
    # The loop the robust test analyses must be the code that runs: same response to a
    # disturbance on the measured angle, to machine precision, at an operating point.
    cfg = ControllerConfig(designs['design2'], pump)
    ctrl = FingerController(cfg)
    design = ctrl.gains
    theta0 = math.radians(45.0)
    p0 = theta0 / cfg.model.bending.static_gain
    x = np.array([theta0, 0.0, p0])
    ctrl.step(theta0, p0, 0.0)
    ctrl.set_reference(theta0, 0.0, 0.0, 0.0)
    n, kick = 300, math.radians(0.5)
    implemented = []
    for k in range(1, n):
        ctrl.step(x[0] + (kick if k == 5 else 0.0), x[2], k * cfg.dt)
        implemented.append(x[0] - theta0)
        x = design.Ad @ x + design.Bd[:, 0] * ctrl.last_rate
    u = np.zeros(n - 1)
    u[4] = kick
    linear = control.forced_response(closed_loop(design), T=np.arange(n - 1) * cfg.dt,
                                     U=u).outputs[0]
    assert np.max(np.abs(np.array(implemented) - linear)) < 1e-12
    assert np.max(np.abs(linear)) > 1e-5


def test_robust_check_analytic_constant_weight(designs, pump):
    # With W_T = c the test is c ||T||_inf, and T(1) = 1 (integral action: no static error).
    design = FingerController(ControllerConfig(designs['design1'], pump)).gains
    one = robust_check(design, RobustnessWeight((1.0,), (1.0,)))
    half = robust_check(design, RobustnessWeight((0.5,), (1.0,)))
    assert half.peak == pytest.approx(0.5 * one.peak, rel=1e-6)
    assert one.complementary[0] == pytest.approx(1.0, abs=1e-3)
    assert one.peak == pytest.approx(one.complementary_peak, rel=1e-3)


@pytest.mark.parametrize('name', ['design1', 'design2', 'design3', 'design4'])
def test_default_designs_pass_with_their_preset_weight(designs, pump, name):
    group = load_robustness(name)
    weight = weight_from_parameters(group['weight_numerator'], group['weight_denominator'])
    result = robust_check(FingerController(ControllerConfig(designs[name], pump)).gains, weight)
    assert result.passed, result.summary()
    assert result.margin > 0.1


def test_an_aggressive_design_fails(designs, pump):
    group = load_robustness('design1')
    weight = weight_from_parameters(group['weight_numerator'], group['weight_denominator'])
    aggressive = ControllerConfig(designs['design1'], pump, weights=LqiWeights(
        angle=math.radians(0.2), pressure_rate=1.0e6))
    result = robust_check(FingerController(aggressive).gains, weight)
    assert not result.passed
    assert result.peak > 1.5
    assert 'FAIL' in result.summary()


def test_the_preset_weight_still_bounds_a_fresh_family(designs, pump):
    # The committed W_T came from seed 1; a different draw of the family must stay under it
    # where the step excites the finger (the grid the weight was fitted on).
    runs, _ = simulate_step_experiments(designs['design1'], pump, count=5, seed=99)
    group = load_robustness('design1')
    weight = weight_from_parameters(group['weight_numerator'], group['weight_denominator'])
    d = designs['design1']
    nominal = BendingModel(d.true_natural_frequency, d.damping_ratio, d.static_gain)
    omega = frequency_grid(nominal.omega_n, high=5.0)
    deviations = multiplicative_deviations(
        [identify_subspace(r).frequency_response(omega) for r in runs],
        bending_response(nominal, omega))
    assert np.all(weight.magnitude(omega) >= deviations)


def test_bag_and_csv_of_the_same_run_give_the_same_fit(tmp_path, family):
    runs, _ = family
    run = runs[2]
    t0 = 1.8e9 + 0.125   # absolute ROS time stamps, as a live recording has them
    joints = [(t0 + t, a) for t, a in zip(run.time, run.angle)]
    pressures = [(t0 + t, p + STANDARD_ATMOSPHERE) for t, p in zip(run.time, run.pressure)]
    commands = [(t0 + t, c) for t, c in zip(run.time, run.command)]
    csv_run = load_csv(save_csv(bags.align_streams('P3', joints, pressures, commands),
                                tmp_path / 'P3.csv'))
    for storage in ('sqlite3', 'mcap'):
        bag = bags.write_bag(tmp_path / f'P3_{storage}', 'left', joints, pressures, commands,
                             storage=storage)
        bag_run = bags.load_bag(bag, 'left')
        np.testing.assert_allclose(bag_run.angle, csv_run.angle, rtol=0, atol=1e-12)
        np.testing.assert_allclose(bag_run.time, csv_run.time, rtol=0, atol=1e-6)
        a, b = fit_second_order(bag_run), fit_second_order(csv_run)
        assert a.damping_ratio == pytest.approx(b.damping_ratio, abs=1e-6)
        assert a.natural_frequency == pytest.approx(b.natural_frequency, rel=1e-6)
    with pytest.raises(IdentificationError, match='right'):
        bags.load_bag(tmp_path / 'P3_sqlite3', 'right')


def test_csv_errors_are_clear(tmp_path, family):
    runs, _ = family
    good = save_csv(runs[0], tmp_path / 'ok.csv')
    assert load_csv(good).name == 'P1'
    bad_header = tmp_path / 'header.csv'
    bad_header.write_text('time_s,angle_rad\n0,0\n')
    with pytest.raises(IdentificationError, match='columns'):
        load_csv(bad_header)
    text = good.read_text().splitlines()
    text[5] = '0.04,abc,0.1,100'
    not_number = tmp_path / 'nan.csv'
    not_number.write_text('\n'.join(text))
    with pytest.raises(IdentificationError, match='not four numbers'):
        load_csv(not_number)
    text[5] = '0.04,nan,0.1,100'
    not_number.write_text('\n'.join(text))
    with pytest.raises(IdentificationError, match='non-finite'):
        load_csv(not_number)
    with pytest.raises(IdentificationError, match='no such file'):
        load_csv(tmp_path / 'missing.csv')
    flat = StepExperiment('flat', np.arange(100) * 0.01, np.zeros(100), np.zeros(100),
                          np.zeros(100))
    with pytest.raises(IdentificationError, match='no step'):
        fit_second_order(flat)
    with pytest.raises(IdentificationError, match='increase'):
        StepExperiment('t', np.zeros(100), np.zeros(100), np.zeros(100), np.zeros(100))
    assert nrmse_fit(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 2.0])) == 100.0


def test_step_protocol_records_runs_and_vents(designs, pump):
    d = designs['design1']
    cfg = ControllerConfig(d, pump)
    proto = StepProtocol(StepProtocolConfig(30e3, pre_time=0.3, step_duration=2.0,
                                            rest_time=0.5, repeats=2, settle_time=0.5),
                         cfg, pump.atmospheric_pressure)
    plant = GripperPlant(d, pump, ('left',), seed=3)
    peak = 0.0
    for k in range(2000):
        m = plant.measure()[0]
        plant.set_command('left', proto.sample(k * 0.01, m.theta, m.pressure))
        plant.advance(0.01)
        peak = max(peak, plant.fingers[0].pressure)
        if proto.phase == DONE and plant.fingers[0].pressure < 500.0:
            break
    assert proto.phase == DONE
    assert [r.name for r in proto.finished] == ['P1', 'P2']
    assert all(len(r.joints) == 230 for r in proto.finished)
    assert peak < 32e3
    assert plant.fingers[0].pressure < 500.0   # vented after the last run


def test_step_protocol_aborts_on_overpressure_and_gaps(designs, pump):
    d = designs['design1']
    cfg = ControllerConfig(d, pump)
    proto = StepProtocol(StepProtocolConfig(30e3), cfg, pump.atmospheric_pressure)
    proto.sample(0.0, 0.0, 0.0)
    assert proto.sample(0.01, 0.5, 0.96 * d.safe_pressure) < 0.0   # vents
    assert proto.phase == ABORTED and 'above 95 %' in proto.message
    gap = StepProtocol(StepProtocolConfig(30e3), cfg, pump.atmospheric_pressure)
    gap.sample(0.0, 0.0, 0.0)
    gap.sample(1.0, 0.0, 0.0)
    assert gap.phase == ABORTED and 'stopped' in gap.message
    with pytest.raises(IdentificationError, match='step_pressure'):
        StepProtocol(StepProtocolConfig(d.safe_pressure), cfg, pump.atmospheric_pressure)
    with pytest.raises(IdentificationError, match='repeats'):
        StepProtocol(StepProtocolConfig(30e3, repeats=0), cfg, pump.atmospheric_pressure)


def test_identify_warns_when_the_runs_are_one_finger(family, identified):
    from spa_gripper.tools import identify
    fits, models = identified
    weight = RobustnessWeight((0.05, 0.4, 0.16), (0.012, 1.1, 1.0))
    nominal = BendingModel(1.9, 0.6, 3.0e-5)
    text = identify.report(fits, models, summarize_fits(fits), weight, nominal)
    assert 'almost no spread' not in text   # seven fingers of the family
    one = [fits[0]] * 3
    text = identify.report(one, models[:3], summarize_fits(one), weight, nominal)
    assert 'WARNING: the runs show almost no spread' in text
    # ... and then the fitted W_T is not written unless asked for (identify's main).
    assert identify.one_finger(summarize_fits(one))
    assert not identify.one_finger(summarize_fits(fits))


def test_identify_writes_one_fingers_block_or_the_familys(tmp_path, identified):
    import yaml

    from spa_gripper.core.model.presets import read_parameters
    from spa_gripper.tools import identify
    fits, _ = identified
    summary = summarize_fits(fits)
    weight = RobustnessWeight((0.05, 0.4, 0.16), (0.012, 1.1, 1.0))
    # One finger's runs: its controller's block only (bringup's name, any namespace).
    right = tmp_path / 'right.yaml'
    identify.write_parameters(right, summary, weight, 'recorded data', ['P1'], 'identified',
                              identify.parameters_scope('finger', 'right'))
    document = yaml.safe_load(right.read_text())
    assert list(document) == ['/**/controller_right']
    params = document['/**/controller_right']['ros__parameters']
    assert params['design']['damping_ratio'] == summary.damping_ratio.nominal
    assert params['robustness']['weight_numerator'] == [0.05, 0.4, 0.16]
    assert read_parameters(right)['design']['static_gain'] > 0.0   # the tools merge blocks
    # A family: every node; and without W_T, the preset's stays.
    family = tmp_path / 'family.yaml'
    identify.write_parameters(family, summary, None, 'simulated', ['P1'], 'identified',
                              identify.parameters_scope('all', 'left'))
    document = yaml.safe_load(family.read_text())
    assert list(document) == ['/**'] and 'robustness' not in document['/**']['ros__parameters']
    with pytest.raises(ValueError, match='scope'):
        identify.parameters_scope('both', 'left')
