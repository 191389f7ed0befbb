# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""A grasp's closing, squeeze and hold (core/grasp/sequence.py), fed by hand."""

import dataclasses
import math

import pytest
from spa_gripper.core.control.trajectory import ReferencePoint
from spa_gripper.core.grasp.contact import ContactDetector
from spa_gripper.core.grasp.coordinator import CoordinatorConfig
from spa_gripper.core.grasp.health import GripperHealth
from spa_gripper.core.grasp.motion import SynchronizedMotion
from spa_gripper.core.grasp.sequence import (
    BALANCE_LEAD, FingerWatch, GraspSequence, unreachable_fingers)
from spa_gripper.core.grasp.states import ControllerState, GripperState
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.model.pump import PumpGain


@pytest.fixture
def parts(designs, pump):
    d = designs['design1']
    config = CoordinatorConfig(d, pump)
    model = d.bending()
    watch = {f: FingerWatch() for f in FINGERS}
    detectors = {f: ContactDetector(config.contact_config(), model) for f in FINGERS}
    health = GripperHealth(FINGERS, config.stale_timeout, config.controller_grace,
                           config.controller_timeout, config.rest_grace)
    motion = SynchronizedMotion(model, PumpGain(pump, d.chamber_volume),
                                config.ceiling_pressure, d.max_angle, config.sync_lag_start,
                                config.sync_lag_stop, True)
    sequence = GraspSequence(config.sequence_config(), watch, detectors, health, motion,
                             config.close_angle)
    return config, watch, health, motion, sequence


def test_a_start_forgets_the_last_grasps_contacts(parts):
    config, watch, _, _, sequence = parts
    watch['left'].contact, watch['left'].contact_angle = True, 0.5
    watch['left'].contact_declared = 1.25
    sequence.reached_goal = True
    sequence.start(math.radians(80.0), 1.5)
    assert not any(w.contact for w in watch.values())
    assert watch['left'].contact_angle is None and watch['left'].contact_declared is None
    assert (sequence.close_target, sequence.force_target, sequence.reached_goal) == (
        pytest.approx(math.radians(80.0)), 1.5, False)


def test_free_fingers_that_close_to_the_target_end_as_no_object_with_the_goal_reached(
        parts, pump):
    config, watch, _, motion, sequence = parts
    target = math.radians(30.0)
    sequence.start(target, None)
    motion.plan(ReferencePoint(0.0), target, 0.6 * pump.max_motor_speed, max_speed=0.7)
    t, ending = 0.0, None
    while ending is None and t < 20.0:
        point, _ = motion.advance([w.theta for w in watch.values()], 0.01, t)
        for w in watch.values():
            # Each finger follows the reference exactly, freely (its deficit stays 0).
            w.theta, w.speed = point.position, point.velocity
            w.pressure = point.position / config.design.static_gain
        refs, ending = sequence.closing(t, point)
        t += 0.01
        if ending is None:
            assert all(r.point is not None for r in refs.values())
    assert ending is not None and ending.state is GripperState.NO_OBJECT
    assert not ending.success and 'without contact' in ending.message
    assert sequence.reached_goal


def test_a_hold_whose_force_is_gone_for_hold_settle_ends(parts):
    config, watch, _, _, sequence = parts
    sequence.held = dict.fromkeys(FINGERS, 20e3)
    # No finger in contact: each shows 0 N, below min_hold_force.
    refs, ending = sequence.holding(0.0)
    assert ending is None and all(r.pressure == 20e3 for r in refs.values())
    refs, ending = sequence.holding(config.hold_settle - 0.01)
    assert ending is None
    refs, ending = sequence.holding(config.hold_settle)
    assert ending is not None and ending.state is GripperState.NO_OBJECT
    assert ending.message.startswith('lost the hold: left shows 0.00 N')


