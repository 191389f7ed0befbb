# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The simulated truth plant."""

from dataclasses import replace
import math

import numpy as np
import pytest
from spa_gripper.core.errors import ModelParameterError
from spa_gripper.core.sim.plant import FingerPlant, FingerTruth, GripperPlant, SensorModel, Sensors


def test_seeded_runs_repeat(designs, pump):
    runs = []
    for _ in range(2):
        plant = GripperPlant(designs['design1'], pump, seed=11)
        plant.set_command('left', 30.0)
        trace = []
        for _ in range(50):
            plant.set_command('left', 30.0)
            plant.advance(0.01)
            trace.append([m.theta for m in plant.measure()])
        runs.append(np.array(trace))
    np.testing.assert_array_equal(runs[0], runs[1])
    other = GripperPlant(designs['design1'], pump, seed=12)
    assert other.fingers[0].truth != GripperPlant(designs['design1'], pump, seed=11) \
        .fingers[0].truth


def test_truth_differs_from_the_controller_model(designs, pump):
    plant = GripperPlant(designs['design2'], pump, seed=0)
    for f in plant.fingers:
        # Drawn around Table II's true wn (1.141), not the Euler estimate (1.372).
        assert abs(f.truth.omega_n - 1.141) < 0.3
        assert 0.5 <= f.truth.damping_ratio <= 0.7


def test_isothermal_compression(designs, pump):
    # No leak for the hand check.
    truth = replace(FingerTruth.nominal(designs['design1']), leak_time_constant=math.inf)
    finger = FingerPlant(truth, pump)
    finger.advance(0.5, 20.0)
    volume = finger.volume
    assert finger.pressure == pytest.approx(
        pump.atmospheric_pressure * finger.total_volume / volume - pump.atmospheric_pressure,
        rel=1e-9)
    assert finger.pressure > 0.0


def test_static_bending_matches_the_true_gain(designs, pump):
    # No leak: it would make the pressure drift under the finger.
    truth = replace(FingerTruth.nominal(designs['design1']), leak_time_constant=math.inf)
    finger = FingerPlant(truth, pump)
    finger.advance(0.3, 30.0)
    for _ in range(2000):
        finger.advance(0.01, 0.0)
    assert finger.state.theta == pytest.approx(truth.static_gain * finger.pressure, rel=1e-3)


def test_stroke_and_motor_limit(designs, pump):
    finger = FingerPlant(FingerTruth.nominal(designs['design1']), pump)
    finger.advance(0.1, 1e6)  # clipped to the motor limit
    assert finger.state.motor_speed <= pump.max_motor_speed + 1e-9
    for _ in range(300):
        finger.advance(0.01, pump.max_motor_speed)
    assert finger.state.plunger == pump.stroke
    finger.advance(0.01, -pump.max_motor_speed)
    for _ in range(300):
        finger.advance(0.01, -pump.max_motor_speed)
    assert finger.state.plunger == 0.0


def test_leak_bleeds_pressure(designs, pump):
    finger = FingerPlant(FingerTruth.nominal(designs['design1']), pump)
    finger.advance(0.3, 30.0)
    finger.advance(0.2, 0.0)  # let the motor spin down
    p0 = finger.pressure
    for _ in range(100):
        finger.advance(0.1, 0.0)
    assert 0.0 < finger.pressure < p0


def test_command_watchdog_stops_a_stale_motor(designs, pump):
    plant = GripperPlant(designs['design1'], pump, command_timeout=0.2)
    plant.set_command('left', 40.0)
    plant.advance(0.1)
    assert plant.command('left') == 40.0
    plant.advance(0.15)
    assert plant.command('left') == 0.0
    assert plant.command_is_stale('left')


