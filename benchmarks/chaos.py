#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Faults in the live stack: SIGKILL or SIGSTOP of a random node at a random phase.

One simulated gripper (sim_plant with a tomato, two controllers, the coordinator, as
``bringup`` starts them), watched only through the public contract.  Per trial (seeded):
a victim (sim_plant, controller_left, controller_right, coordinator), a fault (SIGKILL,
SIGSTOP) and a phase (idle, closing, holding, lifted, releasing); the fault is injected
in that phase, then the victim is brought back (SIGCONT, or started again) and the gripper
recovered through ``recover`` (from FAULT) or ``release``.  Reported per victim and fault:

* time from the fault to the public state that says so (FAULT; for the coordinator, the
  ``state`` writer losing its liveliness, lease 1 s: what ``GripperClient.state`` reads as
  UNREACHABLE, for SIGKILL and SIGSTOP alike);
* non-zero pump commands a plant or driver would still apply (their sample younger than
  the deadline) arriving more than ``command_deadline`` after that state: a controller
  still alive that had not yet heard of the FAULT (the deadline itself is enforced by
  the consumers, so a command whose sample is older is never applied);
* false successes: a grasp or release reply of success that came after the fault;
* objects dropped (a fault while lifted, and sim_plant's hold rule says slipped or pushed
  out) and crushed;
* recoveries: back to IDLE within 15 s of the victim's return.

    python benchmarks/chaos.py --trials 100 [--seed 1] [--victims coordinator,...]
                               [--faults SIGSTOP] [--transport localhost|udp]
                               [--path sim|serial]

``--faults`` draws from a subset of the two faults (SIGSTOP alone: freezes only, each 3 s).

``--path serial`` runs the serial path instead: the real firmware in simavr
(``firmware_bench`` with the tomato, its plant stepped in lockstep) behind a pty,
``sensor_driver`` on that link, the controllers and the coordinator; the victims are then
firmware_bench (the device: SIGSTOP freezes it, SIGKILL is a device gone, started again
behind the same link), sensor_driver, the controllers and the coordinator.  The device is
started afresh before each trial (a fresh object and verdict, and a device reset the
driver must reconnect through); lifts and the object's verdict go through the bench's
standard input (``lift``, ``status``).

``--transport udp`` runs it in a private network namespace (only loopback) with the gripper's
UDP-only profile and the SUBNET range; the default is the LOCALHOST range, where rmw_fastrtps
adds shared memory (docs/arm_integration.md).
"""

from __future__ import annotations

import argparse
from collections import defaultdict
import json
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Callable, Dict, List, Optional

from live_node import LiveNode  # noqa: I100 (this folder, run as a script)
from netns import add_transport_option, enter_transport, maps_shared_memory_ports

VICTIMS = ('sim_plant', 'controller_left', 'controller_right', 'coordinator')
SERIAL_VICTIMS = ('firmware_bench', 'sensor_driver', 'controller_left', 'controller_right',
                  'coordinator')
PATHS = {'sim': VICTIMS, 'serial': SERIAL_VICTIMS}
"""The victims of each path."""
FAULTS = ('SIGKILL', 'SIGSTOP')
PHASES = ('idle', 'closing', 'holding', 'lifted', 'releasing')
NS = '/spa_gripper'
DROPPED = ('slipped', 'pushed_out')
"""The hold rule's outcomes (sim_plant's object diagnostics) that mean the object fell."""


class Observer(LiveNode):
    """The arm's view: state, pump commands with their stamps, object outcome, services."""

    poll_period = 0.01

    def __init__(self, domain: int) -> None:
        super().__init__(domain, 'chaos_arm')
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import (DurabilityPolicy, qos_profile_sensor_data, QoSProfile,
                               ReliabilityPolicy)
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from std_srvs.srv import SetBool, Trigger
        from rclpy.duration import Duration
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import LivelinessPolicy
        from spa_gripper.client import STATE_LIVELINESS_LEASE
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             liveliness=LivelinessPolicy.AUTOMATIC,
                             liveliness_lease_duration=Duration(
                                 seconds=STATE_LIVELINESS_LEASE))
        self.states: List = []
        self.liveliness: List = []     # (time, alive count) of the state's writer
        self.commands: List = []       # (arrival, finger, speed, measured_at)
        self.outcomes: List = []
        self.node.create_subscription(
            String, f'{NS}/state', self._on_state, latched,
            event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_liveliness))
        for f in ('left', 'right'):
            self.node.create_subscription(JointState, f'{NS}/{f}/pump_command',
                                          lambda m, f=f: self._on_command(f, m),
                                          qos_profile_sensor_data)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.Trigger, self.SetBool = Trigger, SetBool
        self.clients = {n: self.node.create_client(Trigger, f'{NS}/{n}')
                        for n in ('grasp', 'release', 'recover')}
        self.lift = self.node.create_client(SetBool, f'{NS}/sim/lift')
        self.reset = self.node.create_client(Trigger, f'{NS}/sim/reset')
        self.start()

    def _on_state(self, msg) -> None:
        with self.lock:
            self.states.append((time.monotonic(), msg.data))

    def _on_liveliness(self, info) -> None:
        with self.lock:
            self.liveliness.append((time.monotonic(), info.alive_count))

    def lost_since(self, since: float) -> Optional[float]:
        """Return when the state's writer was first seen not alive after ``since``, or None."""
        with self.lock:
            return next((t for t, alive in self.liveliness if t >= since and alive == 0), None)

    def _on_command(self, finger: str, msg) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        now = time.monotonic()
        measured = now - (time.time_ns() - stamp) * 1e-9 if stamp else math.nan
        with self.lock:
            self.commands.append((now, finger, float(msg.velocity[0]), measured))

    def _on_diag(self, msg) -> None:
        for s in msg.status:
            if s.name.startswith('sim_plant: object'):
                values = {kv.key: kv.value for kv in s.values}
                with self.lock:
                    self.outcomes.append((time.monotonic(), values.get('outcome', '')))

    def state(self) -> str:
        with self.lock:
            return self.states[-1][1] if self.states else ''

    def state_since(self, state: str, since: float) -> Optional[float]:
        with self.lock:
            return next((t for t, s in self.states if t >= since and s == state), None)

    def call_async(self, name: str):
        return self.clients[name].call_async(self.Trigger.Request())

    def call(self, name: str, timeout: float = 20.0):
        client = self.clients[name]
        if not client.wait_for_service(timeout_sec=5.0):
            return None
        future = client.call_async(self.Trigger.Request())
        return future.result() if self.wait(future.done, timeout) else None