def test_a_controller_short_of_its_target_is_named_with_the_angle_it_reaches(parts):
    _, watch, health, _, _ = parts
    watch['right'].theta = math.radians(42.0)
    assert unreachable_fingers(watch, health) == ''
    health.controller_report('right', ControllerState.TARGET_UNREACHABLE, 1.0)
    assert unreachable_fingers(watch, health) == 'right reaches 42.0 deg'


def _touched(watch, sequence, force):
    sequence.start(math.radians(80.0), force)
    for f, angle in (('left', 0.40), ('right', 0.44)):
        watch[f].contact, watch[f].contact_angle, watch[f].theta = True, angle, angle
        watch[f].contact_pressure = 1.0e3


def test_the_hold_moves_force_toward_the_side_the_object_drifts_to(parts):
    config, watch, _, _, sequence = parts
    gain = config.hold_balance_gain
    _touched(watch, sequence, 1.3)
    assert sequence.balanced_targets() == {'left': 1.3, 'right': 1.3}
    # A squeeze that bends both alike is no drift.
    watch['left'].theta, watch['right'].theta = 0.43, 0.47
    assert sequence.balanced_targets() == {'left': pytest.approx(1.3),
                                           'right': pytest.approx(1.3)}
    # 1 mm toward the right finger (0.01 rad each way on a ~0.1 m finger): the right
    # finger, which it presses, pushes back harder and the left one gives way.
    watch['left'].theta, watch['right'].theta = 0.41, 0.43
    targets = sequence.balanced_targets()
    assert targets['right'] - 1.3 == pytest.approx(gain * 0.01)
    assert 1.3 - targets['left'] == pytest.approx(gain * 0.01)
    assert sequence.held['left'] is None   # only asked; _regulate_force holds them
    sequence.holding(0.0)
    assert sequence.held['right'] > sequence.held['left']


def test_the_balance_leads_the_drift_by_its_rate(parts):
    config, watch, _, _, sequence = parts
    _touched(watch, sequence, 1.3)
    # At the contact angles, but the object starts moving toward the right finger.
    watch['left'].speed, watch['right'].speed = 0.05, -0.05
    assert sequence.balance_force() == pytest.approx(
        config.hold_balance_gain * BALANCE_LEAD * 0.05)
    assert sequence.balanced_targets()['right'] > 1.3 > sequence.balanced_targets()['left']


def test_a_yielding_finger_is_held_with_the_pressure_its_damping_takes(parts):
    config, watch, _, _, sequence = parts
    _touched(watch, sequence, 1.3)
    sequence.holding(0.0)
    still = dict(sequence.held)
    watch['left'].speed = watch['right'].speed = 0.2   # both bend on into a soft object
    sequence.holding(0.01)
    det = sequence.detectors['left']
    for f in ('left', 'right'):
        assert sequence.held[f] - still[f] == pytest.approx(
            det.damping_deficit(0.2) / det.static_gain)
    # Not without the balance against the slide it would feed, nor for an explicit force.
    balanced = sequence.config
    for gain, balance in ((0.0, True), (balanced.balance_gain, False)):
        sequence.config = dataclasses.replace(balanced, balance_gain=gain)
        sequence.balance = balance
        sequence.holding(0.02)
        assert sequence.held == pytest.approx(still)
    sequence.config, sequence.balance = balanced, True
    # The force reported takes the damping's share at the slow speed.
    det.measure(0.40, still['left'], 0.0)
    watch['left'].slow_speed = 0.0
    at_rest = sequence.contact_force('left')
    watch['left'].slow_speed = 0.1
    assert at_rest - sequence.contact_force('left') == pytest.approx(
        config.tip_stiffness * config.design.length * det.damping_deficit(0.1))


