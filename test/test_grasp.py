# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The coordinator (core/grasp/coordinator.py) against the fast simulation (no ROS)."""

import math

import pytest
from spa_gripper.core.errors import InvalidReferenceError, NotReadyYet
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.grasp.states import ControllerState, GripperState
from spa_gripper.core.sim.grasp_trials import run_grasp
from spa_gripper.core.sim.objects import OBJECTS
from spa_gripper.core.sim.plant import GripperPlant

CLOSING, FAULT, IDLE = GripperState.CLOSING, GripperState.FAULT, GripperState.IDLE
MOVING, STOPPED = GripperState.MOVING, GripperState.STOPPED


@pytest.mark.parametrize('name', sorted(OBJECTS))
def test_the_coordinator_grasps_every_object(designs, pump, name):
    r = run_grasp(designs['design1'], pump, OBJECTS[name], 'coordinated', seed=3,
                  offset=0.0005)
    assert r.outcome == 'held', r
    assert r.peak_force < OBJECTS[name].crush_force
    assert r.peak_pressure < designs['design1'].safe_pressure


def test_no_object_is_reported(designs, pump):
    r = run_grasp(designs['design1'], pump, None, 'coordinated', seed=4)
    assert r.outcome == 'no_object'
    assert 'without contact' in r.message


def _feed(c, t, thetas=(0.0, 0.0), pressures=(0.0, 0.0), controllers=True):
    for f, theta, p in zip(('left', 'right'), thetas, pressures):
        c.measure(f, theta, p, t)
        if controllers:
            c.controller_report(f, ControllerState.HELD_AT_ZERO if c.pumps_stopped else
                                ControllerState.RUNNING, t)
            c.controller_output(f, t)


def _fed(designs, pump, thetas=(0.0, 0.0), t=0.0):
    """A coordinator past STARTING: both controllers running, both fingers measured."""
    c = Coordinator(CoordinatorConfig(designs['design1'], pump))
    _feed(c, t, thetas)
    c.step(t)
    assert c.state == IDLE, c.message
    return c


def test_not_ready_until_each_controller_receives_its_reference(designs, pump):
    c = Coordinator(CoordinatorConfig(designs['design1'], pump))
    c.reference_listeners('left', 0)
    _feed(c, 0.0)
    c.step(0.0)
    assert c.state == GripperState.STARTING
    assert 'left controller to receive left/reference' in c.message, c.message
    c.reference_listeners('left', 1)
    _feed(c, 0.01)
    c.step(0.01)
    assert c.state == IDLE, c.message


def test_requests_are_validated(designs, pump):
    c = _fed(designs, pump)
    for bad in (math.nan, math.inf, -0.1, 5.0, 'x'):
        with pytest.raises(InvalidReferenceError):
            c.command(bad, 0.0)
    assert c.state == IDLE and c.motion.move is None
    with pytest.raises(InvalidReferenceError, match='no fresh measurements'):
        c.grasp(0.1 + c.config.stale_timeout + c.config.rest_grace)


def test_the_common_reference_waits_for_a_lagging_finger(designs, pump):
    c = _fed(designs, pump)
    c.command(math.radians(60.0), 0.0)
    t = 0.0
    for _ in range(300):
        t += 0.01
        ref = c.step(t)['left'].point
        # The left finger follows; the right one is stuck at 0.
        _feed(c, t, (ref.position, 0.0))
    assert c.state == MOVING
    lag = c.motion.sample().position
    assert lag <= c.config.sync_lag_stop + 1e-9  # held within the stop lag of the slow finger


def test_a_move_stuck_on_a_finger_that_never_follows_ends(designs, pump):
    # The right finger is blocked at 0 and its controller reports nothing special: the
    # common clock waits, and after settle_timeout without progress the move ends (a
    # command must not stay MOVING for ever).
    c = _fed(designs, pump)
    c.command(math.radians(60.0), 0.0)
    t = 0.0
    while c.state == MOVING and t < 10.0:
        t += 0.01
        out = c.step(t)
        _feed(c, t, (out['left'].point.position, 0.0))
    assert c.state == IDLE and not c.outcome.success
    assert 'the common move waited' in c.outcome.message and 'right 0.0 deg' in \
        c.outcome.message, c.outcome.message
    assert t < c.config.settle_timeout + 2.0
    # Both hold where they are.
    rest = c.step(t + 0.01)
    assert rest['right'].point.position == pytest.approx(0.0)


def test_stale_measurements_fault_and_stop_pumps(designs, pump):
    c = _fed(designs, pump)
    c.grasp(0.0)
    assert c.state == CLOSING
    for k in range(1, 80):  # the loop runs, nothing is measured for 0.8 s
        c.step(k * 0.01)
    assert c.state == FAULT and c.pumps_stopped
    with pytest.raises(InvalidReferenceError):
        c.grasp(0.9)


