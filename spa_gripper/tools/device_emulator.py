# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``device_emulator``: a fake Arduino Mega on a pseudo-terminal, backed by the simulated plant.

It opens a pty pair, links ``--link`` (default ``/tmp/spa_gripper_tty``) to the
device side and prints that path, then speaks protocol v2 (docs/protocol.md)
at ``--rate`` Hz with the same core plant as ``sim_plant``.  Faults are
switched by lines on standard input:

    drop P            drop each SENSOR frame with probability P (0 stops it)
    corrupt N         flip a payload/CRC byte in each of the next N SENSOR frames (bad CRC)
    garbage N         write N random bytes now
    partial           write the first half of a frame, never the rest
    flood K S         for S seconds, write K copies of every SENSOR frame
    silent S          send nothing for S seconds
    close S           close the port, reopen a new pty (same link path) after S s
    ignore_watchdog 0|1   a broken firmware that never stops the pumps
    pressure_stuck I C    finger index I's pressure ADC reads C counts (0: open wire; -1 clears)
    deaf_hellos N     ignore the next N HELLO frames (a Mega's bootloader after the port opens)
    claim_version P F     answer HELLO with protocol P and F fingers (an incompatible device)
    reset             restart the device on the open port (a brown-out, a watchdog reset, a
                      DTR toggle): sequence from 1, clock from 0, pumps stopped, counters cleared
    clock_rate R      the device clock runs R times as fast as the host's (0.995: 0.5 % slow)
    status            print the counters as one JSON line

Every PUMP frame received is logged to ``--events`` (if given) as a JSON line
with the host time, so tests can see what the device was told.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import random
import select
import signal
import sys
import time
import tty
from typing import List, Optional, TextIO

from spa_gripper.core.errors import SpaGripperError
from spa_gripper.core.hardware.protocol import FrameType, HEADER_SIZE
from spa_gripper.core.model.presets import load_design, load_pump
from spa_gripper.core.sim.firmware import DeviceModel
from spa_gripper.core.sim.plant import GripperPlant, SensorModel


class Emulator:
    """The pty, the fault switches and the device model."""

    def __init__(self, device: DeviceModel, link: Path, rate: float, seed: int,
                 events: Optional[TextIO]) -> None:
        self.device = device
        self.link = link
        self.period = 1.0 / rate
        self.rng = random.Random(seed)
        self.events = events
        self.master: Optional[int] = None
        self.slave: Optional[int] = None
        self.drop = 0.0
        self.corrupt = 0
        self.flood_copies = 1
        self.flood_until = 0.0
        self.silent_until = 0.0
        self.reopen_at: Optional[float] = None
        self.injected = {'dropped': 0, 'corrupted': 0, 'garbage_bytes': 0, 'partial': 0,
                         'flooded': 0, 'closes': 0}
        self.unwritten_bytes = 0   # what a full buffer refused (the host read too slowly)

    # -- the port ------------------------------------------------------------------------
    def open_port(self) -> None:
        """Open a new pty pair in raw mode and point the link at its device side."""
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        tty.setraw(self.master)
        os.set_blocking(self.master, False)
        name = os.ttyname(self.slave)
        tmp = self.link.with_name(self.link.name + '.new')
        if tmp.is_symlink() or tmp.exists():
            tmp.unlink()
        tmp.symlink_to(name)
        os.replace(tmp, self.link)
        self.device.decoder = type(self.device.decoder)()

    def close_port(self) -> None:
        """Close both ends: the host sees the device vanish."""
        for fd in (self.master, self.slave):
            if fd is not None:
                os.close(fd)
        self.master = self.slave = None
        if self.link.is_symlink():
            self.link.unlink()

    def write(self, data: bytes) -> None:
        """Write to the host, dropping what does not fit (a full USB buffer)."""
        if self.master is None:
            return
        try:
            written = os.write(self.master, data)
        except (BlockingIOError, OSError):
            written = 0
        self.unwritten_bytes += len(data) - written

    # -- faults --------------------------------------------------------------------------
    def command(self, line: str, now: float) -> Optional[str]:
        """Apply one fault-switch line; return a reply line or None."""
        words = line.split()
        if not words:
            return None
        verb, args = words[0], words[1:]
        try:
            if verb == 'drop':
                self.drop = float(args[0])
            elif verb == 'corrupt':
                self.corrupt += int(args[0])
            elif verb == 'garbage':
                n = int(args[0])
                self.write(bytes(self.rng.randrange(256) for _ in range(n)))
                self.injected['garbage_bytes'] += n
            elif verb == 'partial':
                frame = self.device.sample(now, 0.0)[-1]
                self.write(frame[:len(frame) // 2])
                self.injected['partial'] += 1
            elif verb == 'flood':
                self.flood_copies = int(args[0])
                self.flood_until = now + float(args[1])
            elif verb == 'silent':
                self.silent_until = now + float(args[0])
            elif verb == 'close':
                self.close_port()
                self.injected['closes'] += 1
                self.reopen_at = now + float(args[0])
            elif verb == 'ignore_watchdog':
                self.device.ignore_watchdog = bool(int(args[0]))
            elif verb == 'pressure_stuck':
                finger, counts = int(args[0]), int(args[1])
                if not 0 <= finger < self.device.fingers or not -1 <= counts <= 1023:
                    raise ValueError('finger index or counts out of range')
                if counts < 0:
                    self.device.stuck_pressure.pop(finger, None)
                else:
                    self.device.stuck_pressure[finger] = counts
            elif verb == 'deaf_hellos':
                self.device.deaf_hellos = int(args[0])
            elif verb == 'claim_version':
                self.device.claimed_version = (int(args[0]), int(args[1]))
            elif verb == 'reset':
                self.device.reset(now)
                self.injected['resets'] = self.injected.get('resets', 0) + 1
            elif verb == 'clock_rate':
                rate = float(args[0])
                if not 0.5 <= rate <= 2.0:
                    raise ValueError('clock rate outside 0.5..2')
                # The device clock continues from where it is, at the new rate.
                device_now = (now - self.device.clock_origin) * self.device.clock_rate
                self.device.clock_rate = rate
                self.device.clock_origin = now - device_now / rate
            elif verb == 'status':
                return json.dumps({'device': vars(self.device.counters),
                                   'status': vars(self.device.status()),
                                   'injected': self.injected,
                                   'unwritten_bytes': self.unwritten_bytes,
                                   'speeds': self.device.applied_speeds(now),
                                   'link': str(self.link)})
            else:
                return f'error: unknown command {verb!r}'
        except (IndexError, ValueError) as err:
            return f'error: {line.strip()!r}: {err}'
        return 'ok'

    # -- the loop ------------------------------------------------------------------------
    def step(self, now: float) -> None:
        """Emit one sample period's worth of output."""
        frames = self.device.sample(now, self.period)
        if self.master is None or now < self.silent_until:
            return
        for frame in frames:
            if frame[3] == FrameType.SENSOR:
                self._send_sensor(frame, now)
            else:
                self.write(frame)

    def _send_sensor(self, frame: bytes, now: float) -> None:
        """Write one SENSOR frame through the line faults that are switched on."""
        if self.drop and self.rng.random() < self.drop:
            self.injected['dropped'] += 1
            return
        if self.corrupt:
            self.corrupt -= 1
            self.injected['corrupted'] += 1
            bad = bytearray(frame)
            # Payload or CRC only: the header stays valid, so it is exactly one CRC error.
            bad[self.rng.randrange(HEADER_SIZE, len(bad))] ^= 0xFF
            frame = bytes(bad)
        copies = self.flood_copies if now < self.flood_until else 1
        if copies > 1:
            self.injected['flooded'] += copies - 1
        self.write(frame * copies)

    def read_host(self, now: float) -> None:
        """Take whatever the host sent and answer it."""
        if self.master is None:
            return
        try:
            data = os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return
        pumps_before = self.device.counters.pump_frames
        for reply in self.device.receive(data, now):
            self.write(reply)
        if self.events is not None and self.device.counters.pump_frames != pumps_before:
            self.events.write(json.dumps({'t': time.monotonic(),
                                          'speeds': self.device.speeds}) + '\n')
            self.events.flush()

    def run(self) -> None:
        """Serve until standard input closes or the process is interrupted."""
        self.open_port()
        print(self.link, flush=True)
        next_sample = time.monotonic()
        stdin_open = True
        pending = b''
        while True:
            now = time.monotonic()
            if self.reopen_at is not None and now >= self.reopen_at:
                self.reopen_at = None
                self.open_port()
            fds: List[int] = [self.master] if self.master is not None else []
            if stdin_open:
                fds.append(sys.stdin.fileno())
            timeout = max(0.0, next_sample - now)
            ready, _, _ = select.select(fds, [], [], timeout)
            now = time.monotonic()
            if self.master is not None and self.master in ready:
                self.read_host(now)
            if stdin_open and sys.stdin.fileno() in ready:
                # os.read, not readline: a buffered reader would hide queued lines from select.
                chunk = os.read(sys.stdin.fileno(), 4096)
                if not chunk:
                    stdin_open = False
                pending += chunk
                while b'\n' in pending:
                    line, pending = pending.split(b'\n', 1)
                    reply = self.command(line.decode(errors='replace'), now)
                    if reply is not None:
                        print(reply, flush=True)
            if now >= next_sample:
                self.step(now)
                next_sample += self.period
                if next_sample < now - 0.1:
                    next_sample = now  # a stalled process must not burst


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``device_emulator``."""
    parser = argparse.ArgumentParser(
        prog='device_emulator', description=__doc__.strip().splitlines()[0],
        epilog=__doc__[__doc__.index('drop P') - 4:__doc__.index('Every PUMP')],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--design', default='design1', help='design preset of the fingers')
    parser.add_argument('--seed', type=int, default=0, help='seed of the fingers and noise')
    parser.add_argument('--rate', type=float, default=100.0, help='SENSOR frame rate, Hz')
    parser.add_argument('--watchdog', type=float, default=0.2, help='device watchdog, s')
    parser.add_argument('--link', type=Path, default=Path('/tmp/spa_gripper_tty'),
                        help='symlink that points at the current device side of the pty')
    parser.add_argument('--events', type=Path, default=None,
                        help='JSON-lines log of every PUMP frame received')
    args = parser.parse_args(argv)
    if not 1.0 <= args.rate <= 1000.0:
        parser.error('--rate must lie in [1, 1000] Hz')
    try:
        design = load_design(args.design)
        pump = load_pump()
    except SpaGripperError as err:
        parser.error(str(err))
    plant = GripperPlant(design, pump, ('left', 'right'), seed=args.seed,
                         sensor_model=SensorModel(sample_period=1.0 / args.rate))
    events = open(args.events, 'a') if args.events else None
    emulator = Emulator(DeviceModel(plant, args.watchdog), args.link, args.rate, args.seed,
                        events)

    def on_term(signum, frame) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    try:
        emulator.run()
    except KeyboardInterrupt:
        pass
    finally:
        emulator.close_port()
        if events is not None:
            events.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