class Stack:
    """The gripper's processes, as bringup would start them; any one restartable."""

    def __init__(self, domain: int, log_dir: Path, seed: int, path: str = 'sim') -> None:
        from spa_gripper.core.model.presets import config_dir
        from spa_gripper.tools.bringup import commands
        self.path = path
        self.link = log_dir / 'tty'
        if path == 'serial':
            self.argv = {'firmware_bench': ['firmware_bench', '--link', str(self.link),
                                            '--seed', str(seed), '--object', 'tomato'],
                         **commands(False, 'design1', str(self.link), NS, seed)}
        else:
            self.argv = commands(True, 'design1', '', NS, seed, 'tomato', 0.0)
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        self.env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        profile = config_dir() / 'fastdds.xml'
        self.env.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(profile))
        self.log_dir = log_dir
        self.procs: Dict[str, subprocess.Popen] = {}
        # The device's standard output: its link announcement and its status replies.
        self._device_lines: List[str] = []
        self._device_changed = threading.Condition()
        for label in self.argv:
            self.start(label)

    def start(self, label: str) -> None:
        log = open(self.log_dir / f'{label}.log', 'a')
        if label != 'firmware_bench':
            self.procs[label] = subprocess.Popen(self.argv[label], stdout=log,
                                                 stderr=subprocess.STDOUT, env=self.env,
                                                 start_new_session=True)
            return
        with self._device_changed:
            self._device_lines.clear()
        proc = subprocess.Popen(self.argv[label], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=log, env=self.env, start_new_session=True, text=True,
                                bufsize=1)
        self.procs[label] = proc
        threading.Thread(target=self._read_device, args=(proc,), daemon=True).start()
        # The driver may start before the pty is there (it retries with back-off), but the
        # first trial waits for the link so that its start-up is not a device fault.
        self._device_line(lambda line: line == str(self.link), 30.0)

    def _read_device(self, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            with self._device_changed:
                self._device_lines.append(line.strip())
                self._device_changed.notify_all()

    def _device_line(self, match: Callable[[str], bool], timeout: float,
                     after: int = 0) -> Optional[str]:
        """Return the first device line from index ``after`` that ``match`` takes, or None."""
        end = time.monotonic() + timeout
        with self._device_changed:
            while True:
                found = next((x for x in self._device_lines[after:] if match(x)), None)
                left = end - time.monotonic()
                if found is not None or left <= 0.0:
                    return found
                self._device_changed.wait(left)

    def device(self, line: str) -> None:
        """Send a line to the device's standard input (serial path)."""
        proc = self.procs['firmware_bench']
        try:
            proc.stdin.write(line + '\n')
            proc.stdin.flush()
        except (BrokenPipeError, ValueError):
            pass

    def device_outcome(self, timeout: float = 3.0) -> str:
        """The object's verdict as the device's plant says it ('' when it does not answer)."""
        with self._device_changed:
            after = len(self._device_lines)
        self.device('status')
        reply = self._device_line(lambda x: x.startswith('{'), timeout, after)
        return json.loads(reply).get('object', '') if reply else ''

    def restart(self, label: str) -> None:
        """Stop ``label`` (SIGINT, as bringup would) and start it again."""
        proc = self.procs[label]
        if proc.poll() is None:
            proc.send_signal(signal.SIGCONT)
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.start(label)

    def signal(self, label: str, sig: int) -> None:
        proc = self.procs[label]
        proc.send_signal(sig)
        if sig == signal.SIGKILL:
            proc.wait()

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGCONT)
                proc.send_signal(signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()


def reach_phase(obs: Observer, phase: str, rng: random.Random,
                lift: Callable[[bool], None]) -> Dict[str, object]:
    """Drive the gripper into ``phase`` (``lift(on)`` lifts the object); return the replies."""
    pending: Dict[str, object] = {}
    if phase == 'idle':
        return pending
    t0 = time.monotonic()
    pending['grasp'] = obs.call_async('grasp')
    if phase == 'closing':
        obs.wait(lambda: obs.state_since('CLOSING', t0) is not None, 5.0)
        time.sleep(rng.uniform(0.0, 0.4))
        return pending
    obs.wait(pending['grasp'].done, 20.0)
    pending.pop('grasp')
    if phase in ('lifted', 'releasing'):
        lift(True)
        time.sleep(0.5)
    if phase == 'releasing':
        lift(False)
        time.sleep(0.2)
        t1 = time.monotonic()
        pending['release'] = obs.call_async('release')
        obs.wait(lambda: obs.state_since('OPENING', t1) is not None, 5.0)
        time.sleep(rng.uniform(0.0, 0.2))
    else:
        time.sleep(rng.uniform(0.0, 0.5))
    return pending


def run_trial(obs: Observer, stack: Stack, rng: random.Random, deadline: float,
              victims=VICTIMS, faults=FAULTS) -> dict:
    """One fault; return what the arm saw."""
    victim, fault, phase = rng.choice(victims), rng.choice(faults), rng.choice(PHASES)
    if not obs.wait(lambda: obs.state() == 'IDLE', 30.0):
        obs.call('recover')
        obs.call('release')
        obs.wait(lambda: obs.state() == 'IDLE', 15.0)
    # A fresh object and verdict per trial: the plant's hold rule keeps the least force of
    # every lift since its last reset, so one drop would read as a drop in every later trial.
    serial = stack.path == 'serial'
    if serial:
        # A fresh device (its plant and object): the driver reconnects through the reset.
        stack.restart('firmware_bench')
        if not obs.wait(lambda: obs.state() == 'IDLE', 10.0):
            obs.call('recover')
            obs.wait(lambda: obs.state() == 'IDLE', 10.0)

        def lift(on: bool) -> None:
            stack.device(f'lift {int(on)}')
    else:
        reset = obs.reset.call_async(obs.Trigger.Request())
        obs.wait(reset.done, 5.0)

        def lift(on: bool) -> None:
            obs.lift.call_async(obs.SetBool.Request(data=on))
    with obs.lock:
        obs.outcomes.clear()
    pending = reach_phase(obs, phase, rng, lift)
    t_fault = time.monotonic()
    stack.signal(victim, getattr(signal, fault))
    time.sleep(3.0)
    if victim == 'coordinator':
        t_lost = obs.lost_since(t_fault)
        said = (t_lost - t_fault) if t_lost is not None else math.inf
        applied = 0
    else:
        t_state = obs.state_since('FAULT', t_fault)
        said = (t_state - t_fault) if t_state is not None else math.inf
        limit = (t_state if t_state is not None else t_fault + 3.0) + deadline
        with obs.lock:
            applied = sum(1 for arrived, _, c, measured in obs.commands
                          if arrived > limit and c != 0.0 and arrived - measured <= deadline)
    false_success = sum(1 for f in pending.values() if f.done() and f.result().success)
    with obs.lock:
        outcome = next((o for t, o in reversed(obs.outcomes) if t > t_fault), '')
    if serial and victim != 'firmware_bench':
        outcome = stack.device_outcome()
    # Bring the victim back, then recover.
    if fault == 'SIGSTOP':
        stack.signal(victim, signal.SIGCONT)
        if serial and victim == 'firmware_bench':
            outcome = stack.device_outcome()   # the plant was frozen with the device
    else:
        stack.start(victim)   # a device killed took its plant and object with it: no verdict
    t_back = time.monotonic()
    recovered = False
    while time.monotonic() - t_back < 15.0 and not recovered:
        state = obs.state()
        if state == 'FAULT':
            obs.call('recover', 5.0)
        elif state not in ('IDLE', 'STARTING', 'OPENING', ''):
            obs.call('release', 10.0)
        recovered = obs.state() == 'IDLE' and time.monotonic() - t_back > 1.0
        time.sleep(0.2)
    for f in pending.values():
        obs.wait(f.done, 10.0)
    obs.call('release', 10.0)
    return {'kind': f'{victim} {fault}', 'phase': phase, 'said': said, 'applied': applied,
            'false_success': false_success, 'outcome': outcome, 'recovered': recovered,
            'recover_time': time.monotonic() - t_back}


def main() -> int:
    """Run the trials and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--trials', type=int, default=100)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--path', choices=sorted(PATHS), default='sim',
                        help='sim: sim_plant; serial: the firmware in simavr behind a pty and '
                        'sensor_driver')
    parser.add_argument('--victims', default='',
                        help='the nodes a fault may hit (comma-separated; default: every node '
                        'of the path)')
    parser.add_argument('--faults', default=','.join(FAULTS),
                        help=f'the faults to draw from (comma-separated subset of '
                        f'{",".join(FAULTS)})')
    add_transport_option(parser)
    args = parser.parse_args()
    code = enter_transport(args)
    if code is not None:
        return code
    known = PATHS[args.path]
    victims = tuple(v for v in args.victims.split(',') if v) or known
    if any(v not in known for v in victims):
        parser.error(f'--victims: a comma-separated subset of {",".join(known)}')
    faults = tuple(f for f in args.faults.split(',') if f)
    if not faults or any(f not in FAULTS for f in faults):
        parser.error(f'--faults: a comma-separated subset of {",".join(FAULTS)}')
    from spa_gripper.core.model.command_gate import COMMAND_DEADLINE
    rng = random.Random(args.seed)
    domain = 150 + os.getpid() % 50
    log_dir = Path(tempfile.mkdtemp(prefix='chaos_'))
    stack = Stack(domain, log_dir, args.seed, args.path)
    obs = Observer(domain)
    rows: List[dict] = []
    try:
        if not obs.wait(lambda: obs.state() == 'IDLE', 60.0):
            print(f'the gripper never became ready (logs in {log_dir})', file=sys.stderr)
            return 1
        source = 'sensor_driver' if args.path == 'serial' else 'sim_plant'
        memory = maps_shared_memory_ports(stack.procs[source].pid)
        print(f'{args.path} path, range {stack.env["ROS_AUTOMATIC_DISCOVERY_RANGE"]}, {source} '
              f'{"maps" if memory else "does not map"} shared-memory ports; logs in {log_dir}',
              file=sys.stderr, flush=True)
        for k in range(args.trials):
            row = run_trial(obs, stack, rng, COMMAND_DEADLINE, victims, faults)
            rows.append(row)
            said = 'n/a' if row['said'] is None else f'{row["said"]:.2f} s'
            print(f'trial {k + 1}/{args.trials}: {row["kind"]} while {row["phase"]}: said in '
                  f'{said}, {row["applied"]} late non-zero, '
                  f'{row["false_success"]} false success, object {row["outcome"] or "?"}, '
                  f'{"recovered" if row["recovered"] else "NOT recovered"}', file=sys.stderr,
                  flush=True)
    finally:
        obs.close()
        stack.stop()
    by_kind = defaultdict(list)
    for r in rows:
        by_kind[r['kind']].append(r)
    print(f'{len(rows)} faults ({args.path} path, seed {args.seed}); state = time from the fault '
          'to FAULT (for the coordinator: its state writer not alive), p50 / max')
    print(f'{"fault":28s} {"n":>3s} {"state p50/max s":>16s} {"late non-zero":>13s} '
          f'{"false succ.":>11s} {"dropped":>7s} {"crushed":>7s} {"recovered":>9s}')
    for kind in sorted(by_kind):
        rs = by_kind[kind]
        said = sorted(r['said'] for r in rs if r['said'] is not None)
        text = f'{said[len(said) // 2]:.2f}/{said[-1]:.2f}' if said else 'n/a'
        print(f'{kind:28s} {len(rs):3d} {text:>16s} {sum(r["applied"] for r in rs):13d} '
              f'{sum(r["false_success"] for r in rs):11d} '
              f'{sum(1 for r in rs if r["phase"] == "lifted" and r["outcome"] in DROPPED):7d} '
              f'{sum(1 for r in rs if r["outcome"] == "crushed"):7d} '
              f'{sum(1 for r in rs if r["recovered"]):5d}/{len(rs)}')
    bad = sum(r['applied'] + r['false_success'] for r in rows)
    return 0 if bad == 0 else 1


if __name__ == '__main__':
    raise SystemExit(main())