def test_stop_stops_the_pumps(designs, pump):
    c = _fed(designs, pump)
    c.command(1.0, 0.0)
    c.stop(0.01)
    assert c.state == STOPPED and c.pumps_stopped
    _feed(c, 0.02)
    c.command(0.5, 0.02)
    assert c.state == MOVING and not c.pumps_stopped


def test_holding_is_reported_after_both_contacts(designs, pump):
    r = run_grasp(designs['design1'], pump, OBJECTS['tomato'], 'coordinated', seed=8)
    assert math.isfinite(r.time_to_holding)
    assert r.contact_times[0] is not None and r.contact_times[1] is not None


def test_a_sustained_over_pressure_faults_but_one_noisy_sample_does_not(designs, pump):
    c = _fed(designs, pump)
    c.command(0.5, 0.0)
    safe = designs['design1'].safe_pressure
    _feed(c, 0.01, (0.1, 0.1), (safe + 500.0, 0.0))
    c.step(0.01)
    _feed(c, 0.02, (0.1, 0.1), (safe - 500.0, 0.0))
    c.step(0.02)
    assert c.state == MOVING
    for k in range(3, 20):
        _feed(c, 0.01 * k, (0.1, 0.1), (safe + 500.0, 0.0))
        c.step(0.01 * k)
    assert c.state == FAULT and 'above the safe' in c.message


def test_release_never_drives_a_finger_further_closed(designs, pump):
    # One finger stopped early (a false contact, or an object on one side only), the
    # other closed fully: opening must start at the less-closed finger, not the mean.
    c = _fed(designs, pump)
    low, high = math.radians(15.0), math.radians(80.0)
    for t in (0.0, 0.01):
        _feed(c, t, (low, high), (20e3, 70e3))
    c.grasp(0.01)
    c.release(0.02)
    t = 0.02
    for _ in range(100):
        t += 0.01
        refs = c.step(t)
        assert refs['left'].point.position <= low + 1e-9
        _feed(c, t, (low, high), (20e3, 70e3))


def test_a_target_out_of_reach_is_reported_with_the_angle_reached(designs, pump):
    # A left finger bending 40 % less per Pa than the design: 110 deg needs more than the
    # ceiling.  Its controller says TARGET_UNREACHABLE and the move ends on that, with the
    # angle it reaches, instead of a silent miss after settle_timeout.
    from dataclasses import replace

    from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
    from spa_gripper.core.sim.grasp_trials import controller_state
    from spa_gripper.core.sim.plant import FingerTruth, GripperPlant

    d = designs['design1']
    nominal = FingerTruth.nominal(d)
    plant = GripperPlant(d, pump, truths=[replace(nominal, static_gain=0.6 * d.static_gain),
                                          nominal], seed=3)
    controllers = {f: FingerController(ControllerConfig(d, pump)) for f in ('left', 'right')}
    c = Coordinator(CoordinatorConfig(d, pump))
    goal = math.radians(110.0)
    t, dt, commanded = 0.0, plant.sensors.model.sample_period, False
    while t < 15.0 and (not commanded or c.state == MOVING):
        for f, m in zip(plant.names, plant.measure()):
            c.measure(f, m.theta, m.pressure, t)
            c.controller_report(f, controller_state(c, controllers[f]), t)
            c.controller_output(f, t)
        if not commanded and c.state == IDLE:
            c.command(goal, t)
            commanded, commanded_at, planned = True, t, c.motion.move.duration
        for f, ref in c.step(t).items():
            controllers[f].follow(ref, t)
        for f, m in zip(plant.names, plant.measure()):
            plant.set_command(f, controllers[f].step(m.theta, m.pressure, t))
        if controllers['left'].unreachable is not None:
            reached = math.degrees(controllers['left'].unreachable)
        plant.advance(dt)
        t += dt
    assert c.state == IDLE and not c.outcome.success
    assert 'goal 110.0 deg unreachable under the pressure ceiling: left reaches' in \
        c.outcome.message, c.outcome.message
    assert 'right' not in c.outcome.message.split(':', 1)[1]
    said = float(c.outcome.message.split('left reaches ')[1].split(' deg')[0])
    assert abs(said - reached) < 1.5 and reached < 105.0
    # Then both hold where they are: the short finger off its ceiling.
    assert c.step(t)['left'].point.position == pytest.approx(math.radians(said), abs=0.03)
    # Sooner than the settle timeout after the move would have ended it.
    assert t - commanded_at < planned + c.config.settle_timeout


