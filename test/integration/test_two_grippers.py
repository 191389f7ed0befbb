# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Two grippers on one DDS domain, each in its own namespace with its own prefix (issue 28)."""

import threading

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from spa_gripper.client import GripperClient
from std_msgs.msg import String

from .harness import LATCHED, next_domain_id, Probe, Stack

GRIPPERS = (('/left_gripper', 'left_', 'tomato', '3'), ('/right_gripper', 'right_', 'sponge', '4'))


@pytest.mark.parametrize('composed', [False, True], ids=['separate', 'composed'])
def test_two_prefixed_grippers_grasp_at_once_and_nothing_crosses(tmp_path, composed):
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    # The arm's participant, its subscriptions and clients exist before the grippers start:
    # a process's first send to a participant it has just discovered can stall its sending
    # thread for up to a second under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (Fast DDS's
    # shared-memory port check; docs/arm_integration.md), and an arm that joined just after
    # IDLE could so send a gripper to FAULT.  Joined first, the gripper meets it while starting.
    probe = Probe(domain, 'arm')
    clients = {}
    try:
        names = {ns: probe.record(JointState, f'{ns}/joint_states', qos_profile_sensor_data,
                                  lambda m: tuple(m.name)) for ns, *_ in GRIPPERS}
        states = {ns: probe.record(String, f'{ns}/state', LATCHED, lambda m: m.data)
                  for ns, *_ in GRIPPERS}
        diagnostics = probe.record(DiagnosticArray, '/diagnostics', 50,
                                   lambda m: {s.hardware_id for s in m.status})
        clients = {ns: GripperClient(ns, f'arm_{prefix}client', context=probe.context)
                   for ns, prefix, *_ in GRIPPERS}
        for ns, prefix, obj, seed in GRIPPERS:
            stack.start_plain(ns.strip('/'), 'bringup', '--namespace', ns, '--prefix', prefix,
                              '--object', obj, '--object-offset', '0.0005', '--seed', seed,
                              *(['--composed'] if composed else []))
        for ns, client in clients.items():
            assert client.wait_until_ready(90.0), (ns, client.state, stack.log(ns.strip('/')))
        results = {}

        def grasp(ns: str) -> None:
            results[ns] = clients[ns].grasp(timeout=30.0)
        threads = [threading.Thread(target=grasp, args=(ns,)) for ns in clients]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=60.0)
        for ns, *_ in GRIPPERS:
            assert results[ns].succeeded and results[ns].stalled, (ns, results[ns])
            assert results[ns].state == 'HOLDING', results[ns]
        # One gripper's release leaves the other holding: no command crossed.
        left, right = (ns for ns, *_ in GRIPPERS)
        with probe.lock:
            mark = len(states[right])
        assert clients[left].release(timeout=30.0).succeeded
        with probe.lock:
            assert [s for _, s in states[right][mark:]] in ([], ['HOLDING']), states[right]
            assert states[right][-1][1] == 'HOLDING'
            assert states[left][-1][1] == 'IDLE'
        assert clients[right].release(timeout=30.0).succeeded
        with probe.lock:
            for ns, prefix, *_ in GRIPPERS:
                seen = {n for _, joint_names in names[ns] for n in joint_names}
                assert seen == {f'{prefix}left_finger_joint', f'{prefix}right_finger_joint'}, ns
            ids = set().union(*(h for _, h in diagnostics))
        assert {ns for ns, *_ in GRIPPERS} <= ids, ids
    finally:
        for client in clients.values():
            client.destroy_node()
        probe.close()
        stack.stop()
