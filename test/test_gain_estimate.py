# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The online static-gain estimate and the controller running on the finger as it is."""

import math

import numpy as np
import pytest
from spa_gripper.core.control.estimator import GAIN_RATIO_LIMITS, StaticGainEstimator
from spa_gripper.core.control.finger_controller import (
    ControllerConfig, ControlMode, FingerController)
from spa_gripper.core.control.planning import ReplanReason
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.sim.closed_loop import simulate, step_metrics
from spa_gripper.core.sim.plant import GripperPlant

DT = 0.01


def _finger_angles(model: BendingModel, gain_ratio: float, pressure: np.ndarray) -> np.ndarray:
    """Angles of a finger ``gain_ratio`` times as strong as the model under ``pressure``."""
    truth = BendingModel(model.omega_n, model.damping_ratio, gain_ratio * model.static_gain)
    wn, z, b = truth.omega_n, truth.damping_ratio, truth.pressure_gain
    theta, rate, out, sub = 0.0, 0.0, [], 20
    for p in pressure:
        for _ in range(sub):
            acc = b * p - 2.0 * z * wn * rate - wn * wn * theta
            rate += acc * DT / sub
            theta += rate * DT / sub
        out.append(theta)
    return np.array(out)


def _ramp(model: BendingModel, angle: float, seconds: float = 3.0) -> np.ndarray:
    t = np.arange(0.0, seconds, DT)
    return angle / model.static_gain * np.minimum(t / 0.5, 1.0)


@pytest.fixture
def model(designs):
    d = designs['design1']
    return BendingModel(d.true_natural_frequency, d.damping_ratio, d.static_gain)


@pytest.mark.parametrize('ratio', [0.75, 1.0, 1.2])
def test_the_ratio_is_learnt_from_a_move(model, ratio):
    pressure = _ramp(model, math.radians(60.0))
    angles = _finger_angles(model, ratio, pressure)
    estimate = StaticGainEstimator(model, DT)
    for theta, p in zip(angles, pressure):
        estimate.update(theta, p)
    assert estimate.ratio == pytest.approx(ratio, rel=0.01)


def test_near_zero_angles_teach_nothing(model):
    # Below min_angle the ratio is noise and sensor offset: a finger that reads 1 deg high
    # at 2 deg would look 50 % strong.
    estimate = StaticGainEstimator(model, DT)
    pressure = _ramp(model, math.radians(2.0))
    for theta, p in zip(_finger_angles(model, 1.5, pressure), pressure):
        estimate.update(theta + math.radians(1.0), p)
    assert estimate.ratio == 1.0


def test_a_stopped_finger_teaches_nothing_while_learning_is_off(model):
    # An object holds the finger at 20 deg while the pressure rises: said with learn=False
    # (the controller does while the coordinator streams), the ratio stays.
    estimate = StaticGainEstimator(model, DT)
    pressure = _ramp(model, math.radians(60.0))
    for theta, p in zip(_finger_angles(model, 1.1, pressure), pressure):
        estimate.update(theta, p)
    learnt = estimate.ratio
    for p in pressure:
        estimate.update(math.radians(20.0), p, learn=False)
    assert estimate.ratio == learnt
    estimate.update(float('nan'), pressure[-1])
    assert estimate.ratio == learnt


def test_the_ratio_stays_in_its_limits(model):
    pressure = _ramp(model, math.radians(30.0))
    for ratio, limit in ((3.0, GAIN_RATIO_LIMITS[1]), (0.2, GAIN_RATIO_LIMITS[0])):
        estimate = StaticGainEstimator(model, DT)
        for theta, p in zip(_finger_angles(model, ratio, pressure), pressure):
            estimate.update(theta, p)
        assert estimate.ratio == limit


def _finger(design, pump, scale, seed=3):
    """A plant finger ``scale`` times as strong as its draw from the family."""
    return GripperPlant(design, pump, ('left',), seed=seed, static_gain_scales=(scale,))


