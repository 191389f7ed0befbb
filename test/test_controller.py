# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The production controller against the truth plant, faster than real time."""

from concurrent.futures import Executor, Future, ThreadPoolExecutor
import math

import numpy as np
import pytest
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.gains import LqiWeights
from spa_gripper.core.control.time_optimal import PumpLimits, time_optimal_step
from spa_gripper.core.control.trajectory import FingerReference, plan_move, ReferencePoint
from spa_gripper.core.errors import ConfigError, InvalidReferenceError
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.sim.closed_loop import settling_time, simulate, step_metrics
from spa_gripper.core.sim.grasp_trials import calibrate_free, coordinated_period
from spa_gripper.core.sim.plant import GripperPlant


def _step(design, pump, cls, seed=1, target=math.pi / 2, duration=6.0, **kw):
    plant = GripperPlant(design, pump, ('left',), seed=seed)
    ctrl = cls(ControllerConfig(design, pump, **kw))
    trace = simulate(plant, {'left': ctrl}, duration,
                     lambda t: 0.0 if t < 0.5 else target)['left']
    return trace, step_metrics(trace, target, 0.5), ctrl


@pytest.mark.parametrize('name', ['design1', 'design2', 'design3', 'design4'])
def test_production_step_to_90_degrees(designs, pump, name):
    d = designs[name]
    trace, m, _ = _step(d, pump, FingerController)
    assert abs(math.degrees(m.final) - 90.0) < 0.5
    assert m.overshoot < 0.05
    assert m.settling_time < 4.0
    assert m.peak_pressure < d.safe_pressure


def test_integral_action_removes_the_gain_error(designs, pump):
    # The truth's static gain is off by up to 15 %: without integral action the
    # error would be several degrees.
    errors = [abs(math.degrees(_step(designs['design1'], pump, FingerController,
                                     seed=s)[1].final) - 90.0) for s in range(5)]
    assert max(errors) < 0.5


def test_the_integrator_forgets_a_moves_tracking_error(designs, pump, monkeypatch):
    # A finger that runs 1 deg ahead of a planned move charges the integrator at most
    # about MOVE_INTEGRAL_LEAK x 1 deg (a leaky integrator), not the move's length x 1 deg
    # as without the leak.  (From 10 deg: at 0 Pa the pressure floor, not the leak, keeps
    # an error that asks for less pressure out of the integrator.)
    from spa_gripper.core.control import finger_controller
    d = designs['design2']
    ahead = math.radians(1.0)
    start = math.radians(10.0)

    def charge() -> float:
        ctrl = FingerController(ControllerConfig(d, pump))
        ctrl.step(start, start / d.static_gain, 0.0)
        ctrl.set_setpoint(math.radians(60.0), 0.0)
        duration = ctrl.move.duration
        assert duration > 1.5
        t, peak = 0.0, 0.0
        while t < duration - 0.02:
            t += 0.01
            ref = ctrl.current_reference(t)
            ctrl.step(ref.position + ahead, ref.position / d.static_gain, t)
            peak = max(peak, ctrl.integral)
        return peak

    leak = finger_controller.MOVE_INTEGRAL_LEAK
    peak = charge()
    assert 0.5 * leak * ahead < peak < 1.1 * leak * ahead
    monkeypatch.setattr(finger_controller, 'MOVE_INTEGRAL_LEAK', math.inf)
    assert charge() > 2.0 * peak


def test_the_law_never_drives_above_the_pressure_ceiling(designs, pump):
    d = designs['design1']
    # The largest angle at a 60 % ceiling is unreachable: the law must stop at the ceiling.
    trace, _, ctrl = _step(d, pump, FingerController, target=d.max_angle,
                           pressure_ceiling_fraction=0.6)
    assert np.max(trace.pressure) < 0.6 * d.safe_pressure * 1.03


