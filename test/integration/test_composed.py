# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The composed gripper (``bringup --composed``: every node in one gripper_container process).

The arm-facing tests of test_gripper.py and test_actions.py run here again, unchanged,
against the composed stack (pytest resolves their ``gripper`` and ``empty`` fixtures in
this module); the tests below check what is particular to composition: the same node
names and parameters as separate processes, a clean Ctrl-C with the pumps at zero, and
a separate process that stands in for one of the composed nodes.
"""

import math
import os
import re
import signal
import time

import pytest
from rcl_interfaces.srv import GetParameters
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from . import test_actions as action_tests
from . import test_gripper as gripper_tests
from .harness import next_domain_id, Stack
from .test_actions import Handle
from .test_gripper import Arm

NS = '/spa_gripper'
SEPARATE_NODES = {'sim_plant', 'controller_left', 'controller_right', 'coordinator',
                  'coordinator_services', 'coordinator_actions'}
"""The gripper's nodes as separate processes (bringup without --composed)."""


def _composed(tmp, *args: str) -> Stack:
    stack = Stack(next_domain_id(), tmp)
    stack.start_plain('bringup', 'bringup', '--composed', *args)
    return stack


def _pid_of_container(stack: Stack) -> int:
    deadline = time.monotonic() + 30.0
    while True:
        found = re.findall(r'started (\w+) \(pid (\d+)', stack.log('bringup'))
        if found:
            assert [label for label, _ in found] == ['gripper_container'], found
            return int(found[0][1])
        assert time.monotonic() < deadline, stack.log('bringup')
        time.sleep(0.1)


# The tests with stacks of their own come first (see test_gripper.py).


def test_one_process_with_the_nodes_names_and_parameters_of_separate_ones(tmp_path):
    stack = _composed(tmp_path, '--design', 'design2', '--seed', '3')
    arm = Arm(stack.domain_id)
    try:
        pid = _pid_of_container(stack)
        names = arm.probe.node.get_node_names_and_namespaces()
        ours = {name for name, ns in names if ns == NS}
        assert ours == SEPARATE_NODES, names
        # Each node got its own arguments: the finger of each controller, the preset of all.
        client = arm.probe.node.create_client(GetParameters, f'{NS}/controller_right/'
                                              'get_parameters')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(GetParameters.Request(names=['finger', 'design_preset']))
        arm.probe.wait_for(future.done, 10.0, 'get_parameters')
        values = [v.string_value for v in future.result().values]
        assert values == ['right', 'design2'], values
        assert stack.alive() == ['bringup'] and os.path.exists(f'/proc/{pid}')
        log = stack.log('bringup')
        assert 'gripper ready' in log and 'Traceback' not in log, log
    finally:
        arm.close()
        stack.stop()


def test_ctrl_c_stops_the_composed_gripper_with_the_pumps_at_zero(tmp_path):
    stack = _composed(tmp_path, '--seed', '5')
    arm = Arm(stack.domain_id)
    reliable = {f: arm.probe.record(JointState, f'{NS}/{f}/pump_command', 50,
                                    lambda m: m.velocity[0])
                for f in ('left', 'right')}
    try:
        pid = _pid_of_container(stack)
        pub = arm.probe.publisher(Float64, f'{NS}/command')
        pub.publish(Float64(data=math.radians(30.0)))
        arm.probe.wait_for(lambda: arm.state() == 'MOVING', 5.0, 'state MOVING')
        arm.probe.wait_for(lambda: all(len(r) > 10 for r in reliable.values()), 10.0,
                           'pump commands on the reliable subscriptions')
        proc = stack.procs['bringup']
        proc.send_signal(signal.SIGINT)
        time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
        log = stack.log('bringup')
        assert 'Traceback' not in log and 'did not stop' not in log, log
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
        with arm.probe.lock:
            for f in ('left', 'right'):
                assert reliable[f] and reliable[f][-1][1] == 0.0, (f, reliable[f][-3:])
    finally:
        arm.close()
        stack.stop()


def test_a_separate_process_stands_in_for_a_composed_node(tmp_path):
    # The container with the plant only; the controllers and the coordinator as processes
    # of their own on the same topics: the gripper comes up and moves as one.
    stack = _composed(tmp_path, '--no-control', '--seed', '6')
    for finger in ('left', 'right'):
        stack.start(f'controller_{finger}', 'controller', '-p', f'finger:={finger}', '-r',
                    f'__node:=controller_{finger}')
    stack.start('coordinator', 'coordinator')
    arm = Arm(stack.domain_id)
    try:
        joints = arm.probe.record(JointState, f'{NS}/joint_states', qos_profile_sensor_data,
                                  lambda m: dict(zip(m.name, m.position)))
        pub = arm.probe.publisher(Float64, f'{NS}/command')
        pub.publish(Float64(data=math.radians(15.0)))
        arm.probe.wait_for(lambda: 'MOVING' in [s for _, s in arm.states], 5.0, 'MOVING')
        arm.probe.wait_for(lambda: arm.state() == 'IDLE', 15.0, 'IDLE after the move')
        time.sleep(0.5)
        with arm.probe.lock:
            last = joints[-1][1]
        for joint in ('left_finger_joint', 'right_finger_joint'):
            assert abs(math.degrees(last[joint]) - 15.0) < 2.5, last
    finally:
        arm.close()
        stack.stop()


@pytest.fixture(scope='module')
def gripper(tmp_path_factory):
    stack = _composed(tmp_path_factory.mktemp('composed'), '--object', 'sponge',
                      '--object-offset', '0.0005', '--seed', '2')
    arm = Arm(stack.domain_id)
    yield stack, arm
    arm.close()
    stack.stop()


@pytest.fixture(scope='module')
def empty(tmp_path_factory):
    stack = _composed(tmp_path_factory.mktemp('composed_actions'), '--seed', '4')
    arm = Handle(stack.domain_id)
    yield stack, arm
    arm.close()
    stack.stop()


# The arm-facing tests, collected here after the ones above (collection follows the order
# of definition), so that the module's stacks start only once those are done.
test_grasp_holds_the_object_and_release_opens = \
    gripper_tests.test_grasp_holds_the_object_and_release_opens
test_nan_and_out_of_range_commands_change_nothing = \
    gripper_tests.test_nan_and_out_of_range_commands_change_nothing
test_command_moves_both_fingers_in_sync_and_stop_holds_at_once = \
    gripper_tests.test_command_moves_both_fingers_in_sync_and_stop_holds_at_once
test_open_move_and_close_on_nothing_reach_the_goal = \
    action_tests.test_open_move_and_close_on_nothing_reach_the_goal
test_invalid_goals_are_rejected_and_change_nothing = \
    action_tests.test_invalid_goals_are_rejected_and_change_nothing
test_feedback_comes_at_10_hz_or_more = action_tests.test_feedback_comes_at_10_hz_or_more
test_a_new_goal_preempts_the_old_one = action_tests.test_a_new_goal_preempts_the_old_one
test_cancel_stops_the_motion_and_holds = action_tests.test_cancel_stops_the_motion_and_holds
test_parallel_gripper_command_with_one_and_two_joints = \
    action_tests.test_parallel_gripper_command_with_one_and_two_joints
