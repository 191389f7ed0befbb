# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The first seconds after ready: do the controllers stay RUNNING once the public state is IDLE.

Each start runs the simulated gripper (sim_plant, two controllers, coordinator; design1) on a
DDS domain of its own, with an observer subscribed before any process starts: the public
``state``, each ``controller_state`` and ``joint_states``.  From the first IDLE it watches
``--watch`` seconds, then stops the stack and reads sim_plant's own sample schedule (its
``timing_log``).  Reported per start and in total: STALE spells of either controller after
IDLE (when, how long), a FAULT of the public state after IDLE (the promise an arm program
reads), the largest gap between two ``joint_states`` the observer received
and between two samples sim_plant took, both after IDLE.  A gap in sim_plant's schedule is a
stall of the plant process; one seen only at the observer is the transport.  With ``--arm``
an arm program joins the moment IDLE is heard, as a new process (a DDS participant of its
own that subscribes to ``state`` and ``joint_states`` and publishes 90 deg on ``command``),
the way the start-up gap was first seen.  Target (issue 27): no STALE spell after IDLE in
any start.

``--transport udp`` runs it all again inside a private network namespace (only loopback:
nothing can leave the machine) with the SUBNET range, where the gripper's UDP-only profile
applies; the default, ``localhost``, is the LOCALHOST range, where rmw_fastrtps adds shared
memory (see docs/arm_integration.md).  Each start reports whether sim_plant mapped a
shared-memory port, so the table says which transport it measured.

Usage: python benchmarks/startup_gap.py [--starts 20] [--watch 3] [--hogs 0] [--arm]
                                        [--transport localhost|udp]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Optional, Tuple

from live_node import LiveNode  # noqa: I100 (this folder, run as a script)
from netns import add_transport_option, enter_transport, maps_shared_memory_ports
import numpy as np
from procstat import start_hogs, stop_hogs
from spa_gripper.core.sim.timing_replay import read_timing_log
from spa_gripper.tools.bringup import commands, stop_processes

FINGERS = ('left', 'right')
NAMESPACE = '/spa_gripper'

ARM = f"""
import math, time, rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String
rclpy.init()
node = rclpy.create_node('arm_program')
node.create_subscription(String, '{NAMESPACE}/state', lambda m: None, 10)
node.create_subscription(JointState, '{NAMESPACE}/joint_states', lambda m: None,
                         qos_profile_sensor_data)
pub = node.create_publisher(Float64, '{NAMESPACE}/command', 10)
deadline = time.monotonic() + 5.0
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.01)
pub.publish(Float64(data=math.pi / 2))
end = time.monotonic() + 10.0
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
"""
"""The arm program of ``--arm``: joins, then commands 90 deg (stopped with the stack)."""


class Observer(LiveNode):
    """Records the public state, the controller states and the sample arrivals."""

    def __init__(self, domain: int) -> None:
        super().__init__(domain, 'startup_gap_observer')
        from rclpy.qos import (DurabilityPolicy, qos_profile_sensor_data, QoSProfile,
                               ReliabilityPolicy)
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.state: List[Tuple[float, str]] = []
        self.controller: Dict[str, List[Tuple[float, str]]] = {f: [] for f in FINGERS}
        self.samples: List[float] = []
        self.node.create_subscription(String, f'{NAMESPACE}/state', self._on_state, latched)
        for finger in FINGERS:
            self.node.create_subscription(
                String, f'{NAMESPACE}/{finger}/controller_state',
                lambda msg, f=finger: self._on_controller(f, msg), latched)
        self.node.create_subscription(JointState, f'{NAMESPACE}/joint_states',
                                      self._on_sample, qos_profile_sensor_data)
        self.start()

    def _on_state(self, msg) -> None:
        with self.lock:
            self.state.append((time.monotonic(), msg.data))

    def _on_controller(self, finger: str, msg) -> None:
        with self.lock:
            self.controller[finger].append((time.monotonic(), msg.data))

    def _on_sample(self, msg) -> None:
        with self.lock:
            self.samples.append(time.monotonic())

    def first(self, state: str) -> Optional[float]:
        """Return when ``state`` was first heard (monotonic s), or None."""
        with self.lock:
            return next((t for t, s in self.state if s.startswith(state)), None)


def stale_spells(events: List[Tuple[float, str]], since: float,
                 until: float) -> List[Tuple[float, float]]:
    """Return ``(start, duration)`` of each STALE spell that overlaps ``[since, until]``, s."""
    spells = []
    for k, (t, s) in enumerate(events):
        if s != 'STALE':
            continue
        end = events[k + 1][0] if k + 1 < len(events) else until
        if end >= since:
            spells.append((t, end - t))
    return spells


def largest_gap(times: np.ndarray, since: float, until: float) -> float:
    """Return the largest interval between consecutive times inside ``[since, until]``, s."""
    inside = times[(times >= since) & (times <= until)]
    return float(np.max(np.diff(inside))) if inside.size > 1 else float('nan')