def test_measured_pressure_above_the_ceiling_stops_pressurizing(designs, pump):
    # Even when the estimate says low pressure (a lagging filter), a measured pressure
    # over the ceiling must never get a pressurizing command.
    d = designs['design1']
    cfg = ControllerConfig(d, pump)
    ctrl = FingerController(cfg)
    ctrl.step(0.0, 0.0, 0.0)
    ctrl.set_setpoint(d.max_angle, 0.0)
    for k in range(1, 30):
        ctrl.step(0.01 * k * 0.2, 0.0, 0.01 * k)   # closing, pressure read as zero
    # A filter that lags badly: it believes there is no pressure at all.
    ctrl.estimator.update = lambda theta, pressure, rate: np.array([theta, 0.0, 0.0])
    assert ctrl.step(0.1, 0.5 * cfg.pressure_ceiling, 0.30) > 0.0  # below: still closing
    assert ctrl.step(0.1, 1.01 * cfg.pressure_ceiling, 0.31) <= 0.0  # above: never pressurize


def test_the_law_respects_the_stroke(designs, pump):
    d = designs['design1']
    ctrl = FingerController(ControllerConfig(d, pump))
    ctrl.step(0.0, 0.0, 0.0)
    ctrl.governor.plunger = pump.stroke - 0.001  # beyond the margin
    ctrl.set_setpoint(d.max_angle, 0.01)
    for k in range(10):
        omega = ctrl.step(0.0, 0.0, 0.02 + 0.01 * k)
        assert omega <= 0.0


def test_anti_windup_freezes_the_integrator_when_saturated(designs, pump):
    d = designs['design1']
    ctrl = FingerController(ControllerConfig(d, pump))
    ctrl.step(0.0, 0.0, 0.0)
    ctrl.set_setpoint(math.pi / 2, 0.0)
    # The finger never moves (blocked): the command saturates, the integral stays bounded.
    for k in range(1, 500):
        ctrl.step(0.0, 50e3, 0.01 * k)
    assert ctrl.saturated
    assert abs(ctrl.integral) < 0.5


@pytest.mark.parametrize('bad', [math.nan, math.inf, -0.1, 3.5, 'x'])
def test_invalid_setpoints_are_rejected_and_change_nothing(designs, pump, bad):
    ctrl = FingerController(ControllerConfig(designs['design1'], pump))
    ctrl.step(0.0, 0.0, 0.0)
    ctrl.set_setpoint(0.5, 0.0)
    before = ctrl.move
    with pytest.raises(InvalidReferenceError):
        ctrl.set_setpoint(bad, 0.1)
    with pytest.raises(InvalidReferenceError):
        ctrl.set_reference(bad, 0.0, 0.0, 0.1)
    assert ctrl.move is before


def test_streamed_reference_is_followed(designs, pump):
    d = designs['design1']
    plant = GripperPlant(d, pump, ('left',), seed=2)
    ctrl = FingerController(ControllerConfig(d, pump))
    move = plan_move(ctrl.bending, 0.2, ReferencePoint(0.0), 1.0, 70e3,
                     lambda p: 0.5 * pump.max_motor_speed * ctrl.pump_gain.gain(p))
    errors = []
    for k in range(400):
        t = k * 0.01
        r = move.sample(t)
        ctrl.set_reference(r.position, r.velocity, r.acceleration, t)
        m = plant.measure()[0]
        plant.set_command('left', ctrl.step(m.theta, m.pressure, t))
        plant.advance(0.01)
        errors.append(plant.fingers[0].state.theta - r.position)
    assert max(abs(e) for e in errors[-50:]) < math.radians(1.0)
    assert max(abs(e) for e in errors) < math.radians(6.0)


def test_time_optimal_bound_is_below_what_the_controller_reaches(designs, pump):
    d = designs['design1']
    trace, m, _ = _step(d, pump, FingerController)
    bending = d.bending(omega_n=d.true_natural_frequency)
    bound = time_optimal_step(bending, math.pi / 2,
                              PumpLimits(pump, d.chamber_volume, d.safe_pressure),
                              dt=0.02, hold=2.0, horizon=4.0)
    assert 0.2 < bound.settling_time < m.settling_time


