# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The calibration move: gains measured on free fingers, refused with an object, kept on file."""

from concurrent.futures import Executor, Future
from dataclasses import replace
import json
import math

import numpy as np
import pytest
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.errors import ConfigError, InvalidReferenceError
from spa_gripper.core.grasp.calibration import (
    CalibrationConfig, DAMPING_RESOLUTION, fit_damping, GainCalibration, load_calibration,
    load_gains, save_gains)
from spa_gripper.core.grasp.contact import ContactDetector
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.grasp.states import GripperState
from spa_gripper.core.identification.damping import simulate_bending
from spa_gripper.core.model.finger import BendingModel, FINGERS
from spa_gripper.core.model.presets import load_pump
from spa_gripper.core.sim.grasp_trials import (
    calibrate_free, coordinated_period, run_grasp, safe_grasp_force)
from spa_gripper.core.sim.objects import OBJECTS
from spa_gripper.core.sim.plant import GripperPlant


def _gripper(design, pump, seed, gain_error=0.3, obj=None, offset=0.0):
    plant = GripperPlant(design, pump, seed=seed, gain_error=gain_error)
    plant.place_object(obj, offset)
    coordinator = Coordinator(CoordinatorConfig(design, pump), plant.sensors.model.sample_period)
    controllers = {f: FingerController(ControllerConfig(design, pump)) for f in plant.names}
    return plant, coordinator, controllers


@pytest.mark.parametrize('seed', [0, 3, 8])
def test_free_fingers_calibrate_to_their_true_gains(designs, pump, seed):
    design = designs['design1']
    plant, coordinator, controllers = _gripper(design, pump, seed)
    calibrate_free(plant, coordinator, controllers)
    result = coordinator.calibration_result
    assert coordinator.state == GripperState.IDLE
    assert result.accepted, result.refusal
    assert coordinator.outcome.success and 'calibrated:' in coordinator.outcome.message
    for name, finger in zip(plant.names, plant.fingers):
        truth = finger.truth.static_gain
        assert result.gains[name] == pytest.approx(truth, rel=0.05)
        assert coordinator.static_gains[name] == result.gains[name]
        assert coordinator.detectors[name].calibrated
    # Open again afterwards: the fingers are back near 0.
    assert max(abs(f.state.theta) for f in plant.fingers) < math.radians(3.0)


@pytest.mark.parametrize('name', ['sponge', 'tomato', 'egg'])
def test_an_object_between_the_fingers_refuses_the_calibration(designs, pump, name):
    design = designs['design1']
    plant, coordinator, controllers = _gripper(design, pump, 1, obj=OBJECTS[name])
    calibrate_free(plant, coordinator, controllers)
    result = coordinator.calibration_result
    assert not result.accepted
    assert 'something' in result.refusal   # 'something is between' / 'touched something'
    assert coordinator.state == GripperState.IDLE
    assert not coordinator.outcome.success
    assert 'calibration refused' in coordinator.outcome.message and 'gains kept' in \
        coordinator.outcome.message
    assert coordinator.static_gains == {f: design.static_gain for f in FINGERS}


def test_calibrated_force_is_the_true_force(designs, pump):
    # The same wide-family fingers: with the design's gain the settled force misses the
    # request by more than 10 % somewhere; calibrated, every finger is within 10 %.
    design, obj = designs['design1'], OBJECTS['tomato']
    request = safe_grasp_force(obj)
    errors = {}
    for calibrate in (False, True):
        errors[calibrate] = []
        for seed in (20_000, 20_004, 20_008):
            r = run_grasp(design, pump, obj, 'force_limited', seed, 0.0, calibrate=calibrate,
                          gain_error=0.3)
            assert r.outcome == 'held', r.message
            errors[calibrate] += [abs(f - request) / request for f in r.settled_forces]
    assert max(errors[False]) > 0.10
    assert max(errors[True]) <= 0.10, errors[True]


def test_calibration_is_refused_while_holding(designs, pump):
    design = designs['design1']
    plant, coordinator, controllers = _gripper(design, pump, 2, gain_error=0.15,
                                               obj=OBJECTS['tomato'])
    t = plant.time
    while coordinator.state != GripperState.IDLE:
        t = coordinated_period(plant, coordinator, controllers, t)
    coordinator.grasp(t)
    while coordinator.state == GripperState.CLOSING:
        t = coordinated_period(plant, coordinator, controllers, t)
    assert coordinator.state == GripperState.HOLDING
    with pytest.raises(InvalidReferenceError, match='release it before calibrating'):
        coordinator.calibrate(t)
    assert coordinator.state == GripperState.HOLDING


