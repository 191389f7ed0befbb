# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""sensor_driver over a real pty against device_emulator, with two controllers, and faults."""

import copy
import json
import math
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.sim.closed_loop import settling_time
from std_msgs.msg import Float64

from .harness import next_domain_id, Probe, Stack

NS = '/spa_gripper'


class SerialGripper:
    """Emulator + driver + two controllers, and a probe."""

    def __init__(self, tmp_path) -> None:
        self.tmp = tmp_path
        self.link = tmp_path / 'tty'
        self.events = tmp_path / 'events.jsonl'
        self.stack = Stack(next_domain_id(), tmp_path)
        self.emulator = self.stack.start_plain(
            'emulator', 'device_emulator', '--link', str(self.link), '--events',
            str(self.events), '--seed', '5', stdin=subprocess.PIPE)
        deadline = time.monotonic() + 20
        while not self.link.is_symlink():
            assert time.monotonic() < deadline, self.stack.log('emulator')
            time.sleep(0.05)
        self.stack.start('driver', 'sensor_driver', '-p', f'port:={self.link}',
                         '-p', 'reconnect_interval:=0.25')
        for f in FINGERS:
            self.stack.start(f'controller_{f}', 'controller', '-p', f'finger:={f}',
                             '-r', f'__node:=controller_{f}')
        self.probe = Probe(self.stack.domain_id)
        # Best effort as published, but 5 s deep: with the sensor profile's 5 samples, a
        # probe thread held up 50 ms (this test process's own scheduling) lost samples at
        # its reader, and a gap in what it received was taken for the driver's.
        deep = copy.copy(qos_profile_sensor_data)
        deep.depth = 500
        self.joints = self.probe.record(JointState, f'{NS}/joint_states', deep,
                                        lambda m: dict(zip(m.name, m.position)))
        # Each sample's stamp (the device's clock): gaps in it are frames not published,
        # whatever the probe's own scheduling does to the reception times.
        self.stamps = self.probe.record(
            JointState, f'{NS}/joint_states', deep,
            lambda m: m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
        self.diagnostics = self.probe.record(DiagnosticArray, '/diagnostics', 50)
        self.setpoints = {f: self.probe.publisher(Float64, f'{NS}/{f}/setpoint')
                          for f in FINGERS}
        self.controller_states = self.probe.controller_states()
        self.probe.wait_running(self.controller_states)
        self.probe.wait_for(lambda: len(self.joints) > 50 and self.device_speeds(), 30.0,
                            'joint_states and pump frames over the serial link')

    def fault(self, line: str) -> None:
        self.emulator.stdin.write((line + '\n').encode())
        self.emulator.stdin.flush()

    def status(self) -> dict:
        marker = len(self.stack.log('emulator').splitlines())
        self.fault('status')
        deadline = time.monotonic() + 5
        while True:
            lines = self.stack.log('emulator').splitlines()[marker:]
            found = [ln for ln in lines if ln.startswith('{')]
            if found:
                return json.loads(found[-1])
            assert time.monotonic() < deadline, 'no status from the emulator'
            time.sleep(0.05)

    def device_speeds(self, since: float = 0.0) -> list:
        """(host time, speeds) of every PUMP frame the device received after ``since``."""
        if not self.events.exists():
            return []
        rows = [json.loads(line) for line in self.events.read_text().splitlines() if line]
        return [(r['t'], r['speeds']) for r in rows if r['t'] >= since]

    def send(self, angle: float) -> None:
        for pub in self.setpoints.values():
            pub.publish(Float64(data=angle))

    def angles(self, finger: str, since: float) -> np.ndarray:
        with self.probe.lock:
            return np.array([(t, j[f'{finger}_finger_joint']) for t, j in self.joints
                             if t >= since])

    def joint_times(self, since: float) -> list:
        with self.probe.lock:
            return [t for t, _ in self.joints if t >= since]

    def sample_stamps(self, since: float) -> np.ndarray:
        """The stamps (s) of the joint_states received after ``since`` (probe time)."""
        with self.probe.lock:
            return np.array(sorted(stamp for t, stamp in self.stamps if t >= since))

    def settle(self, angle: float, timeout: float = 10.0) -> None:
        """Wait until both fingers have been within 1 deg of ``angle`` for 0.3 s."""
        def settled() -> bool:
            now = time.monotonic()
            for f in FINGERS:
                rows = self.angles(f, now - 0.3)
                if rows.size == 0 or np.max(np.abs(rows[:, 1] - angle)) > math.radians(1.0):
                    return False
            return True
        self.probe.wait_for(settled, timeout, f'both fingers at {math.degrees(angle):.0f} deg')

    def driver_counters(self, since: float) -> dict:
        deadline = time.monotonic() + 3
        while True:
            with self.probe.lock:
                found = [s for t, a in self.diagnostics if t >= since for s in a.status
                         if s.name == 'sensor_driver: serial link']
            if found:
                return {kv.key: kv.value for kv in found[-1].values}
            assert time.monotonic() < deadline, 'no driver diagnostics'
            time.sleep(0.05)

    def close(self) -> None:
        self.probe.close()
        self.stack.stop()


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    g = SerialGripper(tmp_path_factory.mktemp('serial'))
    yield g
    g.close()


def test_step_to_90_degrees_over_the_serial_link(rig):
    target = math.pi / 2
    t0 = time.monotonic()
    rig.send(target)
    time.sleep(5.0)
    for f in FINGERS:
        rows = rig.angles(f, t0)
        assert settling_time(rows[:, 0] - t0, rows[:, 1], target) < 4.0, f
        final = rows[rows[:, 0] > rows[-1, 0] - 0.5, 1].mean()
        assert abs(math.degrees(final - target)) < 1.0, f
    counters = rig.driver_counters(time.monotonic())
    assert counters['link'] == 'streaming'
    assert counters['device_version'] == 'protocol 2, firmware 2.0.0, 2 fingers at 100 Hz'


def _counter(c: dict, key: str) -> int:
    return int(c[key])


def test_corrupted_and_dropped_frames_are_counted_exactly(rig):
    rig.send(math.radians(45.0))
    time.sleep(2.0)
    before = rig.driver_counters(time.monotonic() + 0.1)
    injected_before = rig.status()['injected']
    rig.fault('corrupt 20')
    rig.fault('drop 0.3')
    time.sleep(1.5)
    rig.fault('drop 0')
    time.sleep(1.2)
    after = rig.driver_counters(time.monotonic() + 0.1)
    injected = rig.status()['injected']
    corrupted = injected['corrupted'] - injected_before['corrupted']
    dropped = injected['dropped'] - injected_before['dropped']
    assert corrupted == 20 and dropped > 10
    assert _counter(after, 'crc_errors') - _counter(before, 'crc_errors') == corrupted
    # A dropped or corrupted frame leaves a gap in the sequence numbers.
    assert _counter(after, 'lost_frames') - _counter(before, 'lost_frames') == \
        corrupted + dropped
    for f in FINGERS:
        rows = rig.angles(f, time.monotonic() - 2.5)
        assert np.all(np.abs(np.degrees(rows[:, 1]) - 45.0) < 3.0), f


def test_garbage_partial_frames_and_a_flood_keep_valid_frames_flowing(rig):
    # From rest at 45 deg (alone, the 1 s this waited was not enough to get there from 0).
    rig.send(math.radians(45.0))
    rig.settle(math.radians(45.0))
    t0 = time.monotonic()
    before = rig.driver_counters(t0)
    rig.fault('garbage 3000')
    rig.fault('partial')
    rig.fault('flood 10 1.5')
    for _ in range(10):
        rig.fault('garbage 200')
        time.sleep(0.15)
    time.sleep(1.0)
    t1 = time.monotonic()
    times = np.array(rig.joint_times(t0))
    # No valid sample lost for more than 100 ms, judged by the samples' own stamps: one CI
    # run saw a 165 ms gap in the probe's reception times, which also move with the probe
    # thread's own scheduling (not found which it was; the stamps tell lost samples apart).
    stamps = rig.sample_stamps(t0)
    gaps = np.diff(stamps)
    worst = int(np.argmax(gaps))
    assert gaps[worst] < 0.1, (
        f'a gap of {1e3 * gaps[worst]:.0f} ms in joint_states, {stamps[worst] - stamps[0]:.2f} '
        f's into the faults; emulator {rig.status()}')
    for f in FINGERS:
        rows = rig.angles(f, t0)
        assert np.all(np.abs(np.degrees(rows[:, 1]) - 45.0) < 3.0), f
    after = rig.driver_counters(t1 + 0.1)
    assert _counter(after, 'discarded_bytes') - _counter(before, 'discarded_bytes') >= 5000
    # The flood repeated every frame 10 times for 1.5 s: the copies are dropped, not published.
    assert _counter(after, 'duplicate_frames') - _counter(before, 'duplicate_frames') >= 1000
    rate = len(times) / (times[-1] - times[0])
    assert rate < 130.0, f'joint_states at {rate:.0f} Hz: duplicates were published'
    assert rig.stack.alive() == list(rig.stack.procs), 'a process died'


def _assert_stops_then_resumes(rig, fault: str, outage: float) -> None:
    rig.send(math.radians(60.0))
    time.sleep(1.5)
    rig.send(math.radians(30.0))  # moving: the commands are non-zero
    time.sleep(0.3)
    assert any(any(abs(v) > 0.5 for v in s) for _, s in rig.device_speeds(time.monotonic() - 0.2))
    t0 = time.monotonic()
    rig.fault(fault)
    time.sleep(0.25)
    late = [s for t, s in rig.device_speeds(t0 + 0.25)]
    time.sleep(outage - 0.25 + 0.05)
    # Publishing stopped during the outage.
    during = [t for t in rig.joint_times(t0 + 0.15) if t < t0 + outage - 0.05]
    assert not during, f'{len(during)} joint_states published during the outage'
    late += [s for t, s in rig.device_speeds(t0 + 0.25) if t < t0 + outage]
    assert all(v == 0.0 for s in late for v in s), 'non-zero pump frames 250 ms into the outage'
    back = t0 + outage
    rig.probe.wait_for(lambda: any(t > back for t in rig.joint_times(back)), 3.0,
                       'joint_states to resume')
    first = min(rig.joint_times(back))
    assert first - back < 1.0, f'publishing resumed {first - back:.2f} s after the device'
    rig.send(math.radians(70.0))
    rig.probe.wait_for(
        lambda: any(any(v != 0.0 for v in s) for _, s in rig.device_speeds(back)), 3.0,
        'control to resume')


def test_two_seconds_of_silence_stop_the_pumps_and_recover(rig):
    _assert_stops_then_resumes(rig, 'silent 2', 2.0)


def test_closing_and_reopening_the_port_stops_the_pumps_and_recovers(rig):
    before = rig.driver_counters(time.monotonic())
    _assert_stops_then_resumes(rig, 'close 1.0', 1.0)
    after = rig.driver_counters(time.monotonic() + 0.1)
    assert _counter(after, 'reconnects') == _counter(before, 'reconnects') + 1


def _driver_status(rig, since: float, timeout: float = 5.0, until=None):
    """The driver's latest diagnostic status published after ``since`` (one satisfying until)."""
    deadline = time.monotonic() + timeout
    while True:
        with rig.probe.lock:
            found = [s for t, a in rig.diagnostics if t >= since for s in a.status
                     if s.name == 'sensor_driver: serial link']
        if found and (until is None or until(found[-1])):
            return found[-1]
        assert time.monotonic() < deadline, [(s.level, s.message) for s in found[-3:]]
        time.sleep(0.05)


def _values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def test_an_open_pressure_wire_is_a_sensor_fault_and_its_finger_goes_quiet(rig):
    rig.fault('pressure_stuck 0 0')     # left: 0 V, below the sensor's 0.5 V floor
    t0 = time.monotonic()
    status = _driver_status(rig, t0, until=lambda s: 'open wire' in s.message)
    assert status.level == DiagnosticStatus.ERROR
    assert 'open wire' in _values(status)['left_sensor_fault']
    assert 'pressure_sensor' in _values(status)['device_last_error'].lower()
    rig.probe.wait_for(lambda: rig.controller_states['left'][-1][1] == 'STALE', 3.0,
                       'the left controller to go stale')
    t1 = time.monotonic()
    time.sleep(0.5)
    with rig.probe.lock:
        recent = [j for t, j in rig.joints if t >= t1]
    assert recent and all('left_finger_joint' not in j and 'right_finger_joint' in j
                          for j in recent)
    assert rig.controller_states['right'][-1][1] == 'RUNNING'
    rig.fault('pressure_stuck 0 -1')
    t2 = time.monotonic()
    rig.probe.wait_for(lambda: rig.controller_states['left'][-1][1] == 'RUNNING', 5.0,
                       'the left controller to run again')
    status = _driver_status(rig, t2 + 1.0, until=lambda s: s.level == DiagnosticStatus.OK)
    assert _values(status)['left_sensor_fault'] == ''
    assert 'not publishing its data' in rig.stack.log('driver')


def test_hello_is_repeated_until_the_device_answers(rig):
    rig.fault('deaf_hellos 2')          # a Mega's bootloader after the port opens
    rig.fault('close 0.3')
    t0 = time.monotonic()
    status = _driver_status(
        rig, t0 + 0.5, timeout=10.0, until=lambda s: _values(s)['link'] == 'streaming' and
        _values(s)['device_version'] != 'unknown')
    assert int(_values(status)['hellos_sent']) >= 3
    assert 'no VERSION after 2 HELLO(s)' in rig.stack.log('driver')
    rig.probe.wait_running(rig.controller_states)


def test_an_incompatible_device_is_refused_with_a_reason(rig):
    rig.fault('claim_version 2 3')      # a three-finger device
    rig.fault('close 0.3')
    t0 = time.monotonic()
    status = _driver_status(rig, t0 + 0.4, timeout=10.0,
                            until=lambda s: _values(s)['link'] == 'incompatible')
    assert status.level == DiagnosticStatus.ERROR
    assert 'device has 3 fingers, 2 configured' in status.message
    t1 = time.monotonic()
    time.sleep(0.5)
    assert rig.joint_times(t1) == []
    # A device that is not accepted is never told to move a pump.
    told = rig.device_speeds(t0 + 0.4)
    assert told and all(v == 0.0 for _, speeds in told for v in speeds), told[:5]
    rig.fault('claim_version 2 2')
    rig.fault('close 0.3')
    _driver_status(rig, time.monotonic() + 0.4, timeout=10.0,
                   until=lambda s: _values(s)['link'] == 'streaming')
    rig.probe.wait_running(rig.controller_states)
    assert 'refusing to stream: device has 3 fingers' in rig.stack.log('driver')


def test_samples_buffered_while_the_driver_stalled_are_dropped(rig):
    import signal
    before = _values(_driver_status(rig, time.monotonic()))
    driver = rig.stack.procs['driver']
    driver.send_signal(signal.SIGSTOP)
    time.sleep(0.5)
    driver.send_signal(signal.SIGCONT)
    t_resume = time.monotonic()
    time.sleep(1.5)
    after = _values(_driver_status(rig, time.monotonic()))
    # 0.5 s of samples were buffered: all but the last link timeout's (0.1 s) are dropped.
    dropped = int(after['stale_dropped']) - int(before['stale_dropped'])
    assert 30 <= dropped <= 50, (before['stale_dropped'], after['stale_dropped'])
    # So the first 50 ms after it brings at most the last 0.1 s of the buffer (11 samples at
    # 100 Hz, both ends in) and the 50 ms sampled meanwhile (6): 17.  (The bound was 15
    # while the probe's 5-deep reader itself dropped some of the burst.)
    burst = [t for t in rig.joint_times(t_resume) if t < t_resume + 0.05]
    assert len(burst) <= 17, len(burst)
    rig.probe.wait_running(rig.controller_states)


def test_stopped_controllers_zero_the_pumps_even_if_the_device_ignores_its_watchdog(rig):
    rig.fault('ignore_watchdog 1')
    rig.send(math.radians(20.0))
    time.sleep(0.3)
    t0 = time.monotonic()
    for f in FINGERS:
        rig.stack.kill(f'controller_{f}')
    time.sleep(0.6)
    late = [s for t, s in rig.device_speeds(t0 + 0.25)]
    assert late, 'the driver stopped sending PUMP frames'
    assert all(v == 0.0 for s in late for v in s)
    assert rig.stack.procs['driver'].poll() is None


def test_a_device_that_resets_on_the_open_port_streams_again_within_half_a_second(rig):
    # A brown-out, a watchdog reset or a DTR toggle: sequence from 1, clock from 0.
    before = _values(_driver_status(rig, time.monotonic()))
    rig.send(math.radians(20.0))
    time.sleep(0.5)
    t_reset = time.monotonic()
    rig.fault('reset')
    rig.probe.wait_for(lambda: rig.joint_times(t_reset + 0.05), 5.0,
                       'joint_states after the device reset')
    resumed = rig.joint_times(t_reset + 0.05)[0] - t_reset
    assert resumed < 0.5, resumed
    after = _values(_driver_status(rig, time.monotonic() + 0.5,
                                   until=lambda s: _values(s)['link'] == 'streaming'))
    assert int(after['device_restarts']) == int(before['device_restarts']) + 1
    # Nothing dropped as stale: the clock was aligned afresh, not judged by the old one.
    assert int(after['stale_dropped']) - int(before['stale_dropped']) < 5
    assert 'the device restarted' in rig.stack.log('driver')
    rig.probe.wait_running(rig.controller_states)


def test_a_device_clock_slower_than_the_host_is_followed_without_dropping(rig):
    # A resonator far off (or a simulated device behind real time): 10 % slow.
    before = _values(_driver_status(rig, time.monotonic()))
    rig.fault('clock_rate 0.9')
    t0 = time.monotonic()
    time.sleep(4.0)
    status = _driver_status(rig, time.monotonic())
    rig.fault('clock_rate 1.0')
    after = _values(status)
    assert after['link'] == 'streaming' and status.level == DiagnosticStatus.OK, after
    assert int(after['stale_dropped']) - int(before['stale_dropped']) < 5
    assert len(rig.joint_times(t0 + 1.0)) > 250     # 100 Hz kept: about 300 in 3 s
