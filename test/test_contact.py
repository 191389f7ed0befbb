# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Contact rules, the force estimate, readiness and controller health (no ROS)."""

import dataclasses
import math
import random

import numpy as np
import pytest
from spa_gripper.core.errors import InvalidReferenceError
from spa_gripper.core.grasp.contact import ContactConfig, ContactDetector, Verdict
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.grasp.states import (
    ControllerState, FingerEvidence, GripperState, Outcome, parse_state)
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.sim.grasp_trials import run_grasp
from spa_gripper.core.sim.objects import OBJECTS

S = GripperState
DT = 0.01


def _detector(design):
    model = BendingModel(design.true_natural_frequency, design.damping_ratio,
                         design.static_gain)
    return ContactDetector(ContactConfig(length=design.length,
                                         ceiling_pressure=0.9 * design.safe_pressure), model)


def _run(det, samples, lag=0.0):
    """Feed (theta, pressure) samples at 100 Hz; return the verdicts."""
    out = []
    for k, (theta, pressure) in enumerate(samples):
        t = k * DT
        det.measure(theta, pressure, t)
        out.append(det.assess(t, 0.0 if k == 0 else (theta - samples[k - 1][0]) / DT, lag))
    return out


def test_a_free_finger_following_its_pressure_is_never_a_contact(designs):
    d = designs['design1']
    det = _detector(d)
    model = det.model
    # The exact free response to a pressure ramp, integrated finely: no deficit.
    theta, rate, samples = 0.0, 0.0, []
    for k in range(400):
        p = min(k * 200.0, 60e3)
        for _ in range(10):
            acc = model.pressure_gain * p - model.omega_n ** 2 * theta - \
                2 * model.damping_ratio * model.omega_n * rate
            rate += acc * DT / 10
            theta += rate * DT / 10
        samples.append((theta, p))
    verdicts = _run(det, samples)
    assert Verdict.CONTACT not in verdicts and Verdict.SUSPECT not in verdicts
    assert abs(det.deficit) < math.radians(1.0)


def _free_finger(model, pressure_at, steps: int, substeps: int = 10):
    """The exact free response to ``pressure_at(k)`` sampled each DT: [(theta, pressure)]."""
    theta, rate, samples = 0.0, 0.0, []
    for k in range(steps):
        p = pressure_at(k)
        for _ in range(substeps):
            acc = model.pressure_gain * p - model.omega_n ** 2 * theta - \
                2 * model.damping_ratio * model.omega_n * rate
            rate += acc * DT / substeps
            theta += rate * DT / substeps
        samples.append((theta, p))
    return samples


def test_the_prediction_runs_on_the_samples_clock_not_their_arrival(designs, pump):
    # A plant held up 0.3 s (its catch-up capped at 0.1 s) delivers its next sample 0.3 s
    # after the last, though the finger moved for only one period.  Timed by the sample's
    # own clock the prediction stays with the finger; timed by the arrival it ran ahead,
    # read a deficit and declared contact on a free finger (seen live: HOLDING on nothing).
    d = designs['design1']
    for by_sample_clock in (True, False):
        c = Coordinator(CoordinatorConfig(d, pump))
        samples = _free_finger(c.model, lambda k: min(k * 300.0, 40e3), 200)
        arrival = 0.0
        verdicts = []
        for k, (theta, p) in enumerate(samples):
            arrival += 0.3 if k == 80 else DT
            for f in ('left', 'right'):
                c.measure(f, theta, p, arrival, k * DT if by_sample_clock else None)
            det = c.detectors['left']
            verdicts.append(det.assess(arrival, c.watch['left'].speed, 0.0))
        if by_sample_clock:
            assert Verdict.SUSPECT not in verdicts and Verdict.CONTACT not in verdicts
            assert abs(c.detectors['left'].deficit) < math.radians(1.0)
        else:
            assert Verdict.CONTACT in verdicts   # what the arrival clock did


def test_a_long_sample_interval_is_integrated_in_steps_and_a_gap_restarts_it(designs):
    d = designs['design1']
    stepwise, at_once = _detector(d), _detector(d)
    for det in (stepwise, at_once):
        det.measure(0.0, 0.0, 0.0)
    for k in range(1, 6):
        stepwise.measure(0.0, 30e3, k * DT)
    at_once.measure(0.0, 30e3, 5 * DT)
    assert at_once.free_bending == pytest.approx(stepwise.free_bending, rel=1e-9)
    assert at_once.predicted_rate == pytest.approx(stepwise.predicted_rate, rel=1e-9)
    # Beyond RESPONSE_RESTART_GAP nothing is known of the gap: start again from the finger.
    from spa_gripper.core.model.finger import RESPONSE_RESTART_GAP
    at_once.measure(0.4, 30e3, 5 * DT + RESPONSE_RESTART_GAP + 0.1)
    assert at_once.free_bending == 0.4 and at_once.predicted_rate == 0.0
    assert at_once.deficit == 0.0