def _drive_into(mode: str, design, pump) -> tuple:
    """Return (plant, controller, t) with the controller running in ``mode``."""
    plant = GripperPlant(design, pump, ('left',), seed=4)
    ctrl = FingerController(ControllerConfig(design, pump))
    if mode == 'pending_setpoint':
        ctrl.set_setpoint(math.radians(50.0), 0.0)   # before any measurement
        return plant, ctrl, 0.0
    t = 0.0
    for _ in range(50):
        m = plant.measure()[0]
        plant.set_command('left', ctrl.step(m.theta, m.pressure, t))
        plant.advance(0.01)
        t += 0.01
    if mode == 'planned_move':
        ctrl.set_setpoint(math.radians(60.0), t)
    elif mode == 'streamed':
        ctrl.set_reference(math.radians(30.0), 0.2, 0.0, t)
    elif mode == 'pressure_hold':
        ctrl.set_pressure_hold(30.0e3, t)
    for _ in range(80):
        m = plant.measure()[0]
        plant.set_command('left', ctrl.step(m.theta, m.pressure, t))
        plant.advance(0.01)
        t += 0.01
    return plant, ctrl, t


@pytest.mark.parametrize('change', ['weights', 'damping'])
@pytest.mark.parametrize('mode', ['idle', 'pending_setpoint', 'planned_move', 'streamed',
                                  'pressure_hold'])
def test_retuning_carries_every_state_over(designs, pump, mode, change):
    design = designs['design1']
    plant, ctrl, t = _drive_into(mode, design, pump)
    assert ctrl.mode == mode
    if change == 'weights':
        weights = LqiWeights(angle=math.radians(0.8), pressure_rate=80.0e3)
        new = ctrl.retuned(ControllerConfig(design, pump, weights=weights))
        assert new.config.weights == weights
    else:   # a calibration's measured damping (the coordinator publishes it)
        new = ctrl.retuned(ControllerConfig(design, pump, model_damping_ratio=0.5))
        assert new.bending.damping_ratio == 0.5 and ctrl.bending.damping_ratio == 0.6
    assert new.gains.K.tolist() != ctrl.gains.K.tolist()
    assert new.mode == ctrl.mode
    assert (new.move, new.streamed, new.hold_pressure) == (
        ctrl.move, ctrl.streamed, ctrl.hold_pressure)
    assert new.reference == ctrl.reference
    assert (new.integral, new.governor.plunger, new.last_rate, new.last_command) == (
        ctrl.integral, ctrl.governor.plunger, ctrl.last_rate, ctrl.last_command)
    assert new.estimator.initialised == ctrl.estimator.initialised
    np.testing.assert_array_equal(new.estimate, ctrl.estimate)
    # And it goes on doing the same job: a hold keeps the pressure, a move reaches its goal.
    for _ in range(300):
        m = plant.measure()[0]
        plant.set_command('left', new.step(m.theta, m.pressure, t))
        plant.advance(0.01)
        t += 0.01
    m = plant.measure()[0]
    if mode == 'pressure_hold':
        assert abs(m.pressure - 30.0e3) < 1.5e3
    elif mode == 'planned_move':
        assert abs(math.degrees(m.theta) - 60.0) < 1.5
    elif mode == 'pending_setpoint':
        assert new.mode == 'planned_move' and abs(math.degrees(m.theta) - 50.0) < 1.5


def test_the_model_damping_ratio_is_the_designs_unless_set(designs, pump):
    d = designs['design4']
    assert ControllerConfig(d, pump).model.bending.damping_ratio == d.damping_ratio
    assert ControllerConfig(d, pump, model_damping_ratio=0.52).model.bending.damping_ratio == \
        0.52
    with pytest.raises(ValueError, match="model_damping_ratio must be 0 .the design's. or at "
                       'least 0.1'):
        ControllerConfig(d, pump, model_damping_ratio=0.05)
    with pytest.raises(ConfigError, match='model_damping_ratio'):
        ControllerConfig(d, pump, model_damping_ratio=math.nan)


