# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``firmware_bench``: the real firmware, instruction by instruction, against the core plant.

Runs ``build/firmware/spa_gripper.elf`` (the very binary a Mega would be flashed with) in
``firmware_bench_sim`` (libsimavr, ATmega2560 at 16 MHz) with UART0 on a pseudo-terminal
behind ``--link`` (default ``/tmp/spa_gripper_fw_tty``), and steps the project's core plant
(the same truth model, sensors and objects as ``sim_plant``, with no interlock of its own:
the firmware's is under test) in lockstep with it, one millisecond of simulated time at a
time (at nice -15 by default: the device's own CPU must not wait behind the host's work):
the firmware's motor outputs (PWM duty from OCRnA, direction pins) become motor speeds,
the plant's flex and pressure readings become the ADC's input millivolts.  Real time by
default (``--fast`` runs as fast as it can).  Then ``sensor_driver --ros-args -p
port:=LINK`` or ``bringup --hardware --port LINK`` runs the stack against it.

It prints the link path once the pty exists, and on standard input takes ``status``
(prints one JSON line: simulated time, real-time factor, bytes each way, worst loop time
and free RAM as the firmware measured them, the plant's pressures, the object's outcome),
``stuck I MV`` (finger I's pressure input reads MV millivolts; -1 clears: an open wire
reads 0), ``lift 0|1`` (the arm lifts the object, as sim_plant's ``sim/lift``), the line
faults of ``device_emulator`` that apply to a real UART: ``garbage N`` (N random bytes to the
host), ``silent S`` (the line drops the device's bytes for S s), ``close S`` (the port
vanishes and comes back on a new pty behind the same link after S s: a pulled cable), and
``quit``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import select
import signal
import struct
import subprocess
import sys
import time
from typing import Dict, List, Optional

from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.objects import GraspJudge, OBJECTS
from spa_gripper.core.sim.plant import GripperPlant, SensorModel

REPORT = struct.Struct('<IBBBBHHIIIH')
"""One simulated millisecond from the simulator: time, duty x2, forward x2, worst loop,
free RAM, bytes to and from the host, output changes, the last change's latency (us)."""

INPUTS = struct.Struct('<6H')
"""The ADC inputs of the next millisecond, mV (A0 flex left, A1 pressure left, A2, A3 right),
then a line fault for the simulator: op (0 none, 1 garbage, 2 silent, 3 close) and its argument
(bytes or ms)."""

LINE_FAULTS = {'garbage': (1, 1.0), 'silent': (2, 1000.0), 'close': (3, 1000.0)}
"""Standard-input verb -> (op, scale of its argument: bytes, or s to ms)."""

ADC_MAX = 1023
SUPPLY_MV = 5000.0


def firmware_dir() -> Path:
    """Where setup builds the ELF and the simulator (``$SPA_GRIPPER_ROOT/build/firmware``)."""
    root = os.environ.get('SPA_GRIPPER_FIRMWARE_DIR')
    if root:
        return Path(root)
    return Path(os.environ.get('SPA_GRIPPER_ROOT', Path.cwd())) / 'build' / 'firmware'


def symbol_address(elf: Path, name: str) -> int:
    """Return the data-space address of ``name`` in ``elf`` (avr-nm; SRAM is at 0x800000)."""
    out = subprocess.run(['avr-nm', '-C', str(elf)], capture_output=True, text=True, check=True)
    for line in out.stdout.splitlines():
        parts = line.split(maxsplit=2)
        if len(parts) == 3 and parts[2] == name:
            return int(parts[0], 16) - 0x800000
    raise ValueError(f'{elf}: no symbol {name}')


def millivolts(counts: int) -> int:
    """Return the input (mV) the AVR's ADC reads as ``counts`` (rounded up: it truncates)."""
    return min(int(math.ceil(counts * SUPPLY_MV / ADC_MAX)), int(SUPPLY_MV))


class Bench:
    """The simulator process and the plant it is in lockstep with."""

    def __init__(self, plant: GripperPlant, sim: List[str], max_speed: float,
                 judge: Optional[GraspJudge] = None) -> None:
        self.plant = plant
        self.judge = judge
        self.max_speed = max_speed
        self.proc = subprocess.Popen(sim, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self.stuck: Dict[int, int] = {}
        self.fault = (0, 0)    # the line fault to send with the next inputs
        self.report = (0,) * 11
        self.latencies: List[int] = []    # us, one per output change, the last 1000
        self.started = time.monotonic()
        self.duties = (0.0, 0.0)

    def step(self) -> bool:
        """Exchange one simulated millisecond; False when the simulator ended."""
        data = self.proc.stdout.read(REPORT.size)
        if len(data) < REPORT.size:
            return False
        changes_before = self.report[9]
        self.report = REPORT.unpack(data)
        if self.report[9] != changes_before and self.report[10] != 0xFFFF:
            self.latencies = (self.latencies + [self.report[10]])[-1000:]
        _, duty_l, duty_r, fwd_l, fwd_r = self.report[:5]
        for name, duty, forward in zip(self.plant.names, (duty_l, duty_r), (fwd_l, fwd_r)):
            speed = duty / 255.0 * self.max_speed
            self.plant.set_command(name, speed if forward else -speed)
        self.plant.advance(0.001)
        if self.judge is not None:
            self.judge.update(tuple(self.plant.contact_forces), self.plant.object_offset,
                              self.plant.lifting)
        inputs = []
        for i, m in enumerate(self.plant.measure()):
            inputs += [millivolts(m.flex_raw), self.stuck.get(i, millivolts(m.pressure_raw))]
        fault, self.fault = self.fault, (0, 0)
        try:
            self.proc.stdin.write(INPUTS.pack(*inputs, *fault))
            self.proc.stdin.flush()
        except BrokenPipeError:
            return False
        return True

    def status(self) -> dict:
        """Return what ``status`` prints."""
        t_us, duty_l, duty_r, fwd_l, fwd_r, worst, free_ram, to_host, from_host = \
            self.report[:9]
        wall = time.monotonic() - self.started
        return {'sim_time_s': t_us * 1e-6, 'real_time_factor': t_us * 1e-6 / wall if wall else 0,
                'duty': [duty_l, duty_r], 'forward': [fwd_l, fwd_r],
                'worst_loop_us': worst, 'free_ram_bytes': free_ram,
                'bytes_to_host': to_host, 'bytes_from_host': from_host,
                'pressures_pa': [m.pressure for m in self.plant.measure()],
                'object': self.judge.outcome() if self.judge is not None else '',
                'lifting': bool(self.plant.lifting),
                'output_changes': self.report[9], 'command_to_output_us': self.latencies}

    def command(self, line: str) -> Optional[str]:
        """Apply one standard-input line; return the reply."""
        words = line.split()
        if not words:
            return None
        try:
            if words[0] == 'status':
                return json.dumps(self.status())
            if words[0] in LINE_FAULTS:
                op, scale = LINE_FAULTS[words[0]]
                amount = int(round(float(words[1]) * scale))
                if not 0 <= amount <= 60000:
                    raise ValueError('out of range')
                self.fault = (op, amount)
                return 'ok'
            if words[0] == 'lift':
                if self.judge is None:
                    raise ValueError('no object in the simulation')
                self.plant.lifting = bool(int(words[1]))
                return 'ok'
            if words[0] == 'stuck':
                finger, mv = int(words[1]), int(words[2])
                if not 0 <= finger < len(self.plant.names) or not -1 <= mv <= 5000:
                    raise ValueError('finger index or millivolts out of range')
                if mv < 0:
                    self.stuck.pop(finger, None)
                else:
                    self.stuck[finger] = mv
                return 'ok'
            return f'error: unknown command {words[0]!r}'
        except (IndexError, ValueError) as err:
            return f'error: {line.strip()!r}: {err}'

    def close(self) -> int:
        """Stop the simulator; return its exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        for stream in (self.proc.stdin, self.proc.stdout):
            try:
                stream.close()
            except (BrokenPipeError, OSError):
                pass
        try:
            return self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``firmware_bench``."""
    parser = argparse.ArgumentParser(prog='firmware_bench',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--link', type=Path, default=Path('/tmp/spa_gripper_fw_tty'))
    parser.add_argument('--design', default='design1', choices=DESIGN_NAMES)
    parser.add_argument('--seed', type=int, default=0, help='seed of the simulated fingers')
    parser.add_argument('--object', default='', choices=[''] + sorted(OBJECTS))
    parser.add_argument('--object-offset', type=float, default=0.0)
    parser.add_argument('--elf', type=Path, default=None, help='firmware ELF (default: the '
                        'one setup built, build/firmware/spa_gripper.elf)')
    parser.add_argument('--fast', action='store_true', help='not throttled to real time')
    parser.add_argument('--nice', type=int, default=-15,
                        help="niceness of the simulated device (default -15, above bringup's "
                        '-10: a real Mega has a CPU of its own, so the device must not wait '
                        'behind the host stack; needs root or CAP_SYS_NICE, else it stays as '
                        'it is, with a note)')
    args = parser.parse_args(argv)
    if args.nice:
        try:
            # Before the simulator starts: it inherits the niceness.
            os.setpriority(os.PRIO_PROCESS, 0, args.nice)
        except PermissionError:
            print(f'firmware_bench: may not run at nice {args.nice} (needs root or '
                  'CAP_SYS_NICE): a busy host can hold the simulated device back, and its '
                  'clock then falls behind real time', file=sys.stderr)
    folder = firmware_dir()
    elf = args.elf or folder / 'spa_gripper.elf'
    sim = folder / 'firmware_bench_sim'
    for path, what in ((elf, 'the firmware ELF'), (sim, 'the simulator')):
        if not path.is_file():
            print(f'firmware_bench: {what} {path} is missing: run scripts/setup.sh (it builds '
                  'both when gcc-avr, arduino-core-avr and libsimavr-dev are installed)',
                  file=sys.stderr)
            return 2
    design, pump = load_design(args.design), load_pump()
    plant = GripperPlant(design, pump, seed=args.seed,
                         sensor_model=SensorModel(sample_period=0.001),
                         pressure_limit=math.inf)
    # The plant's own command watchdog would hide the firmware's (the outputs are set
    # every millisecond here anyway).
    plant.command_timeout = math.inf
    judge = None
    if args.object:
        plant.place_object(OBJECTS[args.object], args.object_offset)
        judge = GraspJudge(OBJECTS[args.object], start_offset=args.object_offset)
    worst = symbol_address(elf, 'Device::worst_loop_us')
    free_ram = symbol_address(elf, 'Device::free_ram_bytes')
    bench = Bench(plant, [str(sim), str(elf), str(args.link), str(worst), str(free_ram),
                          '0' if args.fast else '1'], pump.max_motor_speed, judge)
    stopping = {'flag': False}

    def on_signal(signum, frame) -> None:
        stopping['flag'] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    announced = False
    pending = b''
    stdin_open = True
    code = 0
    try:
        while not stopping['flag']:
            if not bench.step():
                print('firmware_bench: the simulator ended', file=sys.stderr)
                code = 1
                break
            if not announced and args.link.is_symlink():
                print(args.link, flush=True)
                announced = True
            if stdin_open and bench.report[0] % 10000 == 0:   # every 10 simulated ms
                ready, _, _ = select.select([sys.stdin.fileno()], [], [], 0.0)
                if ready:
                    chunk = os.read(sys.stdin.fileno(), 4096)
                    stdin_open = bool(chunk)
                    pending += chunk
                    while b'\n' in pending:
                        line, pending = pending.split(b'\n', 1)
                        if line.strip() == b'quit':
                            stopping['flag'] = True
                            break
                        reply = bench.command(line.decode(errors='replace'))
                        if reply is not None:
                            print(reply, flush=True)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        rc = bench.close()
        code = code or (0 if rc in (0, -signal.SIGTERM) else 1)
    return code


if __name__ == '__main__':
    sys.exit(main())