def test_a_request_ends_the_calibration_without_gains(designs, pump):
    design = designs['design1']
    plant, coordinator, controllers = _gripper(design, pump, 4)
    t = plant.time
    while coordinator.state != GripperState.IDLE:
        t = coordinated_period(plant, coordinator, controllers, t)
    coordinator.calibrate(t)
    for _ in range(50):
        t = coordinated_period(plant, coordinator, controllers, t)
    assert coordinator.state == GripperState.CALIBRATING
    coordinator.command(0.0, t)
    assert coordinator.state == GripperState.MOVING and coordinator.calibration is None
    assert coordinator.calibration_result is None
    assert not any(d.calibrated for d in coordinator.detectors.values())


def _free_finger(model, gain, theta, rate, pressure, dt, substeps):
    """Advance a free linear finger of static gain ``gain`` one period; its (theta, rate)."""
    for _ in range(substeps):
        acc = model.omega_n ** 2 * (gain * pressure - theta) - \
            2.0 * model.damping_ratio * model.omega_n * rate
        rate += acc * dt / substeps
        theta += rate * dt / substeps
    return theta, rate


def test_the_level_fit_is_not_fooled_by_a_wandering_pressure(designs):
    # A slow finger (Design 2) that obeys the bending model with gain k under a pressure
    # wandering +-25 % at 0.3 Hz: the fit of theta = k y finds k; the ratio of the means
    # over the same window is several per cent off.
    d = designs['design2']
    model = BendingModel(d.identified_natural_frequency, d.damping_ratio, d.static_gain)
    cal = GainCalibration(CalibrationConfig(calibration_settle=0.6, calibration_window=1.0),
                          model, ['left'])
    k, base, dt, sub = 0.8 * model.static_gain, 6e3, 0.01, 10
    theta, rate, t = k * base, 0.0, 0.0   # at rest at the first pressure, as the fit assumes
    thetas, pressures = [], []
    while cal.level == 0:
        pressure = base * (1.0 + 0.25 * math.sin(2.0 * math.pi * 0.3 * t))
        cal.record('left', t, theta, pressure)   # each sample, as Coordinator.measure does
        cal.step(t > 4.0)
        if t > 4.6:
            thetas.append(theta)
            pressures.append(pressure)
        theta, rate = _free_finger(model, k, theta, rate, pressure, dt, sub)
        t += dt
    assert cal._sums['left'][0].gain() == pytest.approx(k, rel=0.01)
    ratio = sum(thetas) / sum(pressures)
    assert abs(ratio / k - 1.0) > 0.03


def test_detector_calibrate_rejects_bad_gains(designs):
    d = designs['design1']
    model = BendingModel(d.identified_natural_frequency, d.damping_ratio, d.static_gain)
    det = ContactDetector(CoordinatorConfig(d, load_pump()).contact_config(), model)
    for bad in (math.nan, math.inf, 0.0, -1e-6):
        with pytest.raises(ValueError, match='static gain'):
            det.calibrate(bad)
        assert det.static_gain == model.static_gain and not det.calibrated
    det.calibrate(1.1 * model.static_gain)
    assert det.calibrated
    assert det.static_pressure(0.5) == pytest.approx(0.5 / (1.1 * model.static_gain))


def test_use_static_gains_checks_every_finger_first(designs, pump):
    design = designs['design1']
    coordinator = Coordinator(CoordinatorConfig(design, pump), 0.01)
    k = design.static_gain
    for bad in ({'left': 1.1 * k}, {'left': 1.1 * k, 'right': 1.9 * k},
                {'left': 1.1 * k, 'right': math.nan}):
        with pytest.raises(ValueError):
            coordinator.use_static_gains(bad)
        assert coordinator.static_gains == {f: k for f in FINGERS}
    coordinator.use_static_gains({'left': 1.1 * k, 'right': 0.8 * k})
    assert coordinator.static_gains == {'left': 1.1 * k, 'right': 0.8 * k}