def _true_ratio(plant, ctrl):
    return plant.fingers[0].truth.static_gain / ctrl.bending.static_gain


@pytest.mark.parametrize('gain_ratio', [0.8, 1.25])
def test_the_controller_learns_the_finger_and_keeps_its_promises(designs, pump, gain_ratio):
    d = designs['design3']
    plant = _finger(d, pump, gain_ratio)
    ctrl = FingerController(ControllerConfig(d, pump))
    target = math.radians(60.0)
    trace = simulate(plant, {'left': ctrl}, 8.0, lambda t: 0.0 if t < 0.5 else target)['left']
    m = step_metrics(trace, target, 0.5)
    assert ctrl.gain_ratio == pytest.approx(_true_ratio(plant, ctrl), rel=0.03)
    assert abs(ctrl.gain_ratio - 1.0) > 0.1
    assert abs(m.final - target) < math.radians(0.3)
    assert m.overshoot < 0.03
    # What the controller reports is the gauge pressure, not the effective one it runs on.
    assert ctrl.estimate[2] == pytest.approx(trace.pressure[-1], abs=2e3)


def test_a_pressure_hold_holds_the_gauge_pressure_after_learning(designs, pump):
    d = designs['design3']
    plant = _finger(d, pump, 1.25)
    ctrl = FingerController(ControllerConfig(d, pump))
    simulate(plant, {'left': ctrl}, 6.0, lambda t: 0.0 if t < 0.5 else math.radians(60.0))
    assert ctrl.gain_ratio > 1.15
    hold = 30.0e3
    ctrl.set_pressure_hold(hold, plant.time)
    assert ctrl.mode == ControlMode.PRESSURE_HOLD
    for _ in range(300):
        meas = plant.measure()[0]
        plant.set_command('left', ctrl.step(meas.theta, meas.pressure, plant.time))
        plant.advance(DT)
    assert plant.fingers[0].pressure == pytest.approx(hold, abs=1.5e3)


def test_streaming_freezes_the_ratio(designs, pump):
    # Under the coordinator an object may stop the finger: the ratio must not read that as
    # a weak finger (which would push harder into the object).
    d = designs['design3']
    ctrl = FingerController(ControllerConfig(d, pump))
    ctrl.set_reference(math.radians(40.0), 0.0, 0.0, 0.0)
    pressure = 0.0
    for k in range(400):
        pressure = min(pressure + 500.0, 60.0e3)
        ctrl.step(math.radians(15.0), pressure, k * DT)
    assert ctrl.gain_ratio == 1.0


def test_retuning_keeps_the_ratio_and_learning_switched_off_returns_to_the_model(
        designs, pump):
    d = designs['design3']
    plant = _finger(d, pump, 1.25)
    ctrl = FingerController(ControllerConfig(d, pump))
    simulate(plant, {'left': ctrl}, 6.0, lambda t: 0.0 if t < 0.5 else math.radians(60.0))
    learnt = ctrl.gain_ratio
    assert learnt > 1.15
    kept = ctrl.retuned(ControllerConfig(d, pump, plan_rate_fraction=0.7))
    assert kept.gain_ratio == learnt
    np.testing.assert_allclose(kept.estimate, ctrl.estimate)
    off = ctrl.retuned(ControllerConfig(d, pump, gain_adaptation=False))
    assert off.gain_ratio == 1.0
    # The reported gauge pressure does not jump with the change of units.
    np.testing.assert_allclose(off.estimate, ctrl.estimate)
    meas = plant.measure()[0]
    off.step(meas.theta, meas.pressure, plant.time)
    assert off.gain_ratio == 1.0