def test_retuning_refuses_another_design(designs, pump):
    ctrl = FingerController(ControllerConfig(designs['design1'], pump))
    with pytest.raises(ValueError, match='design'):
        ctrl.retuned(ControllerConfig(designs['design2'], pump))


def test_follow_dispatches_a_finger_reference(designs, pump):
    ctrl = FingerController(ControllerConfig(designs['design1'], pump))
    ctrl.follow(FingerReference(pressure=20.0e3), 0.0)
    assert ctrl.mode == 'pressure_hold' and ctrl.hold_pressure == 20.0e3
    ctrl.follow(FingerReference(point=ReferencePoint(0.3, 0.1, 0.0)), 0.0)
    assert ctrl.mode == 'streamed' and ctrl.hold_pressure is None
    with pytest.raises(InvalidReferenceError):
        ctrl.follow(FingerReference(), 0.0)
    assert ctrl.mode == 'streamed'


def test_a_target_out_of_reach_under_the_ceiling_is_reported_with_the_reachable_angle(
        designs, pump):
    from dataclasses import replace

    from spa_gripper.core.sim.plant import FingerTruth
    design = designs['design1']
    config = ControllerConfig(design, pump)
    weak = replace(FingerTruth.nominal(design), static_gain=0.5 * design.static_gain)
    reach = math.degrees(weak.static_gain * config.pressure_ceiling)
    assert reach < 85.0    # a 90 deg target cannot be reached under the ceiling
    plant = GripperPlant(design, pump, ('left',), seed=2, truths=[weak],
                         pressure_limit=math.inf)
    controller = FingerController(config)
    trace = simulate(plant, {'left': controller}, 8.0,
                     lambda t: 0.0 if t < 0.5 else math.pi / 2)['left']
    assert controller.unreachable is not None
    final = float(np.mean(trace.theta[-50:]))
    assert abs(math.degrees(controller.unreachable - final)) < 1.0
    assert abs(math.degrees(final) - reach) < 3.0
    # Held at the ceiling by the governor alone (no interlock), which aims a sensor noise
    # below it: the true pressure never passes it.
    assert max(trace.pressure) <= config.pressure_ceiling
    # A new, reachable target clears it; a reachable step never sets it.
    controller.set_setpoint(math.radians(30.0), plant.time)
    assert controller.unreachable is None
    normal = FingerController(config)
    simulate(GripperPlant(design, pump, ('left',), seed=2), {'left': normal}, 6.0,
             lambda t: 0.0 if t < 0.5 else math.pi / 2)
    assert normal.unreachable is None


def test_a_move_planned_from_a_moving_start_never_swings_past_its_ends(designs, pump):
    # The square wave's falling edge (the paper's Fig. 9) came 0.1 s before the rise to 60 deg
    # had ended: the start's jerk stretched over a 5.6 s move took the reference to 84 deg.
    config = ControllerConfig(designs['design2'], pump)
    controller = FingerController(config)
    bending, gain = controller.bending, controller.pump_gain
    rate = lambda p: 0.9 * pump.max_motor_speed * gain.gain(p)  # noqa: E731
    rise = plan_move(bending, 0.0, ReferencePoint(0.0), math.radians(60.0), 72.2e3, rate)
    start = rise.sample(rise.end_time - 0.1)
    assert start.jerk != 0.0 and start.acceleration != 0.0
    fall = plan_move(bending, 0.0, start, 0.0, 72.2e3, rate)
    positions = [fall.sample(t).position for t in np.linspace(0.0, fall.duration, 400)]
    margin = math.radians(1.0) + 0.5 * abs(start.velocity)
    assert max(positions) <= start.position + margin
    assert min(positions) >= -margin
    assert fall.target == pytest.approx(0.0, abs=1e-9)


