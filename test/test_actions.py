# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Gripper goals and their verdicts (core/grasp/actions.py) on the fast in-process loop."""

import math

import pytest
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.errors import InvalidReferenceError
from spa_gripper.core.grasp.actions import GoalStatus, GoalTracker, GripperGoal, SUCCESS_MAX_AGE
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.grasp.states import ControllerState
from spa_gripper.core.sim.objects import OBJECTS
from spa_gripper.core.sim.plant import GripperPlant

JOINTS = ('left_finger_joint', 'right_finger_joint')


def test_gripper_command_goals_are_checked():
    goal = GripperGoal.from_gripper_command(0.8, 2.0, max_angle=2.0)
    assert (goal.position, goal.max_effort) == (0.8, 2.0)
    # MoveIt's parallel: true sends the sum of both joints.
    assert GripperGoal.from_gripper_command(0.8, 0.0, 2.0, parallel_sum=True).position == 0.4
    for position, effort in ((math.nan, 0.0), (2.5, 0.0), (-0.1, 0.0), (0.5, -1.0),
                             (0.5, math.inf), ('x', 0.0)):
        with pytest.raises(InvalidReferenceError):
            GripperGoal.from_gripper_command(position, effort, 2.0)


def test_joint_command_goals_move_the_fingers_in_sync():
    one = GripperGoal.from_joint_command(['right_finger_joint'], [0.5], [], JOINTS, 2.0, 0.03)
    assert one.position == 0.5 and one.max_effort == 0.0
    two = GripperGoal.from_joint_command(list(JOINTS), [0.5, 0.51], [3.0, 2.0], JOINTS, 2.0,
                                         0.03)
    assert two.position == pytest.approx(0.505) and two.max_effort == 2.0
    for names, positions in ((list(JOINTS), [0.2, 0.6]), (['thumb'], [0.2]), ([], []),
                             (['left_finger_joint'] * 2, [0.2, 0.2]),
                             (['left_finger_joint'], [0.2, 0.3])):
        with pytest.raises(InvalidReferenceError):
            GripperGoal.from_joint_command(names, positions, [], JOINTS, 2.0, 0.03)


class Loop:
    """Plant, two controllers and the coordinator stepping together at 100 Hz."""

    def __init__(self, designs, pump, obj=None, seed=2) -> None:
        design = designs['design1']
        self.plant = GripperPlant(design, pump, ('left', 'right'), seed=seed)
        self.plant.place_object(obj, 0.0005)
        self.controllers = {f: FingerController(ControllerConfig(design, pump))
                            for f in self.plant.names}
        self.core = Coordinator(CoordinatorConfig(design, pump), 0.01)
        self.t = 0.0
        self.run_until(lambda: self.core.state == 'IDLE', 2.0)

    def step(self) -> None:
        meas = dict(zip(self.plant.names, self.plant.measure()))
        for f, m in meas.items():
            self.core.measure(f, m.theta, m.pressure, self.t)
            self.core.controller_report(f, ControllerState.RUNNING, self.t)
            self.core.controller_output(f, self.t)
        for f, ref in self.core.step(self.t).items():
            self.controllers[f].follow(ref, self.t)
        for f, m in meas.items():
            command = 0.0 if self.core.pumps_stopped else \
                self.controllers[f].step(m.theta, m.pressure, self.t)
            self.plant.set_command(f, command)
        self.plant.advance(0.01)
        self.t += 0.01

    def run_until(self, done, seconds: float):
        end = self.t + seconds
        while self.t < end:
            self.step()
            result = done()
            if result:
                return result
        return None

    def goal(self, position, effort=0.0, allow_stalling=True, timeout=15.0):
        tracker = GoalTracker(GripperGoal(position, effort), self.core, self.t, timeout,
                              allow_stalling)
        return tracker, self.run_until(lambda: tracker.poll(self.t), timeout + 1.0)


def test_closing_on_nothing_reaches_the_goal(designs, pump):
    loop = Loop(designs, pump)
    _, report = loop.goal(math.radians(60.0))
    assert report.status == GoalStatus.SUCCEEDED and report.reached_goal
    assert not report.stalled and report.effort == 0.0
    assert all(abs(math.degrees(a) - 60.0) < 2.0 for a in report.angles)
    _, report = loop.goal(0.0)
    assert report.status == GoalStatus.SUCCEEDED and report.reached_goal


