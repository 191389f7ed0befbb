# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The online motor-lag estimate, and the planned moves' feedforward leading by it."""

from dataclasses import replace
import math

import numpy as np
import pytest
from spa_gripper.core.control.estimator import MOTOR_LAG_CANDIDATES, MotorLagEstimator
from spa_gripper.core.control.finger_controller import (
    ControllerConfig, ControlMode, FEEDFORWARD_LEAD, FingerController, LAG_DEADBAND)
from spa_gripper.core.control.planning import ReplanReason
from spa_gripper.core.model.pump import PumpGain
from spa_gripper.core.sim.closed_loop import simulate, step_metrics
from spa_gripper.core.sim.plant import FingerTruth, GripperPlant, SensorModel

DT = 0.01


def _drive(design, pump, lag: float, commands, noise: bool = True, prior: float = 0.01,
           estimate=None) -> MotorLagEstimator:
    """Run the plant open loop on motor ``commands`` (rad/s per period); feed the estimate."""
    truth = replace(FingerTruth.nominal(design), motor_time_constant=lag)
    sensors = SensorModel() if noise else replace(SensorModel(), pressure_noise_std=1e-9,
                                                  flex_noise_std=1e-9)
    plant = GripperPlant(design, pump, ('left',), seed=3, truths=[truth],
                         sensor_model=sensors)
    gain = PumpGain(pump, design.chamber_volume)
    estimate = estimate or MotorLagEstimator(DT, prior, 450.0)
    applied = 0.0
    for omega in commands:
        pressure = plant.measure()[0].pressure
        estimate.update(pressure, applied)
        applied = omega * gain.gain(pressure)
        plant.set_command('left', omega)
        plant.advance(DT)
    return estimate


def _pulses(n: int = 12) -> list:
    """Rest, then n cycles of pumping up and back down, at two speeds (in range)."""
    out = [0.0] * 10
    for k in range(n):
        speed = 60.0 if k % 2 == 0 else 25.0
        out += [speed] * 20 + [0.0] * 10 + [-speed] * 20 + [0.0] * 10
    return out


@pytest.mark.parametrize('lag', [0.005, 0.01, 0.04, 0.08])
def test_the_lag_is_learnt_from_the_pressure_the_pump_delivers(designs, pump, lag):
    # Within 10 % (2 ms for the fast ones): a slow motor is far from the 10 ms prior.
    estimate = _drive(designs['design1'], pump, lag, _pulses())
    assert estimate.lag == pytest.approx(lag, abs=max(0.002, 0.1 * lag))


def test_without_noise_it_is_exact(designs, pump):
    estimate = _drive(designs['design1'], pump, 0.04, _pulses(6), noise=False)
    assert estimate.lag == pytest.approx(0.04, abs=0.002)


def test_the_spread_starts_at_the_prior_and_shrinks_with_evidence(designs, pump):
    # The cost is -2 log posterior: before any evidence its curvature is the prior's.
    estimate = MotorLagEstimator(DT, 0.01, 450.0, prior_std=0.02)
    assert estimate.spread == pytest.approx(0.02, rel=1e-6)
    assert _drive(designs['design1'], pump, 0.04, [0.0] * 100).spread == \
        pytest.approx(0.02, rel=1e-6)
    runs = [_drive(designs['design1'], pump, 0.04, _pulses(n)) for n in (1, 4, 12)]
    spreads = [r.spread for r in runs]
    assert spreads[0] < 0.02 and spreads[1] < spreads[0] and spreads[2] < spreads[1]
    # And it is the estimate's real uncertainty: the truth within three of them.
    assert spreads[2] < 0.005
    assert all(abs(r.lag - 0.04) < 3.0 * r.spread for r in runs)


def test_at_rest_the_prior_stands(designs, pump):
    # Nothing moves: every candidate predicts nothing, so nothing is evidence.
    estimate = _drive(designs['design1'], pump, 0.08, [0.0] * 300, prior=0.02)
    assert estimate.lag == pytest.approx(0.02, abs=1e-9)


def test_bad_samples_change_nothing_and_a_restart_keeps_what_was_learnt(designs, pump):
    estimate = _drive(designs['design1'], pump, 0.04, _pulses(3))
    learnt = estimate.lag
    estimate.update(math.nan, 1e4)
    estimate.update(5e4, math.inf)
    assert estimate.lag == learnt
    estimate.restart()
    assert estimate.lag == learnt
    # And it goes on learning after the restart.
    _drive(designs['design1'], pump, 0.04, _pulses(3), estimate=estimate)
    assert estimate.lag == pytest.approx(0.04, abs=0.004)


def test_the_estimate_stays_among_its_candidates(designs, pump):
    estimate = _drive(designs['design1'], pump, 0.3, _pulses())
    assert MOTOR_LAG_CANDIDATES[0] <= estimate.lag <= MOTOR_LAG_CANDIDATES[-1]
    assert estimate.lag > 0.09


