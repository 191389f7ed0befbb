# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The pump-command deadline rule (core/model/command_gate.py) and the plant applying it."""

import math

import pytest
from spa_gripper.core.model.command_gate import PumpCommandGate
from spa_gripper.core.sim.plant import GripperPlant


def test_a_command_applies_only_while_its_measurement_is_younger_than_the_deadline():
    gate = PumpCommandGate(2, deadline=0.1, max_speed=100.0)
    assert gate.take(0, 30.0, measured_at=1.00, now=1.02) == 30.0
    assert gate.speed(0, 1.09) == 30.0                 # its sample is 0.09 s old: in force
    assert gate.speed(0, 1.11) == 0.0                  # past the deadline: zero, for good
    assert gate.speed(0, 1.05) == 0.0
    assert gate.counters.expired == 1
    # Arriving already too old (a transport that held it a second): held at zero.
    assert gate.take(1, -20.0, measured_at=2.0, now=3.0) == 0.0
    assert gate.counters.late_refused == 1 and gate.speeds(3.0) == [0.0, 0.0]


def test_zero_always_applies_and_an_unknown_measurement_never_moves_a_pump():
    gate = PumpCommandGate(1, deadline=0.1, max_speed=100.0)
    assert gate.take(0, 5.0, measured_at=math.nan, now=0.0) == 0.0
    assert gate.take(0, 0.0, measured_at=math.nan, now=0.0) == 0.0
    assert gate.counters.late_refused == 1 and gate.counters.accepted == 1


def test_speeds_are_clipped_and_bad_input_changes_nothing():
    gate = PumpCommandGate(1, deadline=0.1, max_speed=100.0)
    assert gate.take(0, 500.0, 0.0, 0.0) == 100.0
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError):
            gate.take(0, bad, 0.0, 0.0)
    with pytest.raises(ValueError):
        gate.take(1, 1.0, 0.0, 0.0)
    assert gate.speed(0, 0.05) == 100.0
    for kwargs in ({'deadline': 0.0}, {'deadline': math.nan}, {'max_speed': -1.0}):
        with pytest.raises(ValueError):
            PumpCommandGate(1, **{'deadline': 0.1, 'max_speed': 1.0, **kwargs})


def test_the_plant_holds_a_motor_at_zero_once_the_sample_a_command_answers_is_too_old(
        designs, pump):
    plant = GripperPlant(designs['design1'], pump, command_deadline=0.1)
    plant.advance(0.5)
    plant.set_command('left', 40.0, measured_at=plant.time - 0.02)
    plant.advance(0.05)
    assert plant.command('left') == 40.0
    plant.advance(0.1)                                 # the sample is now 0.17 s old
    assert plant.command('left') == 0.0
    assert plant.set_command('left', 40.0, measured_at=plant.time - 0.5) == 0.0
    assert plant.gate.counters.expired == 1 and plant.gate.counters.late_refused == 1
    # In-process callers measure and command in one step: no deadline by default.
    free = GripperPlant(designs['design1'], pump)
    free.set_command('left', 40.0)
    free.advance(0.15)
    assert free.command('left') == 40.0
