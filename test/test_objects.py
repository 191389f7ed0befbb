# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Simulated objects (core/sim/objects.py): contact geometry, hold rule, contact in the plant."""

import math

import pytest
from spa_gripper.core.sim.objects import (
    contact_angle, GraspJudge, GraspObject, HoldOutcome, OBJECTS, SAFETY_FACTOR, SLIDE_TOLERANCE,
    tip_travel)
from spa_gripper.core.sim.plant import FingerTruth, GripperPlant


def test_contact_geometry():
    obj = OBJECTS['tomato']
    left = contact_angle(obj, 0.094, 0.0, -1)
    right = contact_angle(obj, 0.094, 0.0, 1)
    assert left == pytest.approx(right)
    assert tip_travel(left, 0.094) == pytest.approx((0.090 - obj.width) / 2.0)
    # An object offset toward the right finger is touched earlier by it.
    assert contact_angle(obj, 0.094, 0.003, 1) < right < contact_angle(obj, 0.094, 0.003, -1)
    tiny = GraspObject('pea', 0.001, 100.0, 0.001, 0.5, 1.0)
    assert contact_angle(tiny, 0.02, 0.0, 1) is None  # a short finger never reaches it


def test_hold_rule_cases():
    obj = GraspObject('box', 0.05, 500.0, 0.1, 0.5, 5.0)
    need = SAFETY_FACTOR * obj.weight / (2 * obj.friction)
    held = GraspJudge(obj)
    held.update((need * 1.1, need * 1.1), 0.0, lifting=True)
    assert held.outcome() is HoldOutcome.HELD
    slipped = GraspJudge(obj)
    slipped.update((need * 0.9, need * 2.0), 0.0, lifting=True)
    assert slipped.outcome() is HoldOutcome.SLIPPED
    crushed = GraspJudge(obj)
    crushed.update((5.5, 1.0), 0.0, lifting=False)
    assert crushed.outcome() is HoldOutcome.CRUSHED
    pushed = GraspJudge(obj)
    pushed.update((1.0, 1.0), SLIDE_TOLERANCE * obj.width * 1.01, lifting=False)
    pushed.update((need * 2, need * 2), 0.0, lifting=True)
    assert pushed.outcome() is HoldOutcome.PUSHED_OUT
    assert GraspJudge(obj).outcome() is HoldOutcome.NOT_LIFTED


def _plant(designs, pump, obj, offset=0.0):
    truth = FingerTruth.nominal(designs['design1'])
    plant = GripperPlant(designs['design1'], pump, truths=[truth, truth])
    plant.place_object(obj, offset)
    return plant


def test_a_finger_stops_at_the_object_and_presses_it(designs, pump):
    obj = OBJECTS['egg']
    plant = _plant(designs, pump, obj)
    for _ in range(400):
        plant.set_command('left', 30.0)
        plant.set_command('right', 30.0)
        plant.advance(0.01)
        if plant.fingers[0].pressure > 40e3:
            break
    for _ in range(300):
        plant.set_command('left', 0.0)
        plant.set_command('right', 0.0)
        plant.advance(0.01)
    theta_c = contact_angle(obj, designs['design1'].length, 0.0, -1)
    f = plant.fingers[0]
    assert theta_c < f.state.theta < theta_c + math.radians(2.0)  # a stiff egg barely gives
    assert plant.contact_forces[0] == pytest.approx(plant.contact_forces[1], rel=1e-6)
    assert plant.contact_forces[0] > 0.5
    assert all(t is not None for t in plant.contact_times)


def test_one_finger_pushes_the_object_toward_the_other(designs, pump):
    plant = _plant(designs, pump, OBJECTS['tomato'])
    for _ in range(300):
        plant.set_command('left', 30.0 if plant.fingers[0].pressure < 40e3 else 0.0)
        plant.advance(0.01)
    assert plant.object_offset > 0.002  # pushed toward the right finger
