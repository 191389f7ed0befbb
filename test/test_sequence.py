# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""A grasp's closing, squeeze and hold (core/grasp/sequence.py), fed by hand."""

import math

import pytest
from spa_gripper.core.control.trajectory import ReferencePoint
from spa_gripper.core.grasp.contact import ContactDetector
from spa_gripper.core.grasp.coordinator import CoordinatorConfig
from spa_gripper.core.grasp.health import GripperHealth
from spa_gripper.core.grasp.motion import SynchronizedMotion
from spa_gripper.core.grasp.sequence import FingerWatch, GraspSequence, unreachable_fingers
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