def test_invalid_arguments_are_refused():
    with pytest.raises(ValueError):
        MotorLagEstimator(0.0, 0.01, 450.0)
    with pytest.raises(ValueError):
        MotorLagEstimator(DT, -0.01, 450.0)


def _step(design, pump, lag: float, **overrides):
    truth = replace(FingerTruth.nominal(design), motor_time_constant=lag)
    plant = GripperPlant(design, pump, ('left',), seed=5, truths=[truth])
    controller = FingerController(ControllerConfig(design, pump, **overrides))
    target = math.radians(90.0)
    trace = simulate(plant, {'left': controller}, 4.0,
                     lambda t: 0.0 if t < 0.5 else target)['left']
    return controller, step_metrics(trace, target, 0.5)


def test_the_controller_leads_by_the_lag_it_finds(designs, pump):
    # A motor four times slower than identified: learnt on the first move, led by.
    controller, slow = _step(designs['design4'], pump, 0.04)
    assert controller.lag_estimate.lag == pytest.approx(0.04, abs=0.008)
    assert controller.motor_lag == pytest.approx(
        controller.lag_estimate.lag - LAG_DEADBAND, abs=1e-12)
    assert controller.feedforward_lead == pytest.approx(FEEDFORWARD_LEAD + controller.motor_lag)
    _, blind = _step(designs['design4'], pump, 0.04, motor_lag_adaptation=False)
    assert slow.overshoot < blind.overshoot
    assert slow.overshoot <= 0.05


def test_a_motor_as_identified_keeps_the_identified_lead(designs, pump):
    controller, m = _step(designs['design4'], pump, 0.01)
    assert controller.motor_lag == pytest.approx(0.01)
    off, m_off = _step(designs['design4'], pump, 0.01, motor_lag_adaptation=False)
    assert off.motor_lag == 0.01
    assert m.settling_time == pytest.approx(m_off.settling_time, abs=0.011)


def test_retuning_keeps_the_estimate_unless_the_prior_changes(designs, pump):
    controller, _ = _step(designs['design4'], pump, 0.04)
    config = controller.config
    same = controller.retuned(replace(config, plan_rate_fraction=0.7))
    assert same.lag_estimate is controller.lag_estimate
    fresh = controller.retuned(replace(config, motor_lag=0.03))
    assert fresh.lag_estimate.lag == 0.03


def test_a_motor_found_slow_gets_the_slow_plan_rate_and_its_move_is_replanned_once(
        designs, pump):
    # A 40 ms motor on a controller told 10 ms, at rest with quiet sensors (so the first
    # plan is at the fast rate): the first move learns the lag on its first ramp and is
    # replanned, once, at the slow motor's rate, from its own reference (no jump).
    design = designs['design4']
    quiet = replace(SensorModel(), pressure_noise_std=1e-9, flex_noise_std=1e-9)
    truth = replace(FingerTruth.nominal(design), motor_time_constant=0.04)
    plant = GripperPlant(design, pump, ('left',), seed=4, truths=[truth], sensor_model=quiet)
    config = ControllerConfig(design, pump)
    controller = FingerController(config)
    assert controller.plan_rate_fraction == config.plan_rate_fraction
    target = math.radians(90.0)
    planned, replans, jump = [], 0, 0.0
    previous = None
    for k in range(300):
        t = plant.time
        if k == 50:
            controller.set_setpoint(target, t)
            planned.append(controller.replans.planned_fraction)
        m = plant.measure()[0]
        was = ReplanReason.SLOW_MOTOR in controller.replans.done
        plant.set_command('left', controller.step(m.theta, m.pressure, t))
        if ReplanReason.SLOW_MOTOR in controller.replans.done and not was:
            replans += 1
            jump = abs(controller.reference.position - previous)
        previous = controller.reference.position
        plant.advance(DT)
    assert planned == [config.plan_rate_fraction]
    assert replans == 1
    assert controller.replans.planned_fraction == config.slow_motor_rate_fraction
    assert controller.plan_rate_fraction == config.slow_motor_rate_fraction
    assert jump < math.radians(2.0)        # one period's progress, not a restart
    assert controller.mode == ControlMode.PLANNED_MOVE
    assert abs(math.degrees(plant.fingers[0].state.theta) - 90.0) < 5.0
    # The next move is planned at the slow rate from the start, and not replanned.
    controller.set_setpoint(math.radians(30.0), plant.time)
    assert controller.replans.planned_fraction == config.slow_motor_rate_fraction
    assert ReplanReason.SLOW_MOTOR not in controller.replans.done


def test_a_motor_as_identified_is_planned_fast_and_its_filter_gets_the_command(designs, pump):
    controller, m = _step(designs['design4'], pump, 0.01)
    config = controller.config
    assert controller.plan_rate_fraction == config.plan_rate_fraction
    assert controller.replans.planned_fraction == config.plan_rate_fraction
    assert ReplanReason.SLOW_MOTOR not in controller.replans.done
    # No lag beyond the identified one: the filter's input is the rate applied.
    assert controller.filter_rate == controller.last_rate
    assert m.overshoot <= 0.02