def test_closing_on_an_object_stalls_and_allow_stalling_decides(designs, pump):
    loop = Loop(designs, pump, OBJECTS['tomato'])
    _, report = loop.goal(math.radians(100.0), effort=2.0)
    assert report.status == GoalStatus.SUCCEEDED and report.stalled
    assert not report.reached_goal
    assert report.effort == pytest.approx(2.0, rel=0.1)
    assert min(loop.plant.contact_forces) > 1.2  # true force within the gain error
    loop.goal(0.0)
    _, report = loop.goal(math.radians(100.0), allow_stalling=False)
    assert report.status == GoalStatus.ABORTED and report.stalled
    assert 'allow_stalling is false' in report.message


def test_cancel_holds_where_the_fingers_are_and_timeout_aborts(designs, pump):
    loop = Loop(designs, pump)
    tracker = GoalTracker(GripperGoal(math.radians(90.0)), loop.core, loop.t, 15.0, True)
    loop.run_until(lambda: False, 2.0)
    report = tracker.cancel(loop.t)
    assert report.status == GoalStatus.CANCELED and loop.core.state == 'IDLE'
    at_cancel = [loop.plant.fingers[i].state.theta for i in range(2)]
    # The hold is a step of the reference to where the fingers were: a finger moving at
    # 0.3 rad/s overshoots it by about 6 deg and settles back within 2 s (a smooth stop
    # is not implemented).
    loop.run_until(lambda: False, 2.0)
    held = [loop.plant.fingers[i].state.theta for i in range(2)]
    assert all(abs(h - c) < math.radians(3.0) for h, c in zip(held, at_cancel)), (
        held, at_cancel)
    loop.run_until(lambda: False, 1.0)
    assert all(abs(loop.plant.fingers[i].state.theta - held[i]) < math.radians(1.0)
               for i in range(2))
    tracker, report = loop.goal(math.radians(90.0), timeout=0.5)
    assert report.status == GoalStatus.ABORTED and 'timed out' in report.message
    assert loop.core.state == 'IDLE'


def test_a_preempted_goal_aborts_and_a_fault_aborts(designs, pump):
    loop = Loop(designs, pump)
    old = GoalTracker(GripperGoal(math.radians(80.0)), loop.core, loop.t, 15.0, True)
    loop.run_until(lambda: False, 0.5)
    assert old.preempt().status == GoalStatus.ABORTED
    new = GoalTracker(GripperGoal(0.0), loop.core, loop.t, 15.0, True)
    assert loop.run_until(lambda: new.poll(loop.t), 10.0).status == GoalStatus.SUCCEEDED
    tracker = GoalTracker(GripperGoal(math.radians(50.0)), loop.core, loop.t, 15.0, True)
    loop.core.controller_report('left', ControllerState.STALE, loop.t)
    # The controller reports STALE from now on: FAULT after controller_grace.
    end = loop.t + 2.0
    while loop.t < end and tracker.poll(loop.t) is None:
        loop.core.controller_report('left', ControllerState.STALE, loop.t)
        loop.core.step(loop.t)
        loop.t += 0.01
    report = tracker.poll(loop.t)
    assert report is not None and report.status == GoalStatus.ABORTED
    assert report.message.startswith('FAULT')


def test_goals_are_refused_while_not_ready(designs, pump):
    core = Coordinator(CoordinatorConfig(designs['design1'], pump), 0.01)
    with pytest.raises(InvalidReferenceError, match='not ready'):
        GoalTracker(GripperGoal(0.5), core, 0.0, 5.0, True)
    with pytest.raises(InvalidReferenceError, match='below min_hold_force'):
        core.grasp(0.0, force=0.1)


def test_a_success_waits_for_fresh_measurements(designs, pump):
    # A release that ends as the plant stops: the last samples show the fingers open, but
    # nothing proves it until a fresh one comes (or the stale ones bring a FAULT).
    loop = Loop(designs, pump)
    loop.goal(math.radians(60.0))
    tracker = GoalTracker(GripperGoal(0.0), loop.core, loop.t, 15.0, True)
    loop.run_until(lambda: loop.core.state == 'IDLE', 10.0)
    t = loop.t + SUCCESS_MAX_AGE + 0.05    # no measurement since
    loop.core.step(t)
    assert tracker.poll(t) is None
    loop.t = t
    loop.step()                            # a fresh sample
    report = tracker.poll(loop.t)
    assert report.status == GoalStatus.SUCCEEDED and report.reached_goal
    # A plant that stays silent: no success ever, the goal times out.
    tracker = GoalTracker(GripperGoal(0.0), loop.core, loop.t, 1.0, True)
    t = loop.t + SUCCESS_MAX_AGE + 0.01
    while tracker.poll(t) is None:
        t += 0.01
        loop.core.step(t)
    assert tracker.verdict.status == GoalStatus.ABORTED, tracker.verdict