def test_a_blocked_actuated_finger_is_a_contact_with_its_force(designs):
    d = designs['design1']
    det = _detector(d)
    stop = math.radians(20.0)
    ramp = np.linspace(0.0, 40e3, 200)
    samples = [(0.0, 0.0)] * 5 + [(min(stop, d.static_gain * p), p) for p in ramp]
    verdicts = _run(det, samples)
    assert verdicts[-1] == Verdict.CONTACT
    assert Verdict.SUSPECT in verdicts           # confirmed over contact_confirm, not at once
    assert det.contact_angle == pytest.approx(stop)
    # F = k_tip L (free bending - angle), with the quasi-static free bending k_s P.
    free = d.static_gain * 40e3
    assert det.force() == pytest.approx(25.0 * d.length * (free - stop), rel=0.05)


def _first(verdicts, verdict):
    return next(k for k, v in enumerate(verdicts) if v == verdict)


def test_the_deficit_led_by_its_rate_sees_a_blocked_finger_sooner(designs):
    # A free finger under a pressure ramp, blocked at 20 deg: the deficit grows from 0
    # through the finger's own slow response; its rate shows the block sooner.
    d = designs['design1']
    model = _detector(d).model
    stop = math.radians(20.0)
    free = _free_finger(model, lambda k: min(k * 250.0, 50e3), 300)
    block = next(k for k, (theta, _) in enumerate(free) if theta >= stop)
    samples = free[:block] + [(stop, p) for _, p in free[block:]]
    declared = {}
    for lead in (0.0, 0.5):
        det = ContactDetector(dataclasses.replace(_detector(d).config, lead=lead), model)
        verdicts = _run(det, samples)
        declared[lead] = (_first(verdicts, Verdict.CONTACT) - block) * DT
        assert det.contact_angle == pytest.approx(stop)
    assert _detector(d).lead_time == pytest.approx(0.5 * 2 * 0.6 / model.omega_n)
    assert declared[0.5] < declared[0.0] - 0.05, declared


@pytest.mark.parametrize('gain_error', [-0.15, 0.15])
def test_a_free_finger_off_its_gain_is_no_contact_with_the_lead_either(designs, gain_error):
    # The gain error's share of the bending rate is in the led threshold, as its share of
    # the bending is in the plain one: a free finger 15 % off the design's never suspects.
    d = designs['design1']
    det = _detector(d)
    truth = BendingModel(det.model.omega_n, det.model.damping_ratio,
                         det.model.static_gain * (1.0 + gain_error))
    # 100 kPa/s up to 60 kPa (the free finger at up to 3 rad/s), held, and down: without
    # the rate's share in the threshold the finger 15 % weak suspects a contact.
    samples = _free_finger(truth, lambda k: min(k * 1000.0, 60e3) if k < 160 else
                           max(60e3 - (k - 160) * 1000.0, 0.0), 320)
    verdicts = _run(det, samples)
    assert Verdict.SUSPECT not in verdicts and Verdict.CONTACT not in verdicts


def test_the_force_leaves_out_what_the_fingers_own_damping_takes(designs):
    # A free finger under a slow pressure ramp lags k_s P by 2 zeta / wn times its speed:
    # deficit, but no force. Simulated on the detector's own model.
    d = designs['design1']
    det = _detector(d)
    model, rate = det.model, 20e3          # Pa/s: about 13 deg/s on Design 1
    theta, speed = 0.0, 0.0
    for k in range(300):
        pressure = rate * k * DT
        theta, speed = model.advance_response(theta, speed, model.static_gain * pressure,
                                              DT, DT / 10)
    det.measure(theta, rate * 299 * DT, 299 * DT)
    lag = 2.0 * model.damping_ratio / model.omega_n * speed
    assert det.damping_deficit(speed) == pytest.approx(lag)
    assert det.static_deficit == pytest.approx(lag, rel=0.05)
    assert det.force() > 0.1                      # quasi-static alone: a phantom 0.1 N and more
    assert det.force(speed) < 0.01 * det.force()
    assert det.force(-speed) == pytest.approx(2.0 * det.force(), rel=0.05)