def _command_and_release(designs, pump, profile, seed=2001, design='design1', **config):
    """Close to 60 deg and open again behind the coordinator; the times to each verdict."""
    from dataclasses import replace

    from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
    from spa_gripper.core.sim.grasp_trials import coordinated_period

    d = designs[design]
    plant = GripperPlant(d, pump, ('left', 'right'), seed=seed)
    controllers = {f: FingerController(ControllerConfig(d, pump)) for f in plant.names}
    c = Coordinator(replace(CoordinatorConfig(d, pump), move_profile=profile, **config))
    t = 0.0
    requests = [lambda now: c.command(math.radians(60.0), now), c.release]
    asked_at, times, kinds, peak_sync = None, [], [], 0.0
    while t < 20.0 and len(times) < 2:
        if c.state == IDLE:
            if asked_at is not None:
                assert c.outcome.success, c.outcome.message
                times.append(t - asked_at)
            if len(times) < 2:
                requests[len(times)](t)
                asked_at = t
                kinds.append(type(c.motion.move).__name__)
        t = coordinated_period(plant, c, controllers, t)
        if asked_at is not None:
            peak_sync = max(peak_sync, abs(plant.fingers[0].state.theta -
                                           plant.fingers[1].state.theta))
    return times, kinds, peak_sync


def test_commanded_moves_and_release_are_shaped_and_stay_in_sync(designs, pump):
    # The coordinator plans its common moves with the controllers' near-time-optimal
    # profile (move_profile: shaped): sooner than the polynomial, both ways, and the
    # mismatched fingers still move together.
    shaped, kinds, sync = _command_and_release(designs, pump, 'shaped')
    smooth, smooth_kinds, _ = _command_and_release(designs, pump, 'smooth')
    assert kinds == ['ShapedMove', 'ShapedMove'] and smooth_kinds == ['SmoothMove'] * 2
    assert len(shaped) == 2 and len(smooth) == 2
    # The close is sooner shaped; the release is the fingers' own return either way (since
    # the pressure floor stopped charging the integrator, 1.94 against 1.91 s p50 over
    # common_moves.py's ten grippers): within 10 %.
    assert shaped[0] < smooth[0] and shaped[1] < 1.1 * smooth[1], (shaped, smooth)
    assert sync < math.radians(5.0)


def test_a_command_during_a_short_stale_spell_waits_for_it_and_then_runs(designs, pump):
    c = _fed(designs, pump)
    for k in range(1, 10):
        _feed(c, 0.01 * k)
        c.step(0.01 * k)
    c.controller_report('left', ControllerState.STALE, 0.1)   # a 0.2 s gap in its samples
    with pytest.raises(NotReadyYet) as err:
        c.grasp(0.12)
    assert err.value.until == pytest.approx(0.1 + c.config.rest_grace)   # at rest
    assert c.command(math.radians(30.0), 0.12, wait=True) is False
    assert c.state == IDLE and c.pending_command is not None
    c.step(0.2)
    assert c.state == IDLE
    _feed(c, 0.3)                                             # running again
    c.step(0.3)
    assert c.state == MOVING and c.pending_command is None and not c.refusals


def test_a_command_through_a_spell_longer_than_the_grace_is_refused_with_the_reason(
        designs, pump):
    c = _fed(designs, pump)
    _feed(c, 0.1)
    c.controller_report('right', ControllerState.STALE, 0.1)
    assert c.command(math.radians(30.0), 0.15, wait=True) is False
    t = 0.15
    while c.pending_command is not None and t < 3.0:
        t += 0.01
        for f in ('left', 'right'):
            c.measure(f, 0.0, 0.0, t)
            c.controller_output(f, t)
        c.step(t)
    assert t == pytest.approx(0.1 + c.config.rest_grace, abs=0.011)   # the grace at rest
    assert len(c.refusals) == 1 and 'right controller STALE' in c.refusals[0][1], c.refusals
    assert c.state == FAULT    # a controller not running past its grace


def test_recover_leaves_fault_once_its_causes_are_gone_and_names_those_that_remain(
        designs, pump):
    c = _fed(designs, pump)
    c.grasp(0.0)
    for k in range(1, 80):   # nothing measured for 0.8 s
        c.step(k * 0.01)
    assert c.state == FAULT
    with pytest.raises(InvalidReferenceError, match='still in FAULT: .*no fresh measurements'):
        c.recover(0.8)
    assert c.state == FAULT
    _feed(c, 0.81)           # measurements back, controllers holding their pumps at zero
    c.recover(0.81)
    assert c.state == IDLE and 'recovered from FAULT' in c.message
    with pytest.raises(InvalidReferenceError, match='not in FAULT'):
        c.recover(0.82)
    _feed(c, 0.83)
    c.command(math.radians(10.0), 0.83)
    assert c.state == MOVING


def test_an_opening_without_a_shaped_fall_uses_the_release_rate(designs, pump):
    # No shaped fall to 0 deg fits Design 4: its release is a smooth move, planned at
    # release_smooth_rate_fraction (1.0) rather than the moves' 0.8; it opens sooner.
    fast, kinds, _ = _command_and_release(designs, pump, 'shaped', design='design4')
    slow, _, _ = _command_and_release(designs, pump, 'shaped', design='design4',
                                      release_smooth_rate_fraction=0.8)
    assert kinds[1] == 'SmoothMove'
    assert len(fast) == 2 and len(slow) == 2
    assert fast[0] == pytest.approx(slow[0])       # the close is not a release
    assert fast[1] < 0.9 * slow[1], (fast, slow)
