# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""sensor_driver as a managed node, driven through the standard lifecycle_msgs services."""

import json
import subprocess
import time

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from spa_gripper.nodes.messages import pump_command_message
from std_msgs.msg import String

from .harness import LATCHED, next_domain_id, Probe, Stack

NS = '/spa_gripper'


class ManagedDriver:
    """device_emulator + a sensor_driver left to a lifecycle manager (this test)."""

    def __init__(self, tmp_path, *driver_args: str) -> None:
        self.link = tmp_path / 'tty'
        self.events = tmp_path / 'events.jsonl'
        self.stack = Stack(next_domain_id(), tmp_path)
        self.stack.start_plain('emulator', 'device_emulator', '--link', str(self.link),
                               '--events', str(self.events), stdin=subprocess.PIPE)
        deadline = time.monotonic() + 20
        while not self.link.is_symlink():
            assert time.monotonic() < deadline, self.stack.log('emulator')
            time.sleep(0.05)
        self.stack.start('driver', 'sensor_driver', '-p', f'port:={self.link}',
                         '-p', 'autostart:=false', *driver_args)
        self.probe = Probe(self.stack.domain_id, 'manager')
        node = self.probe.node
        self.change = node.create_client(ChangeState, f'{NS}/sensor_driver/change_state')
        self.get = node.create_client(GetState, f'{NS}/sensor_driver/get_state')
        assert self.change.wait_for_service(timeout_sec=30.0)
        assert self.get.wait_for_service(timeout_sec=30.0)
        self.joints = self.probe.record(JointState, f'{NS}/joint_states',
                                        qos_profile_sensor_data, lambda m: m.header.stamp)
        self.connection = self.probe.record(String, f'{NS}/connection_state', LATCHED,
                                            lambda m: m.data)
        self.command = self.probe.publisher(JointState, f'{NS}/left/pump_command')

    def state(self) -> str:
        future = self.get.call_async(GetState.Request())
        self.probe.wait_for(future.done, 5.0, 'get_state')
        return future.result().current_state.label

    def transition(self, transition_id: int) -> bool:
        future = self.change.call_async(ChangeState.Request(
            transition=Transition(id=transition_id)))
        self.probe.wait_for(future.done, 10.0, f'transition {transition_id}')
        return future.result().success

    def joint_count(self, since: float) -> int:
        with self.probe.lock:
            return sum(1 for t, _ in self.joints if t >= since)

    def drive(self, speed: float, seconds: float) -> None:
        """Publish a pump command for the left finger at 100 Hz, stamped now."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            now = self.probe.node.get_clock().now().to_msg()
            self.command.publish(pump_command_message('left', speed, now))
            time.sleep(0.01)

    def device_speeds(self, since: float) -> list:
        rows = [json.loads(ln) for ln in self.events.read_text().splitlines() if ln] \
            if self.events.exists() else []
        return [r['speeds'] for r in rows if r['t'] >= since]

    def close(self) -> None:
        self.probe.close()
        self.stack.stop()


def test_the_driver_is_configured_activated_deactivated_and_cleaned_up_by_a_manager(tmp_path):
    d = ManagedDriver(tmp_path)
    try:
        assert d.state() == 'unconfigured'
        t0 = time.monotonic()
        time.sleep(0.5)
        assert d.joint_count(t0) == 0 and not d.device_speeds(0.0)   # the port is not open
        # configure: port open, handshake done; the sensors are published, pumps not driven.
        assert d.transition(Transition.TRANSITION_CONFIGURE)
        assert d.state() == 'inactive'
        t1 = time.monotonic()
        d.drive(20.0, 0.5)
        assert d.joint_count(t1) > 20
        told = d.device_speeds(t1)
        assert told and all(s == [0.0, 0.0] for s in told), told[-3:]
        # activate: the commands reach the device.
        assert d.transition(Transition.TRANSITION_ACTIVATE)
        assert d.state() == 'active'
        t2 = time.monotonic()
        d.drive(20.0, 0.5)
        assert any(s[0] == 20.0 for s in d.device_speeds(t2))
        # deactivate: zero at once, and still reading.
        assert d.transition(Transition.TRANSITION_DEACTIVATE)
        t3 = time.monotonic()
        d.drive(20.0, 0.5)
        told = d.device_speeds(t3 + 0.02)
        assert told and all(s == [0.0, 0.0] for s in told), told[:3]
        assert d.joint_count(t3) > 20
        # cleanup: the port closes, nothing is published.
        assert d.transition(Transition.TRANSITION_CLEANUP)
        assert d.state() == 'unconfigured'
        t4 = time.monotonic()
        time.sleep(0.5)
        assert d.joint_count(t4 + 0.1) == 0
        with d.probe.lock:
            seen = [s for _, s in d.connection]
        assert seen[-1] == 'disconnected' and 'streaming' in seen, seen
        assert d.transition(Transition.TRANSITION_CONFIGURE)   # and back again
        assert d.state() == 'inactive'
    finally:
        d.close()


def test_configure_fails_with_the_reason_when_no_device_answers(tmp_path):
    d = ManagedDriver(tmp_path, '-p', 'handshake_timeout:=0.5')
    try:
        d.stack.procs['emulator'].stdin.write(b'deaf_hellos 100\n')
        d.stack.procs['emulator'].stdin.flush()
        time.sleep(0.2)
        assert not d.transition(Transition.TRANSITION_CONFIGURE)
        assert d.state() == 'unconfigured'
        assert 'configure failed: no VERSION within handshake_timeout 0.5 s' in \
            d.stack.log('driver')
        d.stack.procs['emulator'].stdin.write(b'deaf_hellos 0\n')
        d.stack.procs['emulator'].stdin.flush()
        time.sleep(0.2)
        assert d.transition(Transition.TRANSITION_CONFIGURE)
        assert d.state() == 'inactive'
    finally:
        d.close()