def test_a_planned_move_waits_for_a_finger_that_cannot_keep_up(designs, pump):
    # The finger does not move (held back: the ceiling, a slow motor): the move's clock
    # stops once the finger is PACE_LAG_STOP behind, instead of running on to the target
    # and leaving a gap to be closed with an overshoot; it resumes as the finger follows.
    from spa_gripper.core.control.finger_controller import PACE_LAG_STOP
    d = designs['design1']
    ctrl = FingerController(ControllerConfig(d, pump))
    t = 0.0
    ctrl.step(0.0, 0.0, t)
    ctrl.set_setpoint(math.radians(60.0), t)
    for _ in range(300):
        t += 0.01
        ctrl.step(0.0, 0.0, t)
    assert ctrl.move_clock < ctrl.move.duration
    assert ctrl.reference.position <= PACE_LAG_STOP + math.radians(0.2)
    assert ctrl.reference.velocity == pytest.approx(0.0, abs=1e-9)
    paused = ctrl.move_clock
    for _ in range(50):   # the finger now follows the reference exactly
        t += 0.01
        ctrl.step(ctrl.reference.position, 0.0, t)
    assert ctrl.move_clock > paused + 0.3


def test_the_governor_alone_holds_the_true_pressure_under_the_ceiling_on_noisy_sensors(
        designs, pump):
    # The robustness sweep's sensors (noise doubled), a finger too weak for its target and
    # a motor four times slower than identified, no interlock: pinned at the ceiling for
    # seconds, the true pressure stays at or below it.
    from dataclasses import replace

    from spa_gripper.core.sim.plant import FingerTruth, SensorModel
    design = designs['design2']
    config = ControllerConfig(design, pump)
    weak = replace(FingerTruth.nominal(design), static_gain=0.6 * design.static_gain,
                   motor_time_constant=0.04)
    base = SensorModel()
    noisy = replace(base, flex_noise_std=2 * base.flex_noise_std,
                    pressure_noise_std=2 * base.pressure_noise_std)
    plant = GripperPlant(design, pump, ('left',), seed=5, truths=[weak], sensor_model=noisy,
                         pressure_limit=math.inf)
    controller = FingerController(config)
    trace = simulate(plant, {'left': controller}, 6.0,
                     lambda t: 0.0 if t < 0.5 else design.max_angle)['left']
    assert max(trace.pressure) > 0.98 * config.pressure_ceiling   # it was pinned there
    assert max(trace.pressure) <= config.pressure_ceiling


def _step_with_lost_samples(design, pump, seed: int, lost: float) -> tuple:
    """A 90 deg step where a fraction ``lost`` of the samples never reach the controller."""
    plant = GripperPlant(design, pump, ('left',), seed=seed)
    controller = FingerController(ControllerConfig(design, pump))
    rng = np.random.default_rng(seed)
    target = math.pi / 2
    times, angles = [], []
    for k in range(700):
        t = plant.time
        if k == 50:
            controller.set_setpoint(target, t)
        m = plant.measure()[0]
        if rng.random() >= lost:   # else the last command stays applied, as on the device
            plant.set_command('left', controller.step(m.theta, m.pressure, t))
        times.append(t)
        angles.append(plant.fingers[0].state.theta)
        plant.advance(0.01)
    return settling_time(np.array(times) - 0.5, np.array(angles), target), controller


def test_lost_samples_are_made_up_for(designs, pump):
    # One sample in ten lost: the controller makes up the periods it did not see (filter,
    # gain model, plunger), so the step settles as without losses.  (Taking each step for one
    # period took Design 2 from 1.9 to 2.7 s, 3.1 % overshoot.)
    design = designs['design2']
    for seed in (1000, 1001):
        clean, _ = _step_with_lost_samples(design, pump, seed, 0.0)
        lossy, controller = _step_with_lost_samples(design, pump, seed, 0.1)
        assert controller.missed_periods > 30
        assert lossy <= clean + 0.1


