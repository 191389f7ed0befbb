#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
CPU, memory and control timing of the whole simulated gripper, as processes and composed.

For each mode (``bringup``: sim_plant, two controllers and the coordinator as separate
processes; ``bringup --composed``: the same nodes in one gripper_container process) and
each load (an idle machine; ``--hogs`` busy-looping Python processes beside it), starts
bringup on a DDS domain of its own, waits for its ``gripper ready`` line (the public
IDLE state), lets the stack settle, then measures every gripper process's user + system
CPU time over ``--seconds`` (from /proc/<pid>/stat) and its resident set (VmRSS), idle
and while the arm's ``command`` moves both fingers back and forth.  Meanwhile it reads
what an arm program can read: the coordinator's ``state`` (any FAULT), each controller's
``controller_state`` (any STALE) and the controllers' /diagnostics (the step period as
executed: p50 / p99 / max over each second, ``stale_events``).  bringup's own watcher is
reported but not counted (a launch file has no such process).

Targets (issue 16): composed <= 25 % of one core and <= 250 MB while moving; separate
processes <= 45 % and <= 400 MB; under two CPU hogs no STALE, no FAULT and the step
period p99 <= 2 x nominal (20 ms).

Usage: python benchmarks/stack_load.py [--seconds 10] [--hogs 2] [--modes separate composed]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import re
import subprocess
import sys
import threading
import time
from typing import Dict, List, Tuple

from diagnostic_msgs.msg import DiagnosticArray
from procstat import cpu_seconds, rss_mb, start_hogs, stop_hogs
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from spa_gripper.nodes.common import LATCHED
from spa_gripper.tools.bringup import stop_processes
from std_msgs.msg import Float64, String

REPO = Path(__file__).resolve().parents[1]
NOMINAL_PERIOD = 0.01
"""s: the default control period (100 Hz)."""


class Watch:
    """What an arm program sees: state, controller states, the controllers' diagnostics."""

    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node('stack_load_probe', namespace='/spa_gripper', context=self.context)
        self.lock = threading.Lock()
        self.recording = False
        self.states: List[str] = []
        self.controller_states: Dict[str, List[str]] = {'left': [], 'right': []}
        self.periods: List[Tuple[float, float, float]] = []
        self.stale_events: Dict[str, int] = {}
        self.node.create_subscription(String, 'state', self._on_state, LATCHED)
        for finger in self.controller_states:
            self.node.create_subscription(
                String, f'{finger}/controller_state',
                lambda m, f=finger: self._on_controller_state(f, m), LATCHED)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 50)
        self.command = self.node.create_publisher(Float64, 'command', 10)
        self.stop = threading.Event()
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self.stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_state(self, msg: String) -> None:
        with self.lock:
            if self.recording:
                self.states.append(msg.data.split(':')[0])

    def _on_controller_state(self, finger: str, msg: String) -> None:
        with self.lock:
            if self.recording:
                self.controller_states[finger].append(msg.data.split(':')[0])

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if not status.name.startswith('controller: '):
                continue
            values = {kv.key: kv.value for kv in status.values}
            with self.lock:
                self.stale_events[status.name] = int(values.get('stale_events', '0'))
                if self.recording and float(values.get('step_period_p50_s', -1)) > 0.0:
                    self.periods.append(tuple(float(values[k]) for k in (
                        'step_period_p50_s', 'step_period_p99_s', 'step_period_max_s')))

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def measure(pids: Dict[str, int], seconds: float) -> Dict[str, Tuple[float, float]]:
    """CPU % of one core and RSS (MB) of every process over ``seconds``."""
    start = {k: cpu_seconds(p) for k, p in pids.items()}
    t0 = time.perf_counter()
    time.sleep(seconds)
    wall = time.perf_counter() - t0
    return {k: (100.0 * (cpu_seconds(p) - start[k]) / wall, rss_mb(p)) for k, p in pids.items()}


