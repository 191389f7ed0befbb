#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The firmware-in-the-loop bench: its cost, its speed and the firmware's timing, measured.

Starts ``firmware_bench`` (the firmware ELF in simavr, in lockstep with the core plant) and a
raw host on its pty (the project's HostLink over pyserial: HELLO, then PUMP frames at 100 Hz
whose speeds step every 100 ms), and reports over ``--seconds``:

- the bench's CPU (its Python process and the simulator, % of one core) in real time, and
  its real-time factor unthrottled (``--fast``: simulated s per wall s);
- the SENSOR frame period from the device's own time stamps (simulated time) and as the host
  receives them over the pty (wall time): p50 / p99 / max;
- command-to-PWM latency in simulated time: from the last byte of a PUMP frame into the UART
  to the change of the motor outputs (the simulator times it, cycle-accurate);
- the firmware's worst main-loop pass and its free RAM, measured by the firmware itself.

Usage: python benchmarks/firmware_bench.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import List, Tuple

import numpy as np
from procstat import cpu_seconds
import serial
from spa_gripper.core.hardware.calibration import FlexCalibration, PressureCalibration
from spa_gripper.core.hardware.link import HostLink

REPO = Path(__file__).resolve().parents[1]


def children(pid: int) -> List[int]:
    """The direct children of ``pid`` (the simulator under firmware_bench)."""
    found = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def start(link: Path, fast: bool) -> subprocess.Popen:
    proc = subprocess.Popen(['firmware_bench', '--link', str(link),
                             *(['--fast'] if fast else [])],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    if proc.stdout.readline().strip() != str(link):
        raise RuntimeError('firmware_bench did not come up: run scripts/setup.sh')
    return proc


def status(proc: subprocess.Popen) -> dict:
    proc.stdin.write('status\n')
    proc.stdin.flush()
    return json.loads(proc.stdout.readline())


def stop(proc: subprocess.Popen) -> None:
    proc.stdin.write('quit\n')
    proc.stdin.flush()
    proc.wait(timeout=10)


def drive(link: Path, seconds: float) -> Tuple[List[Tuple[float, int]], HostLink]:
    """Be the host for ``seconds``: (receive time, device time us) of each SENSOR frame."""
    host = HostLink([FlexCalibration()] * 2, [PressureCalibration()] * 2, 100.0)
    port = serial.Serial(str(link), 115200, timeout=0)
    frames: List[Tuple[float, int]] = []
    t0 = time.monotonic()
    port.write(host.hello_frame(t0))
    next_send = t0
    step = 0
    while time.monotonic() - t0 < seconds:
        now = time.monotonic()
        data = port.read(4096)
        for reading in host.receive(data, now):
            frames.append((now, reading.device_time_us))
        if now >= next_send:
            # Speeds step every 100 ms between 5 and 15 rad/s, away from the interlock.
            speed = 5.0 if (step // 10) % 2 == 0 else 15.0
            for i in range(2):
                host.set_command(i, speed if (step // 200) % 2 == 0 else -speed, now)
            port.write(host.pump_frame(now))
            step += 1
            next_send += 0.01
        time.sleep(0.001)
    port.close()
    return frames, host


def describe(values: np.ndarray) -> str:
    return (f'{np.percentile(values, 50):.2f} / {np.percentile(values, 99):.2f} / '
            f'{values.max():.2f}')


def main() -> int:
    """Run the bench in real time and unthrottled; print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix='fw_bench_'))
    link = folder / 'tty'
    sys.stderr.write(f'real time, {args.seconds:g} s with a host at 100 Hz ...\n')
    proc = start(link, fast=False)
    pids = [proc.pid] + children(proc.pid)
    cpu0, wall0 = sum(cpu_seconds(p) for p in pids), time.monotonic()
    frames, host = drive(link, args.seconds)
    cpu = 100.0 * (sum(cpu_seconds(p) for p in pids) - cpu0) / (time.monotonic() - wall0)
    real = status(proc)
    stop(proc)
    sys.stderr.write(f'unthrottled, {args.seconds / 2:g} s ...\n')
    fast = start(folder / 'tty_fast', fast=True)
    first = status(fast)
    t0 = time.monotonic()
    time.sleep(args.seconds / 2)
    last = status(fast)
    rtf = (last['sim_time_s'] - first['sim_time_s']) / (time.monotonic() - t0)
    stop(fast)

    device = np.diff(np.array([d for _, d in frames], dtype=np.int64)) * 1e-3
    received = np.diff(np.array([t for t, _ in frames])) * 1e3
    latency = np.array(real['command_to_output_us'], dtype=float) * 1e-3
    counters = host.decoder_counters()
    print(f'firmware-in-the-loop bench, {args.seconds:g} s in real time '
          f'(firmware {host.version})')
    print()
    print('| figure | value |')
    print('|---|---|')
    print(f'| bench CPU in real time (Python plant + simavr) | {cpu:.1f} % of one core |')
    print(f'| real-time factor unthrottled | {rtf:.2f} |')
    print(f'| SENSOR period, device time, p50 / p99 / max | {describe(device)} ms |')
    print(f'| SENSOR period, host receive time, p50 / p99 / max | {describe(received)} ms |')
    print(f'| command to PWM, simulated, p50 / p99 / max (n={latency.size}) | '
          f'{describe(latency)} ms |')
    print(f'| firmware worst main-loop pass | {real["worst_loop_us"]} us |')
    print(f'| firmware free RAM (lowest seen) | {real["free_ram_bytes"]} of 8192 bytes |')
    print(f'| SENSOR frames / lost / CRC errors | {counters.sensor_frames} / '
          f'{counters.lost_frames} / {counters.crc_errors} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