def test_a_gap_past_the_command_deadline_restarts_estimation(designs, pump):
    # A controller process stopped for 3 s mid-move (the plant's deadline stopped the pump
    # after 0.1 s): the catch-up would replay the last command for 5 periods; instead the
    # filter and the plunger start again from the measurement.  A gap of 3 periods is
    # still made up for.
    design = designs['design1']
    plant = GripperPlant(design, pump, ('left',), seed=1000)
    controller = FingerController(ControllerConfig(design, pump))
    controller.set_setpoint(math.radians(60.0), plant.time)
    for _ in range(40):
        m = plant.measure()[0]
        plant.set_command('left', controller.step(m.theta, m.pressure, plant.time))
        plant.advance(0.01)
    plant.advance(0.03)   # three periods with no sample
    m = plant.measure()[0]
    controller.step(m.theta, m.pressure, plant.time)
    assert controller.estimation_restarts == 0 and controller.missed_periods == 3
    dead_reckoned = controller.governor.plunger
    plant.advance(3.0)    # the last command ran on: the plunger moved far
    m = plant.measure()[0]
    plant.set_command('left', controller.step(m.theta, m.pressure, plant.time))
    assert controller.estimation_restarts == 1
    assert controller.missed_periods == 3
    # From the measured pressure, then the new command's period (the dead reckoning ignores
    # the motor's 10 ms lag there: about 1 mm), against 13 mm had it caught up 5 periods.
    plant.advance(0.01)
    truth = plant.fingers[0].state.plunger
    assert abs(controller.governor.plunger - truth) < 0.15 * abs(dead_reckoned - truth)


class HeldPlanner(Executor):
    """A planner that finishes its plans when the test says: a thread as slow as wanted."""

    def __init__(self, fail: bool = False) -> None:
        self.queue = []
        self.fail = fail

    def submit(self, fn, *args, **kwargs) -> Future:
        future = Future()
        self.queue.append((future, fn, args, kwargs))
        return future

    def finish(self) -> None:
        for future, fn, args, kwargs in self.queue:
            if self.fail:
                future.set_exception(RuntimeError('planner broke'))
            else:
                future.set_result(fn(*args, **kwargs))
        self.queue.clear()


def _held(design, pump, fail: bool = False):
    """A controller at rest on ``design`` whose plans wait for the test: (it, its planner)."""
    planner = HeldPlanner(fail)
    ctrl = FingerController(ControllerConfig(design, pump), planner)
    ctrl.step(0.0, 0.0, 0.0)
    return ctrl, planner


def test_a_plan_off_the_loop_never_holds_a_step(designs, pump):
    # While the planner works, every step returns a command on the reference in force
    # (at rest at 0 rad); the move starts when a step adopts the plan, and it is the move
    # that planning inside the call at that time gives.
    d = designs['design4']
    ctrl, planner = _held(d, pump)
    inline = FingerController(ControllerConfig(d, pump))
    inline.step(0.0, 0.0, 0.0)
    ctrl.set_setpoint(math.pi / 2, 0.01)
    assert len(planner.queue) == 1
    for k in range(2, 6):
        assert math.isfinite(ctrl.step(0.0, 0.0, 0.01 * k))
        assert ctrl.mode.name != 'PLANNED_MOVE' and ctrl.reference.position == 0.0
    planner.finish()
    inline.set_setpoint(math.pi / 2, 0.06)
    ctrl.step(0.0, 0.0, 0.06)
    assert ctrl.mode.name == 'PLANNED_MOVE' and ctrl.move.t0 == pytest.approx(0.06)
    assert ctrl.move.duration == pytest.approx(inline.move.duration)
    for s in np.linspace(0.0, ctrl.move.duration, 7):
        assert ctrl.move.sample(0.06 + s).position == pytest.approx(
            inline.move.sample(0.06 + s).position, abs=1e-12)
    assert ctrl.plans_off_loop == 1 and ctrl.plan_wait == pytest.approx(0.05)