def test_pressure_interlock_holds_the_motor_whatever_the_host_commands(designs, pump):
    d = designs['design1']
    plant = GripperPlant(d, pump, seed=1)
    assert plant.pressure_limit == d.safe_pressure
    for _ in range(300):  # full speed for 3 s: far past the safe pressure without the interlock
        plant.set_command('left', pump.max_motor_speed)
        plant.advance(0.01)
    left = plant.fingers[0]
    # One sub-step of a full-speed motor is the most it can pass the limit by.
    assert d.safe_pressure <= left.pressure < d.safe_pressure * 1.01
    assert left.interlock_trips > 0
    plunger = left.state.plunger
    plant.set_command('left', -pump.max_motor_speed)  # retracting is always allowed
    plant.advance(0.05)
    assert left.state.plunger < plunger and left.pressure < d.safe_pressure
    free = FingerPlant(FingerTruth.nominal(d), pump)  # no interlock: the physics alone
    for _ in range(300):
        free.advance(0.01, pump.max_motor_speed)
    assert free.pressure > 1.5 * d.safe_pressure
    with pytest.raises(ModelParameterError, match='pressure_limit'):
        GripperPlant(d, pump, pressure_limit=math.nan)


def test_bad_commands_change_nothing(designs, pump):
    plant = GripperPlant(designs['design1'], pump)
    plant.set_command('left', 10.0)
    with pytest.raises(ValueError, match='finite'):
        plant.set_command('left', math.nan)
    assert plant.command('left') == 10.0
    with pytest.raises(KeyError, match='unknown finger'):
        plant.set_command('middle', 1.0)
    with pytest.raises(ModelParameterError):
        GripperPlant(designs['design1'], pump, finger_names=('left', 'left'))


def test_sensor_quantization_and_range():
    model = SensorModel(flex_noise_std=0.0, pressure_noise_std=0.0)
    sensors = Sensors(model, np.random.default_rng(0))
    # The pressure reading moves in whole ADC counts and clips to 0-80 psi.
    step = model.pressure_resolution
    assert step == pytest.approx(80 * 6894.757 / (0.8 * 1023), rel=1e-6)
    reading = sensors.pressure_gauge(sensors.pressure_counts(10000.0))
    assert abs(reading - 10000.0) <= step / 2 + 1e-9
    assert sensors.pressure_gauge(sensors.pressure_counts(1e7)) <= model.pressure_range
    assert sensors.pressure_gauge(sensors.pressure_counts(-5e4)) == 0.0
    angle = sensors.flex_angle(sensors.flex_counts(math.radians(45.0)))
    assert abs(angle - math.radians(45.0)) <= model.flex_resolution / 2 + 1e-12


def test_static_gain_scales_scale_the_drawn_truth_only(designs, pump):
    from spa_gripper.core.errors import ModelParameterError
    d = designs['design1']
    plain = GripperPlant(d, pump, seed=5)
    scaled = GripperPlant(d, pump, seed=5, static_gain_scales=[0.6, 1.0])
    a, b = plain.fingers, scaled.fingers
    assert b[0].truth.static_gain == pytest.approx(0.6 * a[0].truth.static_gain)
    assert b[1].truth == a[1].truth
    assert b[0].truth.omega_n == a[0].truth.omega_n
    # The same noise stream as the unscaled run of the seed.
    assert [m.theta for m in plain.measure()] == [m.theta for m in scaled.measure()]
    for bad in ([1.0], [0.0, 1.0], [1.0, -1.0]):
        with pytest.raises(ModelParameterError):
            GripperPlant(d, pump, seed=5, static_gain_scales=bad)


class _ConstantSpeed:
    """A controller that commands one motor speed (rad/s) whatever it measures."""

    def __init__(self, speed: float) -> None:
        self.speed = speed

    def set_setpoint(self, angle: float, t: float) -> None:
        pass

    def step(self, theta: float, pressure: float, t: float) -> float:
        return self.speed


def test_a_command_delay_applies_each_command_that_long_after_its_sample(designs, pump):
    # The live loop's latency in the in-process simulation: the pump starts late by the
    # delay, so the pressure of every later sample is lower than without it, and by the
    # delay's share of the first period (the motor lag aside) at the second sample.
    from spa_gripper.core.sim.closed_loop import simulate
    design = designs['design1']
    quiet = replace(SensorModel(), pressure_noise_std=1e-9, flex_noise_std=1e-9)

    def pressures(delay: float) -> np.ndarray:
        plant = GripperPlant(design, pump, ('left',), seed=1, sensor_model=quiet,
                             motor_time_constant=1e-4)
        return simulate(plant, {'left': _ConstantSpeed(50.0)}, 0.1, lambda t: 0.0,
                        command_delay=delay)['left'].pressure

    on_time, late = pressures(0.0), pressures(0.004)
    assert on_time[0] == late[0] == pytest.approx(0.0, abs=1.0)
    assert np.all(late[1:] < on_time[1:])
    assert late[1] / on_time[1] == pytest.approx(0.6, abs=0.02)
    plant = GripperPlant(design, pump, ('left',), seed=1)
    for bad in (-0.001, 0.01, math.nan):
        with pytest.raises(ValueError, match='command_delay'):
            simulate(plant, {'left': _ConstantSpeed(0.0)}, 0.1, lambda t: 0.0,
                     command_delay=bad)
    assert plant.time == 0.0