def test_a_finger_bent_back_is_never_a_contact(designs):
    # A syringe below ambient bends the finger back while the gauge sensor reads 0 Pa: a
    # large deficit, but nothing between the fingers holds a finger behind its rest.
    d = designs['design1']
    det = _detector(d)
    samples = [(math.radians(-10.0), 0.0)] * 100
    verdicts = _run(det, samples)
    assert Verdict.CONTACT not in verdicts and Verdict.SUSPECT not in verdicts
    assert det.deficit > det.threshold   # the deficit is there; it is not taken as a touch


def test_one_blocked_sample_is_not_a_contact(designs):
    d = designs['design1']
    det = _detector(d)
    samples = [(0.0, 0.0)] * 5 + [(0.0, 30e3)] + [(0.0, 0.0)] * 20
    verdicts = _run(det, samples)
    assert Verdict.CONTACT not in verdicts


def test_a_finger_nobody_drives_is_not_responding_never_a_contact(designs):
    d = designs['design1']
    det = _detector(d)
    # It lags its reference (as when its controller never started) at 0 Pa.
    verdicts = _run(det, [(0.0, 0.0)] * 150, lag=math.radians(6.0))
    assert Verdict.CONTACT not in verdicts and Verdict.SUSPECT not in verdicts
    assert verdicts[-1] == Verdict.NOT_RESPONDING
    assert verdicts.index(Verdict.NOT_RESPONDING) * DT == pytest.approx(1.0, abs=0.03)


def test_a_slow_but_progressing_finger_is_responding(designs):
    d = designs['design1']
    det = _detector(d)
    # Lagging, but its pressure keeps rising (a finger catching up on a slow pump).
    samples = [(d.static_gain * 15.0 * k, 15.0 * k) for k in range(300)]
    verdicts = _run(det, samples, lag=math.radians(5.0))
    assert Verdict.NOT_RESPONDING not in verdicts


def test_a_free_finger_at_the_ceiling_short_of_its_goal_is_not_a_touch(designs):
    d = designs['design1']
    det = _detector(d)
    ceiling = 0.9 * d.safe_pressure
    # A weak finger (gain 15 % low) that stopped at the ceiling.
    theta = 0.85 * d.static_gain * ceiling
    verdicts = _run(det, [(theta, ceiling)] * 600, lag=math.radians(6.0))
    assert Verdict.CONTACT not in verdicts and Verdict.SUSPECT not in verdicts
    assert verdicts[-1] == Verdict.AT_CEILING


def test_sensor_noise_at_rest_is_neither_contact_nor_fault(designs, pump):
    d = designs['design1']
    det = _detector(d)
    rng = random.Random(1)
    samples = [(rng.gauss(0.0, math.radians(0.2)), max(0.0, rng.gauss(0.0, 450.0)))
               for _ in range(3000)]
    verdicts = _run(det, samples)
    assert set(verdicts) == {Verdict.FREE}


def test_contact_config_is_validated(designs):
    with pytest.raises(ValueError):
        ContactConfig(length=0.094, ceiling_pressure=-1.0)
    with pytest.raises(ValueError):
        ContactConfig(length=0.094, ceiling_pressure=80e3, deficit_fraction=1.5)
    with pytest.raises(ValueError):
        ContactConfig(length=0.094, ceiling_pressure=80e3, lead=-0.1)


def test_states_parse_and_outcomes_carry_evidence():
    assert parse_state(GripperState, 'HOLDING') is S.HOLDING
    assert S.FAULT.pumps_stopped and S.STOPPED.pumps_stopped and not S.IDLE.pumps_stopped
    with pytest.raises(ValueError, match='expected one of'):
        parse_state(ControllerState, 'RUNING')
    e = FingerEvidence(True, math.radians(20.0), math.radians(30.0), 40e3,
                       math.radians(10.0), 0.41)
    text = Outcome(True, 'holding', {'left': e}).text()
    assert 'contact at 20.0 deg' in text and '0.41 N' in text


# -- the coordinator's readiness and controller health ----------------------------------
def _feed(c, t, controllers=(ControllerState.RUNNING,) * 2, output=True, theta=0.0):
    for f, state in zip(('left', 'right'), controllers):
        c.measure(f, theta, 0.0, t)
        if state is not None:
            c.controller_report(f, state, t)
        if output:
            c.controller_output(f, t)