def test_gains_file_round_trip_and_refusals(tmp_path):
    path = tmp_path / 'sub' / 'gains.json'
    save_gains(str(path), 'design1', {'left': 3.1e-5, 'right': 2.9e-5})
    assert load_gains(str(path), 'design1') == {'left': 3.1e-5, 'right': 2.9e-5}
    assert json.loads(path.read_text())['unit'] == 'rad/Pa'
    with pytest.raises(ValueError, match="design 'design1'"):
        load_gains(str(path), 'design2')
    with pytest.raises(ValueError, match='cannot read'):
        load_gains(str(tmp_path / 'missing.json'), 'design1')
    path.write_text('{"design": "design1", "static_gains": {"left": "x"}}')
    with pytest.raises(ValueError, match='must be a number'):
        load_gains(str(path), 'design1')
    path.write_text('not json')
    with pytest.raises(ValueError, match='not JSON'):
        load_gains(str(path), 'design1')


def test_calibration_settings_are_checked(designs, pump):
    with pytest.raises(ValueError, match='below calibration_high_angle'):
        CalibrationConfig(calibration_low_angle=0.5, calibration_high_angle=0.4)
    with pytest.raises(ConfigError, match='calibration_high_angle'):
        CoordinatorConfig(replace(designs['design1'], max_angle=0.5), pump, close_angle=0.4,
                          calibration_high_angle=0.6)
    with pytest.raises(ConfigError, match='calibration_window'):
        CoordinatorConfig(designs['design1'], pump, calibration_window=math.nan)


def test_a_calibrated_finger_sees_contact_with_a_tighter_threshold(designs, pump):
    d = designs['design1']
    config = CoordinatorConfig(d, pump)
    det = ContactDetector(config.contact_config(),
                          BendingModel(d.identified_natural_frequency, d.damping_ratio,
                                       d.static_gain))
    for k in range(500):          # 5 s at 20 kPa: the prediction settles at k_s P
        det.measure(0.5, 20e3, 0.01 * k)
    nominal = det.threshold
    det.calibrate(d.static_gain * 1.001)
    # The threshold covers the bending the rule looks at: led by its rate (about 0 here).
    free = det.free_bending + det.lead_time * max(det.predicted_rate, 0.0)
    assert nominal == pytest.approx(config.contact_deficit +
                                    config.contact_deficit_fraction * free, rel=0.01)
    assert det.threshold == pytest.approx(
        config.contact_deficit + config.contact_calibrated_deficit_fraction * free, rel=1e-6)
    assert det.threshold < nominal


def test_the_default_grasp_of_a_calibrated_gripper_is_force_limited(designs, pump):
    design = designs['design1']
    plant, coordinator, controllers = _gripper(design, pump, 5, gain_error=0.15)
    t = plant.time
    while coordinator.state != GripperState.IDLE:
        t = coordinated_period(plant, coordinator, controllers, t)
    coordinator.grasp(t)
    assert coordinator.sequence.force_target is None            # the squeeze rule, uncalibrated
    coordinator.stop(t)
    coordinator.use_static_gains({f: design.static_gain * 1.05 for f in FINGERS})
    coordinator.grasp(t)
    assert coordinator.sequence.force_target == coordinator.config.calibrated_grasp_force
    assert coordinator.sequence.balance            # the gripper's own force may be balanced
    coordinator.grasp(t, force=2.0)
    assert coordinator.sequence.force_target == 2.0             # an explicit force stays
    assert not coordinator.sequence.balance        # max_effort: the largest per finger


def test_a_calibrated_default_grasp_holds_the_strawberry_gently(designs, pump):
    # The hold rule's verdict on the plant's true forces: held through the lift, settled at
    # <= 60 % and peaking at <= 70 % of the crush force; the uncalibrated squeeze rule on the
    # same fingers squeezes harder.
    design, obj = designs['design1'], OBJECTS['strawberry']
    for seed, offset in ((10_001, 0.0008), (10_005, -0.0012)):
        nominal = run_grasp(design, pump, obj, 'coordinated', seed, offset)
        gentle = run_grasp(design, pump, obj, 'coordinated', seed, offset, calibrate=True)
        assert gentle.outcome == 'held', gentle.message
        assert 'force-limited' in gentle.message and 'requested 1.30 N' in gentle.message
        assert max(gentle.settled_forces) <= 0.6 * obj.crush_force
        assert gentle.peak_force <= 0.7 * obj.crush_force
        assert gentle.hold_slide <= 1e-3
        assert min(nominal.settled_forces) > 1.1 * max(gentle.settled_forces)