def test_a_replan_that_reads_the_target_out_of_reach_keeps_the_move(designs, pump):
    # Early in a first move the learnt gain is biased low; a replan for a slow motor on it
    # (sweep seed 9, Design 4: a ratio of 0.6) found the 90 deg target out of reach and
    # planned a 20 s creep, unreported.  The move under way stands instead, and a later
    # period, on the gain learnt further, replans it.
    design = designs['design4']
    controller = FingerController(ControllerConfig(design, pump))
    controller.step(0.0, 0.0, 0.0)
    controller.set_setpoint(math.radians(90.0), 0.0)
    move = controller.move
    controller._ratio = 0.6        # what the biased early estimate read
    controller.replans.planned_fraction = 1.0   # as if the motor had just been found slow
    controller._replan_if_needed(0.01)
    assert controller.move is move
    assert ReplanReason.SLOW_MOTOR not in controller.replans.done
    controller._ratio = 0.75       # the gain learnt further: the target is within reach
    controller._replan_if_needed(0.02)
    assert controller.move is not move
    assert controller.move.target == move.target
    assert ReplanReason.SLOW_MOTOR in controller.replans.done
    assert controller.replans.planned_fraction == controller.config.plan_rate_fraction


def test_a_replan_that_would_swing_past_the_target_keeps_the_move(designs, pump, monkeypatch):
    # Robustness sweep seeds 19, 21, 26: a 60 deg move under way fast, replanned for a slow
    # motor on a low early gain, found no shaped profile, and the smooth move that fitted
    # rose to 68-90 deg (13-49 % overshoot).  The move under way, which arrives, stands,
    # and the next periods try again, MAX_REPLAN_ATTEMPTS times at most.
    from spa_gripper.core.control import finger_controller, planning
    controller = FingerController(ControllerConfig(designs['design4'], pump))
    controller.step(0.0, 0.0, 0.0)
    target = math.radians(60.0)
    controller.set_setpoint(target, 0.0)
    move = controller.move
    controller.pace_clock.time = 0.5 * move.duration
    controller.reference = move.sample(move.t0 + controller.move_clock)
    assert math.degrees(controller.reference.velocity) > 100.0    # under way, fast
    controller._ratio = 0.666             # the early gain estimate of that finger
    controller.lag_estimate._lag = 0.05   # the motor found slow
    candidates = []
    swings = finger_controller.swings_past
    monkeypatch.setattr(finger_controller, 'swings_past', lambda a, s, t: candidates.append(
        (a, swings(a, s, t))) or candidates[-1][1])
    controller._replan_if_needed(controller.move_clock)
    assert len(candidates) == 1 and candidates[0][1]          # the replan would swing past
    assert np.max(candidates[0][0]) > target + 0.02           # its reference's angles
    assert controller.move is move
    assert ReplanReason.SLOW_MOTOR not in controller.replans.done   # tried again next period
    for k in range(1, 10):
        controller._replan_if_needed(controller.move_clock + 0.01 * k)
    assert len(candidates) == planning.MAX_REPLAN_ATTEMPTS
    # then left as it is
    assert controller.move is move and ReplanReason.SLOW_MOTOR in controller.replans.done


def test_commands_that_went_out_late_are_not_read_as_a_slow_motor(designs, pump):
    # Live, the setpoint's planning held the first commands of a move 25 ms: the plant
    # kept the previous command that long.  Told how late each step ran, the controller
    # leaves those periods out of the lag estimate; not told, it reads a slow motor.
    design = designs['design4']
    quiet = replace(SensorModel(), pressure_noise_std=1e-9, flex_noise_std=1e-9)

    def run(tell: bool):
        plant = GripperPlant(design, pump, ('left',), seed=4, sensor_model=quiet)
        controller = FingerController(ControllerConfig(design, pump))
        held = []   # (sample time, command) not yet delivered
        peak = 0.0
        for k in range(120):
            t = plant.time
            if k == 50:
                controller.set_setpoint(math.radians(90.0), t)
            m = plant.measure()[0]
            # Periods 50-52 are 25, 15 and 5 ms late: delivered together with period 52.
            late = {50: 0.025, 51: 0.015, 52: 0.005}.get(k, 0.0)
            command = controller.step(m.theta, m.pressure, t, late=late if tell else 0.0)
            held.append(command)
            if k < 50 or k > 51:
                plant.advance(0.005 if k == 52 else 0.0)
                for c in held:
                    plant.set_command('left', c)
                held = []
            plant.advance(DT - (0.005 if k == 52 else 0.0))
            if k > 50:
                peak = max(peak, controller.lag_estimate.lag)
        return controller, peak

    told, peak_told = run(True)
    untold, peak_untold = run(False)
    assert told.late_commands == 2 and untold.late_commands == 0
    assert peak_told < 0.02
    assert peak_untold > peak_told + 0.005