@pytest.mark.parametrize('with_object', [False, True])
def test_a_finger_lives_exactly_the_time_it_is_given(designs, pump, with_object):
    # A real-time wrapper (sim_plant) advances by whatever time elapsed: 2.3 ms, 0.4 ms,
    # 7.3 ms.  Rounding each call to whole 1 ms sub-steps let the finger's physics drift
    # from its clock (5 % slow for 2.5 + 7.5 ms); the remainder is now carried, so the
    # same commands over the same clock give the same physics however the time is cut.
    from spa_gripper.core.sim.objects import OBJECTS
    design = designs['design4']
    rng = np.random.default_rng(3)

    def run(pieces: bool) -> GripperPlant:
        plant = GripperPlant(design, pump, seed=5)
        if with_object:
            plant.place_object(OBJECTS['egg'], 0.0)
        for k in range(40):
            for name in plant.names:
                plant.set_command(name, 80.0 if k < 30 else -40.0)
            if pieces:
                cuts = np.sort(rng.uniform(0.0, 0.01, 3))
                for h in np.diff(np.concatenate([[0.0], cuts, [0.01]])):
                    plant.advance(float(h))
            else:
                plant.advance(0.01)
        return plant

    whole, cut = run(False), run(True)
    assert cut.time == pytest.approx(whole.time) == pytest.approx(0.4)
    for a, b in zip(whole.fingers, cut.fingers):
        assert b.pressure == pytest.approx(a.pressure, rel=1e-9)
        assert b.state.theta == pytest.approx(a.state.theta, rel=1e-9)
    # A call shorter than a sub-step integrates nothing yet, and the next makes it up.
    plant = GripperPlant(design, pump, ('left',), seed=5)
    plant.set_command('left', 80.0)
    plant.advance(0.0004)
    assert plant.fingers[0].pressure == 0.0
    plant.advance(0.0006)
    assert plant.fingers[0].pressure > 0.0
    with pytest.raises(ValueError, match='duration'):
        plant.fingers[0].advance(math.nan, 0.0)


def test_reset_world_returns_the_fingers_to_rest_and_the_object_to_its_start(designs, pump):
    from spa_gripper.core.sim.objects import OBJECTS
    plant = GripperPlant(designs['design1'], pump, seed=3)
    plant.place_object(OBJECTS['sponge'], 0.002)
    for _ in range(200):   # close on it and squeeze: it slides, the fingers bend
        for name in plant.names:
            plant.set_command(name, 0.5 * pump.max_motor_speed)
        plant.advance(0.01)
    assert max(plant.contact_forces) > 0.0
    assert all(f.state.theta > 0.1 for f in plant.fingers)
    t = plant.time
    plant.reset_world()
    assert plant.object_offset == 0.002 and plant.contact_forces == [0.0, 0.0]
    for name, finger in zip(plant.names, plant.fingers):
        assert finger.state.theta == 0.0 and finger.state.plunger == 0.0
        assert finger.pressure == pytest.approx(0.0, abs=1e-9)
        assert plant.command(name) == 0.0
    assert plant.time == t   # the clock goes on
    # Placed elsewhere; where it does not fit, refused with nothing changed.
    plant.reset_world(offset=-0.001)
    assert plant.object_offset == -0.001
    with pytest.raises(ModelParameterError, match='does not fit'):
        plant.reset_world(offset=0.02)
    assert plant.object_offset == -0.001
    empty = GripperPlant(designs['design1'], pump)
    with pytest.raises(ModelParameterError, match='no object'):
        empty.reset_world(offset=0.0)