def test_starting_until_both_controllers_run_and_requests_are_refused(designs, pump):
    c = Coordinator(CoordinatorConfig(designs['design1'], pump))
    t = 0.0
    for _ in range(50):
        _feed(c, t, (ControllerState.RUNNING, ControllerState.STARTING))
        c.step(t)
        t += DT
    assert c.state == S.STARTING
    assert 'right controller (STARTING)' in c.message
    for request in (lambda: c.grasp(t), lambda: c.command(0.5, t), lambda: c.release(t)):
        with pytest.raises(InvalidReferenceError, match='not ready'):
            request()
    assert c.state == S.STARTING and c.motion.move is None
    _feed(c, t)
    c.step(t)
    assert c.state == S.IDLE
    c.grasp(t + DT)
    assert c.state == S.CLOSING


def test_a_silent_controller_keeps_it_starting(designs, pump):
    c = Coordinator(CoordinatorConfig(designs['design1'], pump))
    _feed(c, 0.0, output=False)
    c.step(0.0)
    assert c.state == S.STARTING and 'pump commands' in c.message


def _as_holding(c):
    """Put ``c`` in HOLDING as after a grasp (the fingers' state is irrelevant here)."""
    c.state = S.HOLDING
    c.sequence.held = {'left': 10e3, 'right': 10e3}
    c.sequence.weak_since = None
    c._check_hold = lambda t: None


@pytest.mark.parametrize('when', [S.IDLE, S.HOLDING])
def test_a_controller_that_stops_running_faults_within_its_grace(designs, pump, when):
    # Holding (an operation runs): within half a second.  At rest: after rest_grace (a spell
    # that long harms nothing there), a state other than RUNNING and a silence alike.
    cfg = CoordinatorConfig(designs['design1'], pump)
    c = Coordinator(cfg)
    _feed(c, 0.0)
    c.step(0.0)
    if when == S.HOLDING:
        _as_holding(c)
    t = 0.01
    # Left goes STALE; right is fine.
    while c.state == when and t < 3.0:
        _feed(c, t, (ControllerState.STALE, ControllerState.RUNNING))
        c.step(t)
        t += DT
    assert c.state == S.FAULT and 'left controller STALE' in c.message
    if when == S.HOLDING:
        assert t - 0.01 <= 0.5
    else:
        assert cfg.rest_grace <= t - 0.01 <= cfg.rest_grace + 0.05
    # A crash: no pump commands at all (or a publisher held up that long).
    c2 = Coordinator(cfg)
    _feed(c2, 0.0)
    c2.step(0.0)
    if when == S.HOLDING:
        _as_holding(c2)
    t = 0.01
    while c2.state == when and t < 3.0:
        _feed(c2, t, output=False)
        c2.step(t)
        t += DT
    assert c2.state == S.FAULT and 'not responding' in c2.message
    if when == S.HOLDING:
        assert t - 0.01 <= 0.5
    else:
        assert cfg.rest_grace <= t - 0.01 <= cfg.rest_grace + 0.05


def test_a_brief_state_change_is_tolerated(designs, pump):
    # Leaving STOPPED, the controllers report HELD_AT_ZERO until the new state reaches them.
    c = Coordinator(CoordinatorConfig(designs['design1'], pump))
    _feed(c, 0.0)
    c.step(0.0)
    c.stop(0.0)
    for k in range(1, 100):    # a long stop: they hold their pumps at zero for a second
        _feed(c, k * DT, (ControllerState.HELD_AT_ZERO,) * 2)
        c.step(k * DT)
    c.command(0.3, 0.99)
    for k in range(100, 117):
        _feed(c, k * DT, (ControllerState.HELD_AT_ZERO,) * 2)
        c.step(k * DT)
    assert c.state == S.MOVING
    for k in range(117, 150):   # but not for longer than the grace
        _feed(c, k * DT, (ControllerState.HELD_AT_ZERO,) * 2)
        c.step(k * DT)
    assert c.state == S.FAULT and 'HELD_AT_ZERO' in c.message


def test_a_grasp_whose_fingers_nobody_drives_faults_and_never_holds(designs, pump):
    # The live failure of issue 11: controllers that do not act on the references.
    c = Coordinator(CoordinatorConfig(designs['design1'], pump))
    _feed(c, 0.0)
    c.step(0.0)
    c.grasp(0.0)
    t = 0.0
    states = set()
    while c.state == S.CLOSING and t < 10.0:
        t += DT
        _feed(c, t)          # they report RUNNING, but the fingers stay at 0 at 0 Pa
        c.step(t)
        states.add(c.state)
    assert S.HOLDING not in states and S.NO_OBJECT not in states
    assert c.state == S.FAULT and 'not responding' in c.message
    assert not c.outcome.success and not any(e.contact for e in c.outcome.evidence.values())


