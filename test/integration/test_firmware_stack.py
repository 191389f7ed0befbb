# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The real firmware in simavr under the whole host stack: a step, and a grasp with a lift."""

import json
import math
from pathlib import Path
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.sim.closed_loop import settling_time
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from .harness import next_domain_id, Probe, Stack
from .test_firmware import Device, needs_firmware
from .test_gripper import _latched

NS = '/spa_gripper'


class Rig:
    """firmware_bench + sensor_driver + two controllers, and a probe (test_serial_link's)."""

    def __init__(self, tmp_path: Path) -> None:
        self.device = Device('firmware', tmp_path, '--seed', '5')
        self.device.port.close()    # the driver owns the port
        stack = self.device.stack
        stack.start('driver', 'sensor_driver', '-p', f'port:={self.device.link}')
        for f in FINGERS:
            stack.start(f'controller_{f}', 'controller', '-p', f'finger:={f}',
                        '-r', f'__node:=controller_{f}')
        self.probe = Probe(stack.domain_id)
        self.joints = self.probe.record(JointState, f'{NS}/joint_states',
                                        qos_profile_sensor_data,
                                        lambda m: dict(zip(m.name, m.position)))
        self.diagnostics = self.probe.record(DiagnosticArray, '/diagnostics', 50)
        self.setpoints = {f: self.probe.publisher(Float64, f'{NS}/{f}/setpoint')
                          for f in FINGERS}
        self.commands = {f: self.probe.record(JointState, f'{NS}/{f}/pump_command',
                                              qos_profile_sensor_data,
                                              lambda m: float(m.velocity[0]))
                         for f in FINGERS}
        self.states = self.probe.controller_states()
        self.probe.wait_running(self.states, 60.0)

    def report(self, finger: str, t0: float, rows: np.ndarray, settled: float) -> str:
        """Say what a step that did not settle did: its trace and the nodes' counters."""
        with self.probe.lock:
            commands = np.array([(t, v) for t, v in self.commands[finger] if t >= t0])
            statuses = {s.name: {kv.key: kv.value for kv in s.values}
                        for _, a in self.diagnostics for s in a.status}
        lines = [f'{finger} settled {settled:.2f} s after the step; every 0.1 s: '
                 't s, angle deg, pump command rad/s']
        for t in np.arange(0.0, rows[-1, 0] - t0, 0.1):
            k = np.searchsorted(rows[:, 0] - t0, t)
            c = np.searchsorted(commands[:, 0] - t0, t) if len(commands) else 0
            command = commands[min(c, len(commands) - 1), 1] if len(commands) else math.nan
            lines.append(f'  {t:4.1f} {math.degrees(rows[min(k, len(rows) - 1), 1]):7.2f} '
                         f'{command:7.1f}')
        keys = ('late_commands', 'missed_periods', 'static_gain_ratio', 'motor_lag_estimate_s',
                'integral_rad_s', 'reference_rad', 'step_period_max_s', 'own_stalls')
        controller = statuses.get(f'controller: {finger} finger', {})
        lines.append('controller: ' + ', '.join(f'{k} {controller.get(k)}' for k in keys))
        driver = statuses.get('sensor_driver: serial link', {})
        counters = ('stale_command_zeroed', 'late_commands_refused', 'expired_commands',
                    'stale_dropped', 'lost_frames', 'device_restarts')
        lines.append('driver: ' + ', '.join(f'{k} {driver.get(k)}' for k in counters))
        return '\n'.join(lines)

    def close(self) -> None:
        self.probe.close()
        self.device.stack.stop()


@needs_firmware
def test_a_90_degree_step_through_the_firmware_settles_like_the_simulation(tmp_path):
    rig = Rig(tmp_path)
    try:
        target = math.pi / 2
        t0 = time.monotonic()
        for pub in rig.setpoints.values():
            pub.publish(Float64(data=target))
        time.sleep(5.0)
        for f in FINGERS:
            with rig.probe.lock:
                rows = np.array([(t, j[f'{f}_finger_joint']) for t, j in rig.joints
                                 if t >= t0])
            # The tolerance of the step against sim_plant and device_emulator
            # (test_serial_link): settled within 4 s, final within 1 deg.
            settled = settling_time(rows[:, 0] - t0, rows[:, 1], target)
            assert settled < 4.0, rig.report(f, t0, rows, settled)
            final = rows[rows[:, 0] > rows[-1, 0] - 0.5, 1].mean()
            assert abs(math.degrees(final - target)) < 1.0, f
        with rig.probe.lock:
            found = [s for _, a in rig.diagnostics for s in a.status
                     if s.name == 'sensor_driver: serial link']
        values = {kv.key: kv.value for kv in found[-1].values}
        assert values['link'] == 'streaming'
        assert values['device_version'] == 'protocol 2, firmware 2.0.0, 2 fingers at 100 Hz'
        assert int(values['crc_errors']) == 0 and int(values['lost_frames']) == 0
    finally:
        rig.close()