def one_start(domain: int, watch: float, logs: Path, k: int,
              arm: bool = False) -> Dict[str, object]:
    """Start the stack once and return what the first ``watch`` s after IDLE showed."""
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    observer = Observer(domain)
    timing = logs / f'timing_{k}.csv'
    cmds = commands(True, 'design1', '', NAMESPACE, 1000 + k)
    cmds['sim_plant'] += ['-p', f'timing_log:={timing}']
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    procs = {}
    started = time.monotonic()
    for label, cmd in cmds.items():
        procs[label] = subprocess.Popen(cmd, env=env, start_new_session=True,
                                        stdout=open(logs / f'{label}_{k}.log', 'w'),
                                        stderr=subprocess.STDOUT)
    try:
        observer.wait(lambda: observer.first('IDLE') is not None, 60.0)
        idle = observer.first('IDLE')
        if idle is not None and arm:
            procs['arm'] = subprocess.Popen([sys.executable, '-c', ARM], env=env,
                                            start_new_session=True,
                                            stdout=open(logs / f'arm_{k}.log', 'w'),
                                            stderr=subprocess.STDOUT)
        if idle is not None:
            time.sleep(watch)
        shared_memory = maps_shared_memory_ports(procs['sim_plant'].pid)
    finally:
        stop_processes(procs, timeout=20.0)
        end = time.monotonic()
        observer.close()
    out: Dict[str, object] = {'ready': None if idle is None else idle - started,
                              'shared_memory': shared_memory}
    if idle is None:
        return out
    until = idle + watch
    out['idle'] = idle
    out['stale'] = {f: stale_spells(observer.controller[f], idle, until) for f in FINGERS}
    out['observer_gap'] = largest_gap(np.array(observer.samples), idle, until)
    with observer.lock:   # what an arm program sees: did the gripper go to FAULT after IDLE
        out['fault'] = next((t - idle for t, s in observer.state
                             if idle < t <= until and s.startswith('FAULT')), None)
    try:
        log = read_timing_log(timing)
        out['plant_gap'] = largest_gap(log.epoch + log.samples, idle, min(until, end))
        out['plant_stall'] = float(np.max(np.diff(log.samples)))
    except (OSError, ValueError):
        out['plant_gap'] = out['plant_stall'] = float('nan')
    return out


def main() -> int:
    """Run the starts and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--starts', type=int, default=20)
    parser.add_argument('--watch', type=float, default=3.0, help='seconds watched after IDLE')
    parser.add_argument('--hogs', type=int, default=0, help='busy-loop processes beside it')
    parser.add_argument('--arm', action='store_true',
                        help='an arm program joins at IDLE and commands 90 deg')
    add_transport_option(parser)
    args = parser.parse_args()
    code = enter_transport(args)
    if code is not None:
        return code
    logs = Path(tempfile.mkdtemp(prefix='startup_gap_'))
    base = int(os.environ.get('ROS_DOMAIN_ID', '150'))
    hogs = start_hogs(args.hogs)
    results = []
    try:
        for k in range(args.starts):
            r = one_start(1 + (base + k) % 100, args.watch, logs, k, args.arm)
            results.append(r)
            spells = [s for f in FINGERS for s in r.get('stale', {}).get(f, [])]
            sys.stderr.write(f'\rstart {k + 1}/{args.starts}: ready '
                             f'{r["ready"] if r["ready"] is None else round(r["ready"], 2)} s, '
                             f'{len(spells)} STALE spells   ')
            sys.stderr.flush()
    finally:
        stop_hogs(hogs)
    sys.stderr.write('\n')
    memory = sum(1 for r in results if r.get('shared_memory'))
    print(f'first {args.watch:g} s after IDLE, design1, simulated, {args.hogs} CPU hogs'
          f'{", an arm program joins at IDLE" if args.arm else ""}; range '
          f'{os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")}, sim_plant mapped '
          f'shared-memory ports in {memory} of {len(results)} starts; logs in {logs}')
    print(' start  ready s  STALE spells (finger: s after IDLE, duration s)      '
          'largest gap ms: observer  plant')
    affected = 0
    for k, r in enumerate(results):
        if r['ready'] is None:
            print(f'{k:6d}  never ready')
            affected += 1
            continue
        spells = '; '.join(f'{f}: {t - r["idle"]:.2f}/{d:.2f}' for f in FINGERS
                           for t, d in r['stale'][f])
        if spells:
            affected += 1
        print(f'{k:6d}  {r["ready"]:7.2f}  {spells or "none":<52} '
              f'{1e3 * r["observer_gap"]:8.1f}  {1e3 * r["plant_gap"]:6.1f}')
    gaps = np.array([r['plant_gap'] for r in results if r['ready'] is not None])
    seen = np.array([r['observer_gap'] for r in results if r['ready'] is not None])
    stalls = np.array([r['plant_stall'] for r in results if r['ready'] is not None])
    print(f'starts whose sim_plant schedule has a gap > 50 ms anywhere (from its first sample; '
          f'capped at its 100 ms catch-up): {int(np.sum(stalls > 0.05))} of {stalls.size}, '
          f'largest {1e3 * np.nanmax(stalls):.1f} ms')
    faults = [r['fault'] for r in results if r.get('fault') is not None]
    print(f'starts whose public state went to FAULT after IDLE: {len(faults)} of {len(results)}'
          + (f' (at {", ".join(f"{t:.2f}" for t in faults)} s after IDLE)' if faults else '')
          + ' (target 0)')
    print(f'starts with a STALE spell after IDLE (or never ready): {affected} of {len(results)}'
          f' (target 0); largest gap after IDLE, observer p50 {1e3 * np.nanmedian(seen):.1f} '
          f'max {1e3 * np.nanmax(seen):.1f} ms, plant p50 {1e3 * np.nanmedian(gaps):.1f} max '
          f'{1e3 * np.nanmax(gaps):.1f} ms')
    return 0


if __name__ == '__main__':
    sys.exit(main())