def run(mode: str, hogs: int, seconds: float, domain: int, log: Path, realtime: int = 0) -> dict:
    """One stack in ``mode`` beside ``hogs`` CPU hogs: the figures of one table row."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    command = ['bringup', *(['--composed'] if mode == 'composed' else []),
               *(['--realtime', str(realtime)] if realtime else [])]
    with open(log, 'w') as out:
        bringup = subprocess.Popen(command, env=env, stdout=out, stderr=subprocess.STDOUT,
                                   start_new_session=True)
    hog_procs: List[subprocess.Popen] = []
    watch = Watch(domain)
    try:
        deadline = time.monotonic() + 60.0
        while 'gripper ready' not in log.read_text():
            if time.monotonic() > deadline or bringup.poll() is not None:
                raise RuntimeError(f'{mode}: the gripper did not come up:\n{log.read_text()}')
            time.sleep(0.1)
        pids = {label: int(pid) for label, pid in
                re.findall(r'started (\w+) \(pid (\d+)', log.read_text())}
        pids['bringup'] = bringup.pid
        hog_procs = start_hogs(hogs)
        time.sleep(3.0)
        with watch.lock:
            watch.recording = True
            stale_before = dict(watch.stale_events)
        sys.stderr.write(f'  {mode}, {hogs} hogs: idle for {seconds:g} s ...\n')
        idle = measure(pids, seconds)
        moving_flag = threading.Event()

        def mover() -> None:
            angle = 1.0
            while not moving_flag.is_set():
                watch.command.publish(Float64(data=angle))
                angle = 1.0 if angle == 0.2 else 0.2
                moving_flag.wait(3.0)

        sys.stderr.write(f'  {mode}, {hogs} hogs: moving for {seconds:g} s ...\n')
        mover_thread = threading.Thread(target=mover, daemon=True)
        mover_thread.start()
        moving = measure(pids, seconds)
        moving_flag.set()
        mover_thread.join()
        time.sleep(1.1)  # the last diagnostics of the window
        with watch.lock:
            watch.recording = False
            stale = sum(watch.stale_events.get(k, 0) - stale_before.get(k, 0)
                        for k in watch.stale_events)
            faults = sum(1 for s in watch.states if s == 'FAULT')
            stale_reports = sum(1 for v in watch.controller_states.values() for s in v
                                if s == 'STALE')
            periods = list(watch.periods)
        bringup_cpu = moving.pop('bringup')
        idle.pop('bringup')
    finally:
        stop_hogs(hog_procs)
        watch.close()
        stop_processes({'bringup': bringup})
    return {
        'mode': mode, 'hogs': hogs, 'realtime': realtime, 'bringup': bringup_cpu,
        'cpu_idle': sum(v[0] for v in idle.values()),
        'cpu_moving': sum(v[0] for v in moving.values()),
        'rss': sum(v[1] for v in moving.values()),
        'per_process': {k: (idle[k][0], moving[k][0], moving[k][1]) for k in moving},
        'stale': stale, 'stale_reports': stale_reports, 'faults': faults,
        'p50': max((p[0] for p in periods), default=float('nan')),
        'p99': max((p[1] for p in periods), default=float('nan')),
        'max': max((p[2] for p in periods), default=float('nan')),
    }


def main() -> int:
    """Run every mode and load, print the tables and the targets."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0, help='s per phase')
    parser.add_argument('--hogs', type=int, default=2, help='busy processes of the loaded runs')
    parser.add_argument('--realtime', type=int, default=0, metavar='PRIORITY',
                        help='also run the loaded cases with bringup --realtime PRIORITY')
    parser.add_argument('--modes', nargs='+', default=['separate', 'composed'],
                        choices=['separate', 'composed'])
    parser.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 0))
                        % 100 + 110)
    args = parser.parse_args()
    logs = REPO / 'benchmarks' / 'out'
    logs.mkdir(exist_ok=True)
    rows = []
    loads = [(0, 0)] + ([(args.hogs, 0)] if args.hogs > 0 else []) + \
        ([(args.hogs, args.realtime)] if args.hogs > 0 and args.realtime > 0 else [])
    cases = [(m, h, r) for h, r in loads for m in args.modes]
    for i, (mode, hogs, realtime) in enumerate(cases):
        sys.stderr.write(f'[{i + 1}/{len(cases)}] {mode} with {hogs} hogs'
                         f'{f", SCHED_FIFO {realtime}" if realtime else ""}\n')
        rows.append(run(mode, hogs, args.seconds, args.domain + i,
                        logs / f'stack_load_{mode}_{hogs}_{realtime}.log', realtime))
    print(f'simulated gripper at default rates (design1, 100 Hz), {args.seconds:g} s per phase; '
          "CPU in % of one core, the gripper's processes only")
    print()
    print('| mode | hogs | scheduler | CPU idle | CPU moving | RSS [MB] '
          '| step period p50 / p99 / max [ms] | stale events | STALE reports | FAULT |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for r in rows:
        sched = f'SCHED_FIFO {r["realtime"]}' if r['realtime'] else 'nice -10'
        print(f'| {r["mode"]} | {r["hogs"]} | {sched} | {r["cpu_idle"]:.1f} % | '
              f'{r["cpu_moving"]:.1f} % | {r["rss"]:.0f} | {1e3 * r["p50"]:.1f} / '
              f'{1e3 * r["p99"]:.1f} / {1e3 * r["max"]:.1f} | {r["stale"]} | '
              f'{r["stale_reports"]} | {r["faults"]} |')
    print()
    print('per process (idle machine): CPU idle / moving [%], RSS [MB]')
    for r in rows:
        if r['hogs'] == 0:
            for label, (ci, cm, rss) in r['per_process'].items():
                print(f'  {r["mode"]:<9} {label:<18} {ci:6.1f} {cm:6.1f} {rss:7.1f}')
            print(f'  {r["mode"]:<9} {"(bringup watcher)":<18} {"":6} {r["bringup"][0]:6.1f} '
                  f'{r["bringup"][1]:7.1f}')
    print()
    limits = {'separate': (45.0, 400.0), 'composed': (25.0, 250.0)}
    for r in rows:
        if r['hogs'] == 0:
            cpu, rss = limits[r['mode']]
            print(f'target {r["mode"]}: CPU <= {cpu:g} %: '
                  f'{"met" if r["cpu_moving"] <= cpu else "MISSED"} ({r["cpu_moving"]:.1f} %); '
                  f'RSS <= {rss:g} MB: {"met" if r["rss"] <= rss else "MISSED"} '
                  f'({r["rss"]:.0f} MB)')
        else:
            sched = f'SCHED_FIFO {r["realtime"]}' if r['realtime'] else 'nice -10'
            ok = r['stale'] == 0 and r['stale_reports'] == 0 and r['faults'] == 0 and \
                r['p99'] <= 2.0 * NOMINAL_PERIOD
            print(f'target {r["mode"]} under {r["hogs"]} hogs ({sched}): no STALE, no FAULT, '
                  f'step p99 <= {2e3 * NOMINAL_PERIOD:g} ms: {"met" if ok else "MISSED"} (stale '
                  f'{r["stale"]}/{r["stale_reports"]}, FAULT {r["faults"]}, p99 '
                  f'{1e3 * r["p99"]:.1f} ms)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
