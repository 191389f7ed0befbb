#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Two grippers on one DDS domain, each in its own namespace with its own prefix (issue 28).

Per trial: ``bringup --namespace /left_gripper --prefix left_ --object tomato`` and
``bringup --namespace /right_gripper --prefix right_ --object sponge`` (seeded), both on
one domain; through each one's public contract only (GripperClient, sim/lift,
sim/verdict, joint_states): both grasp at once, lift 1.5 s, read the simulator's
verdict, release.  Reports grasp success per gripper, names that crossed (a joint_states
of one gripper carrying the other's prefix), time to ready, and the CPU of the two stacks
(% of one core, from /proc, over the trial).

Usage: python benchmarks/two_grippers.py [--trials 5]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Dict, List

GRIPPERS = (('left_gripper', 'left_', 'tomato'), ('right_gripper', 'right_', 'sponge'))
TICKS = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pids: List[int]) -> float:
    """User + system CPU of ``pids`` so far, s (0 for one that is gone)."""
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / TICKS
        except (OSError, IndexError, ValueError):
            pass
    return total


def trial(seed: int, domain: int, log_dir: Path) -> Dict[str, object]:
    """One trial of both grippers; return its figures."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from spa_gripper.client import GripperClient
    from std_msgs.msg import String
    from std_srvs.srv import SetBool

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    procs, logs = {}, {}
    t0 = time.monotonic()
    for k, (ns, prefix, obj) in enumerate(GRIPPERS):
        logs[ns] = log_dir / f'{ns}_{seed}.log'
        procs[ns] = subprocess.Popen(
            ['bringup', '--namespace', f'/{ns}', '--prefix', prefix, '--object', obj,
             '--object-offset', '0.0005', '--seed', str(seed + 100 * k)],
            env=env, stdout=logs[ns].open('w'), stderr=subprocess.STDOUT)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    out: Dict[str, object] = {}
    try:
        node = rclpy.create_node('two_grippers_arm', context=context)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        names: Dict[str, set] = {ns: set() for ns, _, _ in GRIPPERS}
        verdicts: Dict[str, str] = {}
        for ns, _, _ in GRIPPERS:
            node.create_subscription(JointState, f'/{ns}/joint_states',
                                     lambda m, ns=ns: names[ns].update(m.name),
                                     qos_profile_sensor_data)
            node.create_subscription(String, f'/{ns}/sim/verdict',
                                     lambda m, ns=ns: verdicts.__setitem__(ns, m.data), latched)
        lifts = {ns: node.create_client(SetBool, f'/{ns}/sim/lift') for ns, _, _ in GRIPPERS}
        spinning = threading.Event()
        spinning.set()

        def spin() -> None:
            from rclpy.executors import SingleThreadedExecutor
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            while spinning.is_set():
                executor.spin_once(timeout_sec=0.05)
        spinner = threading.Thread(target=spin, daemon=True)
        spinner.start()
        clients = {ns: GripperClient(f'/{ns}', f'client_{ns}', context=context)
                   for ns, _, _ in GRIPPERS}
        ready = {ns: c.wait_until_ready(60.0) for ns, c in clients.items()}
        out['ready_s'] = time.monotonic() - t0
        pids = [int(p) for ns in logs for p in re.findall(r'pid (\d+)', logs[ns].read_text())]
        cpu0, w0 = cpu_seconds(pids), time.monotonic()
        results: Dict[str, object] = {}

        def pick(ns: str) -> None:
            client = clients[ns]
            grasp = client.grasp(timeout=30.0)
            if grasp.succeeded and grasp.stalled:
                future = lifts[ns].call_async(SetBool.Request(data=True))
                while not future.done():
                    time.sleep(0.02)
                time.sleep(1.5)
                future = lifts[ns].call_async(SetBool.Request(data=False))
                while not future.done():
                    time.sleep(0.02)
            verdict = verdicts.get(ns, '?')
            release = client.release(timeout=30.0)
            results[ns] = (grasp.succeeded and grasp.stalled, verdict, release.succeeded)
        threads = [threading.Thread(target=pick, args=(ns,)) for ns in clients if ready[ns]]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=90.0)
        out['cpu_percent'] = 100.0 * (cpu_seconds(pids) - cpu0) / (time.monotonic() - w0)
        out['results'] = results
        out['crossed'] = {ns: sorted(n for n in names[ns] if not n.startswith(prefix))
                          for ns, prefix, _ in GRIPPERS}
        for client in clients.values():
            client.destroy_node()
        spinning.clear()
        spinner.join(timeout=5.0)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        for proc in procs.values():
            proc.send_signal(signal.SIGINT)
        for proc in procs.values():
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--trials', type=int, default=5)
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    domain = 120 + os.getpid() % 60
    held = {ns: 0 for ns, _, _ in GRIPPERS}
    crossed = 0
    cpu, ready = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.trials):
            r = trial(args.seed + i, domain, Path(tmp))
            for ns, (grasped, verdict, released) in r['results'].items():
                held[ns] += int(grasped and verdict == 'held' and released)
            crossed += sum(len(v) for v in r['crossed'].values())
            cpu.append(r['cpu_percent'])
            ready.append(r['ready_s'])
            print(f"trial {i + 1}/{args.trials}: {r['results']} crossed={r['crossed']} "
                  f"cpu={r['cpu_percent']:.0f} % ready {r['ready_s']:.1f} s", flush=True)
    print(f'\ntwo grippers, one domain, {args.trials} trials (seed {args.seed})')
    print('| gripper | object | held through the lift and released |')
    print('|---|---|---|')
    for ns, _, obj in GRIPPERS:
        print(f'| /{ns} | {obj} | {held[ns]}/{args.trials} |')
    print(f'joint names that crossed between the grippers: {crossed}')
    print(f'CPU of both stacks while picking: {sum(cpu) / len(cpu):.0f} % of one core '
          f'(mean); ready after {max(ready):.1f} s at most')
    return 0


if __name__ == '__main__':
    sys.exit(main())
