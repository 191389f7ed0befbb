# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The gripper actions over DDS, driven like an arm stack drives them (installed executables).

A MoveIt-like handle sends ``control_msgs/action/GripperCommand`` with the position of a
trajectory's last point and a max_effort and reads only the result code; the
:class:`~spa_gripper.client.GripperClient` is what an arm program uses.
"""

import math
import time

from action_msgs.msg import GoalStatus
from control_msgs.action import GripperCommand, ParallelGripperCommand
from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.action import ActionClient
from spa_gripper.client import GripperClient
from spa_gripper.core.sim.grasp_trials import safe_grasp_force
from spa_gripper.core.sim.objects import OBJECTS

from .harness import next_domain_id, Probe, Stack

NS = '/spa_gripper'
FORCE_TOLERANCE = 0.5
"""N: true contact force against the requested one (see the force-limited test)."""


class Handle:
    """A MoveIt-like GripperCommand handle beside the client, on one probe."""

    def __init__(self, domain: int) -> None:
        self.probe = Probe(domain, 'arm')
        self.client = GripperClient(NS, 'arm_client', context=self.probe.context)
        node = self.probe.node
        self.gripper = ActionClient(node, GripperCommand, f'{NS}/gripper_cmd')
        self.parallel = ActionClient(node, ParallelGripperCommand, f'{NS}/parallel_gripper_cmd')
        self.diagnostics = self.probe.record(DiagnosticArray, '/diagnostics', 50)
        assert self.client.wait_until_ready(60.0), f'not ready: {self.client.state}'

    def send(self, client: ActionClient, goal, feedback=None):
        """Send a goal; return its handle (None when rejected)."""
        assert client.wait_for_server(timeout_sec=10.0)
        with self.probe.paused():   # not while the probe's executor runs (see Probe)
            future = client.send_goal_async(goal, feedback_callback=feedback)
        self.probe.wait_for(future.done, 10.0, 'the goal response')
        handle = future.result()
        return handle if handle.accepted else None

    def result(self, handle, timeout: float = 30.0):
        with self.probe.paused():
            future = handle.get_result_async()
        self.probe.wait_for(future.done, timeout, 'the goal result')
        return future.result()

    def start(self, position: float, max_effort: float = 0.0, feedback=None):
        """Send a GripperCommand goal (position rad, max_effort N); its handle or None."""
        goal = GripperCommand.Goal()
        goal.command.position, goal.command.max_effort = position, max_effort
        return self.send(self.gripper, goal, feedback)

    def moveit(self, position: float, max_effort: float = 0.0) -> int:
        """What MoveIt does: send position and max_effort, read the result code."""
        handle = self.start(position, max_effort)
        return -1 if handle is None else self.result(handle).status

    def object_status(self, name: str, since: float) -> dict:
        """The latest sim_plant object diagnostics published after ``since``."""
        key = f'sim_plant: object {name}'

        def fresh():
            with self.probe.lock:
                for t, msg in reversed(self.diagnostics):
                    for s in msg.status:
                        if t > since and s.name == key:
                            return {kv.key: kv.value for kv in s.values}
            return None
        self.probe.wait_for(lambda: fresh() is not None, 5.0, f'diagnostics of {key}')
        return fresh()

    def close(self) -> None:
        self.client.destroy_node()
        self.probe.close()


def _stack(tmp_path_factory, *args: str):
    domain = next_domain_id()
    stack = Stack(domain, tmp_path_factory.mktemp('actions'))
    stack.start_plain('bringup', 'bringup', *args)
    return stack, Handle(domain)


@pytest.fixture(scope='module')
def empty(tmp_path_factory):
    stack, arm = _stack(tmp_path_factory, '--seed', '4')
    yield stack, arm
    arm.close()
    stack.stop()


def test_a_goal_while_not_ready_is_rejected(tmp_path):
    # The coordinator alone: no controllers, so it stays STARTING and refuses goals.
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    stack.start('coordinator', 'coordinator')
    probe = Probe(domain, 'arm')
    try:
        client = ActionClient(probe.node, GripperCommand, f'{NS}/gripper_cmd')
        assert client.wait_for_server(timeout_sec=30.0)
        goal = GripperCommand.Goal()
        goal.command.position = 0.5
        with probe.paused():
            future = client.send_goal_async(goal)
        probe.wait_for(future.done, 10.0, 'the goal response')
        assert not future.result().accepted
        assert 'goal rejected: not ready (STARTING: waiting for' in stack.log('coordinator')
    finally:
        probe.close()
        stack.stop()


def test_closing_on_an_object_stalls_and_allow_stalling_decides(tmp_path_factory):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    stack, arm = _stack(tmp_path_factory, '--object', 'tomato', '--object-offset', '0.0005',
                        '--seed', '3')
    try:
        assert arm.moveit(math.radians(100.0)) == GoalStatus.STATUS_SUCCEEDED
        assert arm.client.state == 'HOLDING'
        assert arm.client.release().succeeded
        client = arm.probe.node.create_client(SetParameters,
                                              f'{NS}/coordinator/set_parameters')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(SetParameters.Request(parameters=[Parameter(
            name='allow_stalling', value=ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                                        bool_value=False))]))
        arm.probe.wait_for(future.done, 10.0, 'set allow_stalling')
        assert future.result().results[0].successful
        assert arm.moveit(math.radians(100.0)) == GoalStatus.STATUS_ABORTED
        assert arm.client.release().succeeded
    finally:
        arm.close()
        stack.stop()


@pytest.mark.parametrize('name', sorted(OBJECTS))
def test_force_limited_grasps_give_the_requested_force(tmp_path_factory, name):
    obj = OBJECTS[name]
    stack, arm = _stack(tmp_path_factory, '--object', name, '--object-offset', '0.0005',
                        '--seed', '5')
    try:
        safe = safe_grasp_force(obj)
        for force in (0.6 * safe, safe):
            result = arm.client.grasp(force=force)
            assert result.succeeded and result.stalled, (force, result)
            # The estimate is regulated to the request; the true force differs by the
            # finger's static-gain error (up to 15 %) and the tip-stiffness assumption.
            assert abs(result.effort - force) < 0.1 * force + 0.05, (force, result)
            time.sleep(1.2)
            status = arm.object_status(name, time.monotonic() - 0.2)
            true = [float(status['left_force_n']), float(status['right_force_n'])]
            print(f'{name}: requested {force:.2f} N, estimated {result.effort:.2f} N, true '
                  f"{true[0]:.2f} / {true[1]:.2f} N, peak {float(status['peak_force_n']):.2f} N")
            # Measured bound: the estimate uses the nominal static gain, the finger's true one
            # is off by up to 15 %, so the true force is off by k_tip L dk_s P, up to 0.48 N
            # over benchmarks/grasp_success.py's 200 force-limited grasps.
            assert all(abs(f - force) <= FORCE_TOLERANCE for f in true), (force, true)
            assert float(status['peak_force_n']) < obj.crush_force, (force, status)
            assert status['outcome'] != 'crushed'
            assert arm.client.release().succeeded
    finally:
        arm.close()
        stack.stop()


# The tests that start their own stacks come before those on the module's `empty` stack:
# that one lives until the module ends, and its four processes beside another stack stalled
# the sensors 0.3 s on a 2-core machine (a goal sent then was aborted: controllers STALE).


def test_open_move_and_close_on_nothing_reach_the_goal(empty):
    _, arm = empty
    moved = arm.client.move_to(math.radians(40.0))
    assert moved.succeeded and moved.reached_goal and not moved.stalled, moved
    assert abs(math.degrees(moved.position) - 40.0) < 2.0
    # A closing goal with nothing between the fingers stops at the goal: reached, no stall.
    closed = arm.client.grasp(position=math.radians(60.0))
    assert closed.succeeded and closed.reached_goal and not closed.stalled, closed
    assert closed.effort == 0.0
    opened = arm.client.release()
    assert opened.succeeded and opened.reached_goal, opened
    assert arm.moveit(math.radians(30.0)) == GoalStatus.STATUS_SUCCEEDED


@pytest.mark.parametrize('position,effort', [(math.nan, 0.0), (3.0, 0.0), (0.5, -1.0),
                                             (0.5, math.inf)])
def test_invalid_goals_are_rejected_and_change_nothing(empty, position, effort):
    _, arm = empty
    before = arm.client.state
    assert arm.moveit(position, effort) == -1
    assert arm.client.state == before


@pytest.mark.parametrize('position,force,reason', [
    (math.nan, None, 'goal position nan rad is outside'),
    (5.0, None, 'goal position 5.0 rad is outside'),
    (-0.5, None, 'goal position -0.5 rad is outside'),
    (0.5, -1.0, 'max_effort')])
def test_a_refused_goal_comes_back_with_its_reason(empty, position, force, reason):
    _, arm = empty
    before = arm.client.state
    if force is None:
        result = arm.client.move_to(position)
    else:
        result = arm.client.grasp(force=force, position=position)
    assert result.status == 'rejected' and reason in result.message, result
    assert result.state == before, result   # refused: nothing changed


def test_the_client_works_after_the_caller_spins_its_node_elsewhere(empty):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rcl_interfaces.srv import GetParameters
    _, arm = empty
    # Ordinary rclpy practice on the client's node: a service client of one's own, spun
    # to completion on another executor (which takes the node from the client's).
    service = arm.client.create_client(GetParameters, f'{NS}/coordinator/get_parameters')
    assert service.wait_for_service(timeout_sec=10.0)
    future = service.call_async(GetParameters.Request(names=['goal_tolerance']))
    rclpy.spin_until_future_complete(arm.client, future, timeout_sec=10.0,
                                     executor=SingleThreadedExecutor(context=arm.probe.context))
    assert future.done() and future.result().values
    moved = arm.client.move_to(math.radians(20.0))
    assert moved.succeeded and moved.reached_goal, moved
    assert arm.client.release().succeeded
    arm.client.destroy_client(service)


def test_feedback_comes_at_10_hz_or_more(empty):
    _, arm = empty
    stamps = []
    handle = arm.start(math.radians(70.0), feedback=lambda m: stamps.append(time.monotonic()))
    result = arm.result(handle)
    assert result.status == GoalStatus.STATUS_SUCCEEDED
    duration = stamps[-1] - stamps[0]
    assert duration > 0.5 and (len(stamps) - 1) / duration >= 10.0, (len(stamps), duration)
    assert arm.client.release().succeeded


def test_a_new_goal_preempts_the_old_one(empty):
    _, arm = empty
    old = arm.start(math.radians(90.0))
    time.sleep(0.4)
    new = arm.start(0.0)
    assert arm.result(old).status == GoalStatus.STATUS_ABORTED
    final = arm.result(new)
    assert final.status == GoalStatus.STATUS_SUCCEEDED and final.result.reached_goal


def test_cancel_stops_the_motion_and_holds(empty):
    _, arm = empty
    handle = arm.start(math.radians(90.0))
    time.sleep(2.0)  # 0.4 into the 4.9 s approach to 90 deg: about 30 deg
    with arm.probe.paused():
        cancel = handle.cancel_goal_async()
    arm.probe.wait_for(cancel.done, 5.0, 'the cancel response')
    result = arm.result(handle)
    assert result.status == GoalStatus.STATUS_CANCELED
    held = result.result.position
    assert math.radians(5.0) < held < math.radians(85.0), (held, arm.client.state)
    time.sleep(1.0)
    assert arm.client.state == 'IDLE'
    # Holding where it was canceled: a no-op move there reaches it at once.
    stay = arm.client.move_to(max(held, 0.05))
    assert stay.succeeded and abs(stay.position - held) < math.radians(3.0), (stay, held)
    assert arm.client.release().succeeded


def test_stop_reports_where_the_fingers_stopped(empty):
    _, arm = empty
    handle = arm.start(math.radians(90.0))
    time.sleep(1.5)  # 0.3 into the 4.9 s approach: about 15 deg
    stopped = arm.client.stop()
    assert stopped.succeeded and stopped.state == 'STOPPED', stopped
    assert math.radians(1.0) < stopped.position < math.radians(85.0), stopped
    assert arm.result(handle).status == GoalStatus.STATUS_ABORTED
    # (Afterwards the fingers settle on the air the syringes hold: a few degrees further
    # on a rising move, as their dynamics lag the pressure.)
    assert math.isfinite(arm.client.position)
    assert arm.client.release().succeeded


def test_joint_commands_streamed_as_topic_based_ros2_control_does(empty):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    stack, arm = empty
    refusals = arm.probe.record(String, f'{NS}/refusals', 10, lambda m: m.data)
    pub = arm.probe.publisher(JointState, f'{NS}/joint_commands')
    joints = arm.probe.record(JointState, f'{NS}/joint_states', 10,
                              lambda m: dict(zip(m.name, m.position)))
    target = math.radians(25.0)
    # The same command every 20 ms for 4 s: one goal, not a restart per message.
    t0 = time.monotonic()
    while time.monotonic() - t0 < 4.0:
        pub.publish(JointState(name=['left_finger_joint', 'right_finger_joint'],
                               position=[target, target]))
        time.sleep(0.02)
    assert stack.log('bringup').count('joint_commands goal: 25.0 deg') == 1
    with arm.probe.lock:
        last = joints[-1][1]
    for name in ('left_finger_joint', 'right_finger_joint'):
        assert abs(last[name] - target) < math.radians(2.5), last
    # What the actions refuse is refused here too, with the reason where the arm sees it.
    pub.publish(JointState(name=['thumb_joint'], position=[0.3]))
    arm.probe.wait_for(lambda: any('joint_commands name=[thumb_joint]' in r and
                                   'unknown joints' in r for _, r in refusals), 5.0,
                       'the refusal')
    assert arm.client.release().succeeded


def test_parallel_gripper_command_with_one_and_two_joints(empty):
    _, arm = empty

    def goal(names, positions, efforts=()):
        g = ParallelGripperCommand.Goal()
        g.command.name, g.command.position = list(names), [float(p) for p in positions]
        g.command.effort = [float(e) for e in efforts]
        return g

    handle = arm.send(arm.parallel, goal(['left_finger_joint'], [0.5]))
    result = arm.result(handle)
    assert result.status == GoalStatus.STATUS_SUCCEEDED and result.result.reached_goal
    assert list(result.result.state.name) == ['left_finger_joint', 'right_finger_joint']
    assert all(abs(p - 0.5) < math.radians(2.0) for p in result.result.state.position)
    handle = arm.send(arm.parallel, goal(['left_finger_joint', 'right_finger_joint'],
                                         [0.3, 0.3]))
    assert arm.result(handle).status == GoalStatus.STATUS_SUCCEEDED
    # The fingers move in sync: different targets, unknown or repeated joints are refused.
    assert arm.send(arm.parallel, goal(['left_finger_joint', 'right_finger_joint'],
                                       [0.3, 0.8])) is None
    assert arm.send(arm.parallel, goal(['thumb_joint'], [0.3])) is None
    assert arm.send(arm.parallel, goal(['left_finger_joint'] * 2, [0.3, 0.3])) is None
    assert arm.client.release().succeeded


def test_a_prefix_names_the_joints_and_frames_in_another_namespace(tmp_path_factory):
    # What two grippers on one robot need: their own namespace and joint names.
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import FluidPressure, JointState
    domain = next_domain_id()
    stack = Stack(domain, tmp_path_factory.mktemp('prefixed'))
    stack.start_plain('bringup', 'bringup', '--namespace', 'g1', '--prefix', 'g1_', '--seed', '5')
    probe = Probe(domain, 'arm')
    try:
        client = GripperClient('/g1', 'g1_client', context=probe.context)
        assert client.wait_until_ready(60.0), client.state
        joints = probe.record(JointState, '/g1/joint_states', qos_profile_sensor_data,
                              lambda m: list(m.name))
        frames = probe.record(FluidPressure, '/g1/left/pressure', qos_profile_sensor_data,
                              lambda m: m.header.frame_id)
        probe.wait_for(lambda: joints and frames, 10.0, 'joint_states and pressure')
        assert joints[-1][1] == ['g1_left_finger_joint', 'g1_right_finger_joint']
        assert frames[-1][1] == 'g1_left_finger_link'
        parallel = ActionClient(probe.node, ParallelGripperCommand, '/g1/parallel_gripper_cmd')
        assert parallel.wait_for_server(timeout_sec=10.0)

        def send(names):
            goal = ParallelGripperCommand.Goal()
            goal.command.name, goal.command.position = names, [0.3] * len(names)
            with probe.paused():
                future = parallel.send_goal_async(goal)
            probe.wait_for(future.done, 10.0, 'the goal response')
            return future.result()
        assert not send(['left_finger_joint']).accepted      # the unprefixed name is unknown
        handle = send(['g1_left_finger_joint'])
        assert handle.accepted
        with probe.paused():
            result = handle.get_result_async()
        probe.wait_for(result.done, 30.0, 'the result')
        answer = result.result()
        assert answer.status == GoalStatus.STATUS_SUCCEEDED, answer
        assert list(answer.result.state.name) == ['g1_left_finger_joint', 'g1_right_finger_joint']
        assert client.release().succeeded
        client.destroy_node()
    finally:
        probe.close()
        stack.stop()