def test_a_held_force_leads_the_slow_speed_in_holding_but_not_in_the_squeeze(parts):
    config, watch, _, _, sequence = parts
    assert config.hold_force_lead > 0.0 and \
        sequence.config.hold_force_lead == config.hold_force_lead
    _touched(watch, sequence, 1.3)
    sequence.holding(0.0)
    still = dict(sequence.held)
    watch['left'].slow_speed = watch['right'].slow_speed = 0.2   # a finger yielding on in
    sequence._regulate_force()              # the squeeze: no lead
    assert sequence.held == pytest.approx(still)
    sequence.holding(0.01)
    det = sequence.detectors['left']
    for f in ('left', 'right'):
        assert sequence.held[f] - still[f] == pytest.approx(
            config.hold_force_lead * det.damping_deficit(0.2) / det.static_gain)
    # An explicit force (max_effort) is held quasi-statically, without it.
    sequence.balance = False
    sequence.holding(0.02)
    assert sequence.held == pytest.approx(still)


def test_an_explicit_force_is_not_balanced(parts):
    # max_effort is the largest force per finger: a grasp asked for one keeps it on both.
    config, watch, _, _, sequence = parts
    _touched(watch, sequence, 1.3)
    sequence.start(math.radians(80.0), 1.3, balance=False)
    for f, angle in (('left', 0.40), ('right', 0.44)):
        watch[f].contact, watch[f].contact_angle = True, angle
    watch['left'].theta, watch['right'].theta = 0.41, 0.43
    assert sequence.balanced_targets() == {'left': 1.3, 'right': 1.3}


def test_the_balance_is_bounded_and_spares_a_light_hold(parts):
    config, watch, _, _, sequence = parts
    _touched(watch, sequence, 1.3)
    watch['left'].theta = 0.40 + 0.5      # far off: at most 30 % of the target moves
    targets = sequence.balanced_targets()
    assert targets == {'left': pytest.approx(0.7 * 1.3), 'right': pytest.approx(1.3 * 1.3)}
    # A hold near min_hold_force moves nothing: the weaker finger would read as no hold.
    light = 1.5 * config.min_hold_force
    _touched(watch, sequence, light)
    watch['left'].theta = 0.40 + 0.5
    assert sequence.balanced_targets() == {'left': light, 'right': light}


def test_the_squeeze_rule_is_balanced_within_its_squeeze_unless_told_not_to(parts):
    config, watch, _, _, sequence = parts
    assert config.hold_balance_squeeze and sequence.config.balance_squeeze   # the default
    sequence.config = dataclasses.replace(sequence.config, balance_squeeze=False)
    _touched(watch, sequence, None)
    sequence._squeeze(0.0)
    watch['left'].theta, watch['right'].theta = 0.41, 0.43
    sequence.holding(0.1)
    assert sequence.held == sequence.squeeze_held        # each finger held alone
    sequence.config = dataclasses.replace(sequence.config, balance_squeeze=True)
    _touched(watch, sequence, None)
    assert sequence.squeeze_held == {}     # a new grasp: nothing to balance yet
    sequence._squeeze(0.0)                 # the hold starts: contact plus squeeze pressure
    base = dict(sequence.squeeze_held)
    assert base['left'] > 1.0e3 and sequence.held == base
    watch['left'].theta, watch['right'].theta = 0.41, 0.43   # 1 mm toward the right finger
    sequence.holding(0.1)
    assert sequence.held['right'] > base['right'] and sequence.held['left'] < base['left']
    assert base['right'] - sequence.held['right'] == pytest.approx(
        sequence.held['left'] - base['left'])
    # With the squeeze rule's own gain (its drift led over SQUEEZE_BALANCE_LEAD, no speed here).
    det, k_l = sequence.detectors['right'], config.tip_stiffness * config.design.length
    assert sequence.held['right'] - base['right'] == pytest.approx(
        det.static_pressure(config.hold_balance_squeeze_gain * 0.01 / k_l))
    watch['left'].theta = 0.40 + 0.5       # far off: at most 30 % of the squeeze pressure
    sequence.holding(0.2)
    assert sequence.held['left'] == pytest.approx(base['left'] - 0.3 * (base['left'] - 1.0e3))