# -- whole grasps in the fast simulation ------------------------------------------------
def test_no_object_with_a_weak_finger_says_which_could_not_close(designs, pump):
    # A lower safe pressure puts close_angle within 4 % of what a nominal finger reaches
    # at the ceiling: seed 0's left finger (static gain 14 % low) stops short, untouched.
    d = dataclasses.replace(designs['design1'], safe_pressure=64e3, max_angle=1.9)
    r = run_grasp(d, pump, None, 'coordinated', seed=0)
    assert r.outcome == 'no_object', r.message
    assert r.message.startswith('left could not close beyond'), r.message
    assert 'pressure ceiling' in r.message and 'touched' not in r.message


def test_the_force_estimate_follows_the_simulated_contact_force(designs, pump):
    """The printed bound: estimate vs the plant's true force, at HOLDING and settled."""
    d = designs['design1']
    at_holding, settled, during, slides = [], [], [], []
    for k, name in enumerate(sorted(OBJECTS) * 3):
        r = run_grasp(d, pump, OBJECTS[name], 'coordinated', seed=200 + k, offset=0.0005)
        assert r.outcome == 'held', r.message
        during.append(r.force_error_max)
        at_holding += [e - f for e, f in zip(r.estimated_forces, r.holding_forces)]
        settled += [(e - f) / f for e, f in zip(r.settled_estimates, r.settled_forces)]
        slides.append(r.hold_slide)
        # HOLDING is only reported with force on both fingers, in the truth too.
        assert min(r.holding_forces) > 0.2 and min(r.estimated_forces) >= 0.2
    print(f'\nforce estimate - simulated contact force over {len(during)} holds: '
          f'at HOLDING {min(at_holding):+.2f} .. {max(at_holding):+.2f} N; settled (end of '
          f'the lift) {min(settled):+.0%} .. {max(settled):+.0%}; largest |error| while '
          f'holding {max(during):.2f} N; slide max {1e3 * max(slides):.2f} mm')
    # Settled, the error is the static-gain error (+-15 %) times the free bending over the
    # deficit; at HOLDING a soft object still being compressed reads high. The squeeze rule
    # is balanced (hold_balance_squeeze): equal true forces, so each estimate shows its
    # finger's whole gain error (a sponge +1.44 N at HOLDING with the squeeze rule's gain
    # of 30 N/rad, slide max 0.88 mm; +1.23 N at 15 N/rad; +0.93 N unbalanced, but then
    # the objects slid up to 2.9 mm).
    assert max(abs(e) for e in settled) < 0.4
    assert max(abs(e) for e in at_holding) < 1.6
    assert max(slides) < 1.5e-3


def test_its_own_stall_is_not_blamed_on_the_controllers(designs, pump):
    # A busy machine holds the coordinator up for 0.4 s; the messages that came meanwhile
    # are read right after its first late step.
    c = Coordinator(CoordinatorConfig(designs['design1'], pump))
    _feed(c, 0.0)
    c.step(0.0)
    c.step(0.4)
    assert c.state == S.IDLE and c.stalls == 1 and c.longest_stall == pytest.approx(0.4)
    for k in range(41, 80):
        _feed(c, k * DT)
        c.step(k * DT)
    assert c.state == S.IDLE
    # A real outage after a stall is still caught, just after the recovery window (at rest
    # the controllers were silent longer than rest_grace when the late step came).
    late = 0.79 + c.config.rest_grace + 0.1
    c.step(late)
    t = late
    while c.state == S.IDLE and t < late + 1.0:
        t += DT
        c.step(t)
    assert c.state == S.FAULT and 'not responding' in c.message
    assert late + c.config.stall_recovery - DT <= t <= late + c.config.stall_recovery + DT


def test_a_loop_that_is_always_late_still_judges(designs, pump):
    # Every step 0.15 s late and the controllers silent: FAULT all the same (at rest after
    # rest_grace, then at the next step that judges).
    c = Coordinator(CoordinatorConfig(designs['design1'], pump))
    _feed(c, 0.0)
    c.step(0.0)
    t = 0.0
    while c.state == S.IDLE and t < 4.0:
        t += 0.15
        c.step(t)
    assert c.state == S.FAULT and t <= c.config.rest_grace + 0.35