def test_a_calibrated_sponge_comes_up_to_its_force_by_the_end_of_the_lift(designs, pump):
    # The sponge yields: the fingers still bend on into it at the end of the lift, where the
    # held force's lead brings the true force to within 10 % of the request (12-13 % short
    # without it, this seed: the worst of benchmarks/grasp_success.py's 50 sponges).
    design, obj = designs['design1'], OBJECTS['sponge']
    default = CoordinatorConfig(design, pump)
    target = default.calibrated_grasp_force
    for lead, within in ((default.hold_force_lead, True), (0.0, False)):
        config = replace(default, hold_force_lead=lead)
        result = run_grasp(design, pump, obj, 'coordinated', 10_183, 0.00052,
                           coordinator_config=config, calibrate=True)
        assert result.outcome == 'held', result.message
        errors = [abs(f / target - 1.0) for f in result.settled_forces]
        assert (max(errors) <= 0.1) == within, (lead, errors)


# -- the damping fit -------------------------------------------------------------------------
def _two_level_record(model, zeta, noise=0.0, seed=0):
    """A free finger of damping ``zeta`` driven through two pressure steps: (n, 3) samples."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 5.0, 0.01)
    pressure = np.where(t < 0.2, 0.0, np.where(t < 2.6, 25e3, 55e3))
    theta = simulate_bending(t, pressure, model.omega_n, zeta, model.static_gain, 0.0, 0.0, 0.0)
    theta = theta + rng.normal(0.0, noise, t.size)
    return np.column_stack([t + 100.0, theta, pressure])


@pytest.mark.parametrize('zeta', [0.45, 0.6, 0.75])
def test_the_damping_fit_recovers_a_known_damping(designs, zeta):
    d = designs['design4']
    model = BendingModel(d.identified_natural_frequency, d.damping_ratio, d.static_gain)
    fit = fit_damping({'left': _two_level_record(model, zeta, noise=math.radians(0.1))},
                      model, 0.5)
    assert fit.note == ''
    assert fit.damping_ratios['left'] == pytest.approx(zeta, abs=0.01)
    # Rounded to its resolution (a repeat calibration meets the controllers' design cache).
    fitted = fit.damping_ratios['left']
    assert fitted == pytest.approx(round(fitted / DAMPING_RESOLUTION) * DAMPING_RESOLUTION,
                                   abs=1e-9)
    assert len(repr(fitted)) <= 5   # 0.575, never 0.5750000000000001


def test_a_damping_far_off_the_design_or_no_step_is_not_taken(designs):
    d = designs['design4']
    model = BendingModel(d.identified_natural_frequency, d.damping_ratio, d.static_gain)
    flat = _two_level_record(model, 0.6)
    flat[:, 1:] = 0.0
    fit = fit_damping({'left': _two_level_record(model, 0.2), 'right': flat}, model, 0.5)
    assert fit.damping_ratios == {}
    assert "left damping fit 0.20 is over 50 % off the design's 0.60" in fit.note
    assert 'right damping not fitted' in fit.note and 'no step' in fit.note
    assert fit.note.endswith("the design's damping for left, right")


@pytest.mark.parametrize('name', ['design1', 'design4'])
def test_free_fingers_calibrate_to_their_true_damping(designs, pump, name):
    design = designs[name]
    plant, coordinator, controllers = _gripper(design, pump, 1001)
    calibrate_free(plant, coordinator, controllers)
    result = coordinator.calibration_result
    assert result.accepted and result.damping_note == '', result.damping_note
    for f, finger in zip(plant.names, plant.fingers):
        assert result.damping_ratios[f] == pytest.approx(finger.truth.damping_ratio, abs=0.02)
    assert coordinator.damping_ratios == result.damping_ratios
    assert f"zeta {result.damping_ratios['left']:.3f}" in coordinator.outcome.message


def test_a_refused_calibration_fits_no_damping_and_keeps_the_last(designs, pump):
    design = designs['design1']
    plant, coordinator, controllers = _gripper(design, pump, 1, obj=OBJECTS['tomato'])
    coordinator.use_damping_ratios({'left': 0.55})
    calibrate_free(plant, coordinator, controllers)
    assert not coordinator.calibration_result.accepted
    assert coordinator.calibration_result.damping_ratios == {}
    assert coordinator.damping_ratios == {'left': 0.55}


def _first_level_gain(designs, held_back, lost=(math.inf, math.inf)):
    """
    A free linear finger (gain 1.1 x the model's) held at the first level under a wandering
    pressure; return that level's fitted gain over the true one.

    Samples taken in ``[held_back)`` wait and then come together (the coordinator's loop held
    up); samples in ``[lost)`` never come.
    """
    d = designs['design1']
    model = BendingModel(d.identified_natural_frequency, d.damping_ratio, d.static_gain)
    cal = GainCalibration(CalibrationConfig(calibration_settle=0.6, calibration_window=1.0),
                          model, ['left'])
    k, dt, sub = 1.1 * model.static_gain, 0.01, 10
    theta, rate, t, pending = 0.0, 0.0, 0.0, []
    while cal.level == 0:
        pressure = 8e3 * (1.0 + 0.25 * math.sin(2.0 * math.pi * 0.7 * t))
        if not lost[0] <= t < lost[1]:
            pending.append((t, theta, pressure))
        if pending and not held_back[0] <= t < held_back[1]:
            for sample in pending:
                cal.record('left', *sample)
            pending.clear()
            cal.step(t > 4.0)
        theta, rate = _free_finger(model, k, theta, rate, pressure, dt, sub)
        t += dt
    return cal._sums['left'][0].gain() / k


def test_the_level_fit_runs_on_the_sample_stamps_through_a_stalled_loop(designs):
    # A free linear finger held at one level, its samples delivered in a burst after the
    # coordinator's loop was held up 0.3 s (the start-up gap): the level fit, which runs on
    # the samples' stamps, still finds the gain (on the loop's clock it restarted at rest
    # mid-level, on a wandering pressure, and a free finger's two levels came out 7 % apart).
    assert _first_level_gain(designs, held_back=(5.0, 5.3)) == pytest.approx(1.0, rel=0.01)


@pytest.mark.parametrize('lost', [(4.9, 5.02), (4.9, 5.05), (4.5, 4.7)])
def test_the_level_fit_integrates_through_lost_samples(designs, lost):
    # Samples missing for 0.12-0.2 s mid-level (a plant held up at start-up, the frames of
    # a pulled cable): the model response carries on across the gap.  Restarted at rest
    # there (the finger still moving), the level's gain came out 6-14 % off, and a fresh-
    # clone CI run's calibrate_on_start refused a free finger (levels 11 % apart).
    assert _first_level_gain(designs, held_back=(math.inf, math.inf), lost=lost) == \
        pytest.approx(1.0, rel=0.01)


def _held_level(designs, stall):
    """
    A free finger at the first level whose samples stop for ``stall`` s (its plant held up)
    right after it arrived, while the loop goes on asking; return the level's sums.
    """
    d = designs['design1']
    model = BendingModel(d.identified_natural_frequency, d.damping_ratio, d.static_gain)
    cal = GainCalibration(CalibrationConfig(calibration_settle=0.6, calibration_window=1.0),
                          model, ['left'])
    k, dt, sub = 1.1 * model.static_gain, 0.01, 10
    theta, rate, stamp, ticks = 0.0, 0.0, 0.0, 0
    while cal.level == 0:
        pressure = 8e3 * (1.0 + 0.25 * math.sin(2.0 * math.pi * 0.7 * stamp))
        cal.record('left', stamp, theta, pressure)
        for _ in range(int(round(stall / dt)) if ticks == 400 else 1):
            cal.step(ticks >= 400)      # at the level from the 400th period on
            ticks += 1
        theta, rate = _free_finger(model, k, theta, rate, pressure, dt, sub)
        stamp += dt
    return cal._sums['left'][0], k


def test_a_level_settles_and_averages_on_the_samples_clock(designs):
    # The plant held up 0.5 s right at the level's start (the loop asked 50 times meanwhile,
    # no sample came): the settle and the window still span 0.6 s and 1 s of the finger's
    # own time, every sample in the window counting once.
    level, k = _held_level(designs, stall=0.5)
    arrival = 400 * 0.01     # the newest sample when the loop saw the level
    assert level.first_stamp == pytest.approx(arrival + 0.6, abs=0.011)
    assert level.last_stamp - level.first_stamp == pytest.approx(1.0, abs=0.011)
    assert 99 <= level.count <= 101
    assert level.gain() == pytest.approx(k, rel=0.01)


def test_a_finger_that_leaves_the_level_starts_it_again(designs):
    d = designs['design1']
    model = BendingModel(d.identified_natural_frequency, d.damping_ratio, d.static_gain)
    cal = GainCalibration(CalibrationConfig(calibration_settle=0.2, calibration_window=0.5),
                          model, ['left'])
    gain = model.static_gain
    for i in range(200):
        stamp = 0.01 * i
        # At the level from sample 10; pushed off it at sample 50 (inside the window), back
        # at 60: the window counts from the second arrival only.
        theta = 0.3 if 50 <= i < 60 else 0.2
        cal.record('left', stamp, theta, theta / gain)
        cal.step(i >= 10 and not 50 <= i < 60)
        if cal.level:
            break
    level = cal._sums['left'][0]
    assert level.first_stamp == pytest.approx(0.59 + 0.2, abs=0.011)
    assert cal.level == 1


class _HeldFitter(Executor):
    """A fitter whose jobs run only when the test lets them."""

    def __init__(self):
        self.jobs = []

    def submit(self, fn, *args, **kwargs):
        future = Future()
        self.jobs.append((future, fn, args))
        return future

    def run_all(self):
        for future, fn, args in self.jobs:
            future.set_result(fn(*args))


def test_the_gripper_waits_for_a_fit_off_the_loop_and_gives_up_on_a_late_one(designs, pump):
    design = designs['design1']
    for let_it_run in (True, False):
        plant, _, controllers = _gripper(design, pump, 3)
        fitter = _HeldFitter()
        coordinator = Coordinator(CoordinatorConfig(design, pump),
                                  plant.sensors.model.sample_period, fitter)
        t = plant.time
        while not fitter.jobs:
            if coordinator.state == GripperState.IDLE:
                coordinator.calibrate(t)
            t = coordinated_period(plant, coordinator, controllers, t)
        # The verdict is in and the fingers open while the fit is under way.
        assert coordinator.state == GripperState.CALIBRATING
        assert coordinator.calibration.fit_pending
        for _ in range(300):   # 3 s: the fingers are open, the fit holds IDLE back
            t = coordinated_period(plant, coordinator, controllers, t)
        assert coordinator.state == GripperState.CALIBRATING
        if let_it_run:
            fitter.run_all()
        for _ in range(1000):   # a fit done: at once; a late one: settle_timeout after open
            if coordinator.state == GripperState.IDLE:
                break
            t = coordinated_period(plant, coordinator, controllers, t)
        assert coordinator.state == GripperState.IDLE
        result = coordinator.calibration_result
        assert result.accepted and set(result.gains) == set(FINGERS)
        if let_it_run:
            assert set(result.damping_ratios) == set(FINGERS) and not result.damping_note
        else:
            assert result.damping_ratios == {} and coordinator.damping_ratios == {}
            assert 'damping not fitted (not done 3 s after the fingers opened)' in \
                coordinator.outcome.message


def test_use_damping_ratios_checks_first(designs, pump):
    coordinator = Coordinator(CoordinatorConfig(designs['design1'], pump), 0.01)
    for bad in ({'left': 0.55, 'middle': 0.6}, {'left': 0.1}, {'right': math.nan}):
        with pytest.raises(ValueError):
            coordinator.use_damping_ratios(bad)
        assert coordinator.damping_ratios == {}
    coordinator.use_damping_ratios({'left': 0.55, 'right': 0.65})
    assert coordinator.damping_ratios == {'left': 0.55, 'right': 0.65}


def test_calibration_file_keeps_the_damping(tmp_path):
    path = tmp_path / 'gains.json'
    save_gains(str(path), 'design4', {'left': 3.1e-5, 'right': 2.9e-5}, {'left': 0.52})
    assert load_calibration(str(path), 'design4') == (
        {'left': 3.1e-5, 'right': 2.9e-5}, {'left': 0.52})
    # A file from before damping was kept: gains only.
    path.write_text('{"design": "design4", "static_gains": {"left": 3e-5, "right": 3e-5}}')
    assert load_calibration(str(path), 'design4') == ({'left': 3e-5, 'right': 3e-5}, {})
    path.write_text('{"design": "design4", "static_gains": {}, "damping_ratios": [0.5]}')
    with pytest.raises(ValueError, match='damping_ratios must be a mapping'):
        load_calibration(str(path), 'design4')