@needs_firmware
def test_grasp_hold_lift_and_release_through_the_firmware(tmp_path):
    stack = Stack(next_domain_id(), tmp_path)
    link = tmp_path / 'tty'
    bench = stack.start_plain('firmware', 'firmware_bench', '--link', str(link), '--object',
                              'sponge', '--object-offset', '0.0005', '--seed', '2',
                              stdin=subprocess.PIPE)
    deadline = time.monotonic() + 30
    while not link.is_symlink():
        assert time.monotonic() < deadline, stack.log('firmware')
        time.sleep(0.05)
    stack.start_plain('bringup', 'bringup', '--hardware', '--port', str(link))
    probe = Probe(stack.domain_id)
    try:
        states = probe.record(String, f'{NS}/state', _latched(), lambda m: m.data)
        probe.wait_for(lambda: states and states[-1][1] == 'IDLE', 60.0, 'state IDLE')
        client = probe.node.create_client(Trigger, f'{NS}/grasp')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(Trigger.Request())
        probe.wait_for(future.done, 30.0, 'the grasp to answer')
        reply = future.result()
        assert reply.success and 'holding' in reply.message, reply.message

        def say(line: str) -> dict:
            marker = len(stack.log('firmware').splitlines())
            bench.stdin.write((line + '\n').encode())
            bench.stdin.flush()
            end = time.monotonic() + 5
            while time.monotonic() < end:
                new = stack.log('firmware').splitlines()[marker:]
                found = [ln for ln in new if ln.startswith('{') or ln == 'ok']
                if found:
                    return json.loads(found[-1]) if found[-1].startswith('{') else {}
                time.sleep(0.05)
            raise AssertionError(f'no reply to {line}')

        say('lift 1')
        time.sleep(1.5)
        assert states[-1][1] == 'HOLDING'
        status = say('status')
        assert status['lifting'] and status['object'] == 'held', status
        say('lift 0')
        release = probe.node.create_client(Trigger, f'{NS}/release')
        assert release.wait_for_service(timeout_sec=10.0)
        future = release.call_async(Trigger.Request())
        probe.wait_for(future.done, 30.0, 'the release to answer')
        assert future.result().success, future.result().message
        probe.wait_for(lambda: states[-1][1] == 'IDLE', 5.0, 'IDLE after the release')
        assert 'Traceback' not in stack.log('bringup')
    finally:
        probe.close()
        stack.stop()


@needs_firmware
def test_garbage_and_a_pulled_cable_between_the_firmware_and_the_driver(tmp_path):
    rig = Rig(tmp_path)
    try:
        def driver(since: float) -> dict:
            rig.probe.wait_for(lambda: any(
                t >= since for t, a in rig.diagnostics for s in a.status
                if s.name == 'sensor_driver: serial link'), 5.0, 'driver diagnostics')
            with rig.probe.lock:
                found = [s for t, a in rig.diagnostics if t >= since for s in a.status
                         if s.name == 'sensor_driver: serial link']
            return {kv.key: kv.value for kv in found[-1].values}

        before = driver(time.monotonic())
        assert rig.device.command('garbage 400') == 'ok'
        time.sleep(1.5)
        after = driver(time.monotonic())
        assert int(after['discarded_bytes']) > int(before['discarded_bytes'])
        assert after['link'] == 'streaming'
        assert rig.states['left'][-1][1] == 'RUNNING'
        # The cable: the port vanishes for 1 s, the driver reopens it, the stack resumes.
        assert rig.device.command('close 1.0') == 'ok'
        rig.probe.wait_for(lambda: rig.states['left'][-1][1] == 'STALE', 5.0, 'STALE')
        rig.probe.wait_running(rig.states, 15.0)
        resumed = driver(time.monotonic() + 0.5)
        assert int(resumed['reconnects']) == int(before['reconnects']) + 1
        assert resumed['link'] == 'streaming'
        assert resumed['device_version'].startswith('protocol 2, firmware 2.0.0')
    finally:
        rig.close()