def test_a_noisy_first_pressure_sample_at_rest_teaches_nothing(designs):
    # Sweep seed 14: the first pressure read 2.5 kPa on a finger at rest at 0 deg (Design 1:
    # 3 deg of model angle); the model started there, the ratio fell to its lower limit
    # before any move, and the 90 deg move was planned for a finger 40 % weak (20 s long).
    from spa_gripper.core.control.finger_controller import ControllerConfig
    from spa_gripper.core.model.presets import load_pump
    config = ControllerConfig(designs['design1'], load_pump())
    estimate = StaticGainEstimator(config.model.bending, config.dt)
    assert config.model.bending.static_gain * 2.5e3 > math.radians(3.0)
    ratios = [estimate.update(0.0, 2.5e3)] + [estimate.update(0.0, 0.0) for _ in range(50)]
    assert ratios == [1.0] * 51


def test_a_move_planned_for_a_stronger_finger_is_replanned_under_the_ceiling_it_has(
        designs, pump, monkeypatch):
    # Robustness sweep seed 12: a Design 2 finger 30 % weaker than the model, damped 0.44
    # (the model 0.6), on a 40 ms motor.  Its first 90 deg move is planned for the model's
    # gain; once the learnt gain puts the move's pressure beyond the ceiling the finger has,
    # the move is replanned under it, once.  Kept, the clock waited at the ceiling while the
    # finger built momentum, and the brake planned for the model came too late.
    from dataclasses import replace
    from spa_gripper.core.control import planning
    from spa_gripper.core.sim.plant import FingerTruth, SensorModel
    design = designs['design2']
    nominal = FingerTruth.nominal(design)
    truth = replace(nominal, omega_n=0.93 * nominal.omega_n, damping_ratio=0.44,
                    static_gain=0.7 * design.static_gain, leak_time_constant=90.0,
                    motor_time_constant=0.04)
    noise = SensorModel()
    noisy = replace(noise, flex_noise_std=2 * noise.flex_noise_std,
                    pressure_noise_std=2 * noise.pressure_noise_std)
    target = math.radians(90.0)

    def run():
        plant = GripperPlant(design, pump, ('left',), seed=3, truths=[truth],
                             sensor_model=noisy, pressure_limit=math.inf)
        controller = FingerController(ControllerConfig(design, pump))
        trace = simulate(plant, {'left': controller}, 8.0,
                         lambda t: 0.0 if t < 0.5 else target)['left']
        return controller, step_metrics(trace, target, 0.5)

    controller, m = run()
    assert ReplanReason.WEAK_FINGER in controller.replans.done
    assert m.overshoot <= 0.05
    assert m.peak_pressure <= controller.config.pressure_ceiling
    assert abs(m.final - target) < math.radians(0.5)
    # The same finger with the replan switched off: the overshoot the sweep reported.
    monkeypatch.setattr(planning, 'WEAK_FINGER_MARGIN', math.inf)
    kept, m_kept = run()
    assert ReplanReason.WEAK_FINGER not in kept.replans.done
    assert m_kept.overshoot > 0.05
    assert m.settling_time < m_kept.settling_time


def test_a_few_biased_samples_move_the_ratio_no_faster_than_its_rate_limit(model):
    # A first ramp's early samples may say the finger is half as strong (a slower,
    # more damped finger lags its model); the ratio follows them at most max_rate per
    # second, and a steady truth is still learnt.
    estimate = StaticGainEstimator(model, DT, max_rate=5.0)
    angle = math.radians(30.0)
    pressure = angle / model.static_gain
    estimate.update(angle, pressure)
    ratios = [estimate.update(0.5 * angle, pressure) for _ in range(4)]
    np.testing.assert_allclose(ratios, [0.95, 0.90, 0.85, 0.80], atol=1e-12)
    for _ in range(300):
        ratio = estimate.update(0.8 * angle, pressure)
    assert ratio == pytest.approx(0.8, abs=1e-3)
    unlimited = StaticGainEstimator(model, DT, max_rate=math.inf)
    unlimited.update(angle, pressure)
    assert unlimited.update(0.5 * angle, pressure) < 0.8   # one sample took it a quarter