def test_a_newer_reference_supersedes_a_plan_under_way(designs, pump):
    ctrl, planner = _held(designs['design1'], pump)
    ctrl.set_setpoint(math.radians(60.0), 0.01)
    ctrl.set_setpoint(math.radians(30.0), 0.02)
    ctrl.set_pressure_hold(10e3, 0.03)
    planner.finish()
    ctrl.step(0.0, 0.0, 0.04)
    assert ctrl.mode.name == 'PRESSURE_HOLD' and ctrl.plans_off_loop == 0
    ctrl.set_setpoint(math.radians(60.0), 0.05)
    ctrl.set_setpoint(math.radians(30.0), 0.06)
    planner.finish()
    ctrl.step(0.0, 0.0, 0.07)
    assert ctrl.move.target == pytest.approx(math.radians(30.0))


def test_an_outage_plans_a_pending_setpoint_again_from_the_finger(designs, pump):
    # A setpoint still being planned when the measurements went stale is planned anew at
    # the first fresh sample, from where the finger is then.
    ctrl, planner = _held(designs['design1'], pump)
    ctrl.set_setpoint(math.radians(60.0), 0.01)
    ctrl.reset()
    planner.finish()   # the old plan: dropped
    ctrl.step(math.radians(5.0), 2e3, 1.0)
    assert ctrl.mode.name == 'PENDING_SETPOINT' and len(planner.queue) == 1
    planner.finish()
    ctrl.step(math.radians(5.0), 2e3, 1.01)
    assert ctrl.mode.name == 'PLANNED_MOVE'
    assert ctrl.move.sample(ctrl.move.t0).position == pytest.approx(math.radians(5.0))
    assert ctrl.move.target == pytest.approx(math.radians(60.0))


def test_a_plan_that_fails_keeps_the_reference_in_force(designs, pump):
    ctrl, planner = _held(designs['design1'], pump, fail=True)
    ctrl.set_setpoint(math.radians(60.0), 0.01)
    planner.finish()
    assert math.isfinite(ctrl.step(0.0, 0.0, 0.02))
    assert ctrl.plan_failures == 1 and 'planner broke' in ctrl.last_plan_failure
    assert ctrl.reference.position == 0.0


def test_a_thread_planned_step_settles_like_one_planned_inline(designs, pump):
    # The node's planner (a one-thread pool): the setpoint's plan is made in the thread,
    # adopted by the next step, and the step lands on 90 deg as the inline one does.
    d = designs['design1']
    with ThreadPoolExecutor(max_workers=1) as pool:
        plant = GripperPlant(d, pump, ('left',), seed=1)
        ctrl = FingerController(ControllerConfig(d, pump), pool)
        inline = FingerController(ControllerConfig(d, pump))
        for c in (ctrl, inline):
            c.step(0.0, 0.0, 0.0)
            c.set_setpoint(math.pi / 2, 0.0)
        assert ctrl.mode.name != 'PLANNED_MOVE'
        assert ctrl.wait_for_plan(timeout=30.0)
        dt = plant.sensors.model.sample_period
        for _ in range(int(6.0 / dt)):   # the closed loop, as simulate() runs it
            m = plant.measure()[0]
            plant.set_command('left', ctrl.step(m.theta, m.pressure, plant.time))
            plant.advance(dt)
    assert ctrl.plans_off_loop == 1 and ctrl.move.target == pytest.approx(math.pi / 2)
    assert ctrl.move.duration == pytest.approx(inline.move.duration)
    assert abs(math.degrees(plant.fingers[0].state.theta) - 90.0) < 0.5


