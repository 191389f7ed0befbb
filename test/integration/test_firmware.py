# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The real firmware, run by ``firmware_bench`` in simavr, and the device emulator, over ptys.

One list of protocol cases runs against both devices (the firmware ELF a Mega would be
flashed with, and ``device_emulator``'s Python model of it): each case writes bytes at the
device's parser and checks the counters its STATUS frame reports and the ERROR frames it
sends.  Then, against the firmware alone: the command watchdog in simulated time, the
pressure interlock under a host commanding full speed, a 90 deg step through sensor_driver
and the controllers, and a whole grasp, hold, lift and release through bringup --hardware
(those two in test_firmware_stack.py, which starts its stacks after this module's are gone).
"""

import json
import os
from pathlib import Path
import subprocess
import time
from typing import Dict, List, Optional

import numpy as np
import pytest
from spa_gripper.core.hardware.calibration import FlexCalibration, PressureCalibration
from spa_gripper.core.hardware.link import HostLink
from spa_gripper.core.hardware.protocol import (
    decode_error, decode_sensor, encode_frame, ErrorCode, FrameDecoder, FrameType, START,
    StatusFlag)

from .harness import next_domain_id, Stack

REPO = Path(__file__).resolve().parents[2]
FIRMWARE = Path(os.environ.get('SPA_GRIPPER_FIRMWARE_DIR', REPO / 'build' / 'firmware'))
NS = '/spa_gripper'


def _firmware_missing() -> Optional[str]:
    marker = FIRMWARE / 'UNAVAILABLE'
    if marker.is_file():
        return 'firmware not built: ' + marker.read_text().strip()
    for name in ('spa_gripper.elf', 'firmware_bench_sim'):
        if not (FIRMWARE / name).is_file():
            return f'firmware not built: no {FIRMWARE / name} (run scripts/setup.sh)'
    return None


needs_firmware = pytest.mark.skipif(_firmware_missing() is not None,
                                    reason=_firmware_missing() or '')


class Device:
    """A device process behind a pty link, and a raw host on that link (pyserial)."""

    def __init__(self, kind: str, tmp_path: Path, *args: str) -> None:
        import serial
        self.kind = kind
        self.stack = Stack(next_domain_id(), tmp_path)
        self.link = tmp_path / 'tty'
        executable = 'firmware_bench' if kind == 'firmware' else 'device_emulator'
        self.proc = self.stack.start_plain(kind, executable, '--link', str(self.link), *args,
                                           stdin=subprocess.PIPE)
        deadline = time.monotonic() + 30
        while not self.link.is_symlink():
            assert time.monotonic() < deadline and self.proc.poll() is None, \
                self.stack.log(kind)
            time.sleep(0.05)
        self.port = serial.Serial(str(self.link), 115200, timeout=0)
        self.host = HostLink([FlexCalibration()] * 2, [PressureCalibration()] * 2, 100.0)
        self.frames: List = []       # (host time, Frame) of everything the device sent
        self.decoder = FrameDecoder()

    def pump(self, duration: float) -> None:
        """Read what the device sends for ``duration`` s."""
        end = time.monotonic() + duration
        while True:
            data = self.port.read(4096)
            now = time.monotonic()
            for frame in self.decoder.feed(data):
                self.frames.append((now, frame))
            self.host.receive(data, now)   # the raw host hears the device too
            if now >= end:
                return
            time.sleep(0.002)

    def write(self, data: bytes) -> None:
        self.port.write(data)
        self.port.flush()

    def status(self) -> Dict[str, int]:
        """HELLO, and the counters of the STATUS frame that answers it."""
        since = len(self.frames)
        self.write(self.host.hello_frame(time.monotonic()))
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            self.pump(0.05)
            for _, frame in self.frames[since:]:
                if frame.frame_type == FrameType.STATUS:
                    from spa_gripper.core.hardware.protocol import decode_status
                    return vars(decode_status(frame.payload))
        raise AssertionError(f'{self.kind}: no STATUS after HELLO')

    def accepted_host(self) -> HostLink:
        """Return the raw host once the device answered HELLO (it drives only what it accepted)."""
        self.status()
        assert self.host.compatible, self.host.version_problem or 'no VERSION'
        return self.host

    def errors(self, since: int) -> List[int]:
        return [decode_error(f.payload).code for _, f in self.frames[since:]
                if f.frame_type == FrameType.ERROR]

    def sensors(self, since: float = 0.0) -> list:
        """(host time, SensorSample) of every SENSOR frame read after ``since``."""
        return [(t, decode_sensor(f.payload)) for t, f in self.frames
                if t >= since and f.frame_type == FrameType.SENSOR]

    def command(self, line: str) -> str:
        marker = len(self.stack.log(self.kind).splitlines())
        self.proc.stdin.write((line + '\n').encode())
        self.proc.stdin.flush()
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            lines = self.stack.log(self.kind).splitlines()[marker:]
            replies = [ln for ln in lines if ln.startswith('{') or ln in ('ok',) or
                       ln.startswith('error')]
            if replies:
                return replies[-1]
            time.sleep(0.05)
        raise AssertionError(f'{self.kind}: no reply to {line!r}')

    def close(self) -> None:
        self.port.close()
        self.stack.stop()


def _heartbeat(sequence: int = 1) -> bytes:
    return encode_frame(FrameType.HEARTBEAT, sequence)


def _bad_crc() -> bytes:
    good = _heartbeat(2)
    return good[:-1] + bytes([good[-1] ^ 0x5A])


def _wrong_version() -> bytes:
    import binascii
    import struct
    body = struct.pack('<BBHB', 1, FrameType.HEARTBEAT, 3, 0)
    return START + body + struct.pack('<H', binascii.crc_hqx(body, 0xFFFF))


PROTOCOL_CASES = [
    # name, bytes written at the parser, counter deltas, ERROR codes sent back
    ('garbage', bytes((i * 37 + 11) % 256 for i in range(300) if (i * 37 + 11) % 256 != 0xA5),
     {}, []),
    ('bad CRC', _bad_crc(), {'bad_crc': 1}, []),
    ('oversize length', START + b'\x02\x21\x04\x00\x50' + b'\x00' * 12, {'bad_length': 1}, []),
    ('wrong version', _wrong_version(), {'bad_version': 1}, []),
    ('truncated, then a valid frame', encode_frame(FrameType.PUMP, 5, b'\x00' * 4)[:8] +
     _heartbeat(6), {'bad_crc': 1}, []),
    ('wrong payload length', encode_frame(FrameType.PUMP, 7, b'\x00' * 6), {'bad_payload': 1},
     [ErrorCode.BAD_PAYLOAD]),
    ('unknown type', encode_frame(0x42, 8), {'unknown_type': 1}, [ErrorCode.UNKNOWN_TYPE]),
    ('a flood of 300 frames', b''.join(_heartbeat(100 + k) for k in range(300)), {}, []),
]
COUNTERS = ('bad_crc', 'bad_length', 'bad_version', 'bad_payload', 'unknown_type',
            'rx_overruns', 'watchdog_trips', 'interlock_trips')


@pytest.fixture(scope='module',
                params=['emulator', pytest.param('firmware', marks=needs_firmware)])
def device(request, tmp_path_factory):
    d = Device(request.param, tmp_path_factory.mktemp(request.param))
    yield d
    d.close()


@pytest.mark.parametrize('name,data,deltas,errors', PROTOCOL_CASES,
                         ids=[c[0] for c in PROTOCOL_CASES])
def test_protocol_cases_on_both_devices(device, name, data, deltas, errors):
    before = device.status()
    since = len(device.frames)
    device.write(data)
    device.pump(0.4 + len(data) / 11520.0)
    after = device.status()
    assert {k: after[k] - before[k] for k in COUNTERS} == \
        {k: deltas.get(k, 0) for k in COUNTERS}, (device.kind, name)
    assert device.errors(since) == errors, (device.kind, name)
    # Still alive and streaming.
    t = time.monotonic()
    device.pump(0.1)
    assert len(device.sensors(t)) >= 5, (device.kind, name)


@pytest.fixture(scope='module')
def firmware(tmp_path_factory):
    missing = _firmware_missing()
    if missing:
        pytest.skip(missing)
    d = Device('firmware', tmp_path_factory.mktemp('fw'))
    yield d
    d.close()


@needs_firmware
def test_host_silence_stops_the_motors_within_200_ms_of_device_time(firmware):
    link = firmware.accepted_host()
    for _ in range(30):
        link.set_command(0, 20.0, time.monotonic())
        firmware.write(link.pump_frame(time.monotonic()))
        firmware.pump(0.01)
    t_silent = time.monotonic()
    last = [s for t, s in firmware.sensors() if t <= t_silent][-1]
    assert not last.status & StatusFlag.WATCHDOG
    since = len(firmware.frames)
    firmware.pump(0.6)
    tripped = [s for t, s in firmware.sensors(t_silent) if s.status & StatusFlag.WATCHDOG]
    assert tripped, 'the watchdog never tripped'
    # Device time from the last sample before silence to the first with the pumps stopped:
    # the watchdog window (200 ms) plus at most a sample period and the line's delay.
    gap = (tripped[0].device_time_us - last.device_time_us) * 1e-6
    assert 0.15 <= gap <= 0.25, gap
    assert ErrorCode.WATCHDOG in firmware.errors(since)
    assert json.loads(firmware.command('status'))['duty'] == [0, 0]


@needs_firmware
def test_the_interlock_holds_the_safe_pressure_under_full_speed(firmware):
    safe = 90e3   # design1
    link = firmware.accepted_host()
    before = firmware.status()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 3.0:
        for i in range(2):
            link.set_command(i, 100.0, time.monotonic())
        firmware.write(link.pump_frame(time.monotonic()))
        firmware.pump(0.01)
    samples = firmware.sensors(t0)
    pressures = np.array([[PressureCalibration().gauge(c) for c in s.pressure_raw]
                          for _, s in samples])
    after = firmware.status()
    assert after['interlock_trips'] - before['interlock_trips'] >= 2   # both fingers
    assert any(s.status & StatusFlag.INTERLOCK for _, s in samples)
    # Held at the safe pressure, the trip point lowered ahead of the motor's lag: never above
    # it by more than one sensor count (674 Pa; 99.4 % of safe measured, 104.6 % without).
    count = PressureCalibration().full_scale / (0.8 * 1023)
    assert pressures.max() <= safe + count, pressures.max()
    late = pressures[-50:]
    assert np.all(late >= 0.93 * safe), late.min()
    # Retracting is always allowed: the pressure falls.
    for _ in range(100):
        for i in range(2):
            link.set_command(i, -100.0, time.monotonic())
        firmware.write(link.pump_frame(time.monotonic()))
        firmware.pump(0.01)
    last = firmware.sensors()[-1][1]
    assert all(PressureCalibration().gauge(c) < 0.5 * safe for c in last.pressure_raw)