def test_a_retune_carries_every_field_it_does_not_build_from_the_config(designs, pump):
    # retuned() copies all but the config-built attributes, so a field added to the
    # controller later cannot be silently dropped by a retune.
    from spa_gripper.core.control.finger_controller import BUILT_FROM_CONFIG
    d = designs['design1']
    ctrl = FingerController(ControllerConfig(d, pump))
    ctrl.step(0.0, 0.0, 0.0)
    ctrl.set_setpoint(math.radians(40.0), 0.0)
    for k in range(1, 30):
        ctrl.step(math.radians(0.5 * k), 1e3 * k, 0.01 * k)
    ctrl.newly_added_field = object()
    new = ctrl.retuned(ControllerConfig(d, pump, weights=LqiWeights(angle=0.02)))
    assert new.gains is not ctrl.gains
    for name, value in vars(ctrl).items():
        if name in BUILT_FROM_CONFIG or name == 'gain_estimate':
            continue
        assert getattr(new, name) is value, name
    assert new.estimator.x == ctrl.estimator.x and new.estimator.x is not ctrl.estimator.x
    # The gain estimate is rebased on the new model, with all it has learnt.
    learnt = ('ratio', 'initialised', 'model_angle', '_model_rate', '_cross', '_square')
    assert [getattr(new.gain_estimate, n) for n in learnt] == \
        [getattr(ctrl.gain_estimate, n) for n in learnt]


def test_a_retune_on_a_measured_damping_runs_the_gain_estimate_on_it(designs, pump):
    # Design 4, seed 1001's left finger (damping 0.503): calibrated through the coordinator,
    # then retuned on the damping fitted there (calibrate_free does it, as the node does),
    # it lands its 90 deg step as a fresh controller on that damping does (with the
    # estimate's model left on the design's 0.6, it took 0.91 s instead of 0.75).
    d = designs['design4']
    settled = {}
    for kind in ('retuned', 'fresh'):
        plant = GripperPlant(d, pump, FINGERS, seed=1001)
        controllers = {f: FingerController(ControllerConfig(d, pump)) for f in FINGERS}
        coordinator = Coordinator(CoordinatorConfig(d, pump), 0.01)
        t = calibrate_free(plant, coordinator, controllers)
        for _ in range(100):
            t = coordinated_period(plant, coordinator, controllers, t)
        zeta = coordinator.damping_ratios['left']
        assert zeta == pytest.approx(0.503, abs=0.01)
        config = ControllerConfig(d, pump, model_damping_ratio=zeta)
        ctrl = controllers['left'] if kind == 'retuned' else FingerController(config)
        assert ctrl.config == config
        assert ctrl.gain_estimate._a == FingerController(config).gain_estimate._a
        ctrl.set_setpoint(math.pi / 2, t)
        start, samples = t, []
        for _ in range(300):
            m = plant.measure()[0]
            plant.set_command('left', ctrl.step(m.theta, m.pressure, t))
            samples.append((t - start, m.theta))
            plant.advance(0.01)
            t += 0.01
        a = np.array(samples)
        settled[kind] = settling_time(a[:, 0], a[:, 1], math.pi / 2)
    assert settled['retuned'] == pytest.approx(settled['fresh'], abs=0.03), settled
    assert settled['retuned'] < 0.8


def test_a_finger_above_its_reference_at_zero_gauge_leaves_the_integrator(designs, pump):
    # At 0 Pa the syringe cannot vent further: a finger that returns slower than its
    # reference there (its own damped return, or after the controller was stopped) must
    # not wind the integrator, or the next close waits for it to unwind.
    d = designs['design1']
    ctrl = FingerController(ControllerConfig(d, pump))
    ctrl.step(0.0, 0.0, 0.0)
    ctrl.set_reference(0.0, 0.0, 0.0, 0.0)
    for k in range(1, 101):
        ctrl.step(math.radians(5.0), 0.0, 0.01 * k)
    assert abs(ctrl.integral) < 1e-9
    # Above the floor an error of the same sign does charge it (the law can vent there).
    held = FingerController(ControllerConfig(d, pump))
    held.step(math.radians(20.0), math.radians(20.0) / d.static_gain, 0.0)
    held.set_reference(math.radians(19.9), 0.0, 0.0, 0.0)
    for k in range(1, 11):
        held.step(math.radians(20.0), math.radians(20.0) / d.static_gain, 0.01 * k)
    assert held.integral > 0.5 * 0.1 * math.radians(0.1)
