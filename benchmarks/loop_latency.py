#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Control-loop latency of the ``controller`` node against a bare rclpy relay, in one run.

A probe publishes ``left/pressure`` then ``joint_states`` at 100, 500 and 1000 Hz and
times each ``joint_states`` until the ``left/pump_command`` it causes comes back.  The
same probe, rates and message sizes run first against ``benchmarks/relay_node.py``
(subscribe, publish: the floor) and then against the installed ``controller``
(``control_rate`` set to the probe rate).  Each command answers one sample, in order,
so after a quiet period the k-th command belongs to the k-th sample (the relay echoes
each sample's distinct angle and is paired by value); a lost message is counted, and an
in-order pairing after a loss is an upper bound (the table says which pairing it used).
CPU is the node process's user + system time over the measured window (from /proc), as %
of one core.

Both run on each executor of ``--executors`` (SPA_GRIPPER_EXECUTOR: rclpy's
SingleThreadedExecutor, then EventsExecutor, the nodes' default); the targets apply to the
last, against the relay on the same executor.

Usage: python benchmarks/loop_latency.py [--seconds 5] [--rates 100 500 1000]
       [--executors single events]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys
import threading
import time
from typing import Dict, List, Tuple

import numpy as np
from procstat import cpu_seconds
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.tools.bringup import stop_processes

REPO = Path(__file__).resolve().parents[1]
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
ATMOSPHERIC = 101325.0
STALE_PERIODS = 100
"""The controller runs with stale_periods:=100 here (default 5) so the probe's quiet gaps do
not make it publish stale zeros; nothing else differs from the default configuration."""


class LatencyProbe:
    """Publisher of samples and receiver of commands, in its own rclpy context."""

    def __init__(self, domain_id: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('latency_probe', namespace='/spa_gripper', context=self.context)
        self.joints = self.node.create_publisher(JointState, 'joint_states', RELIABLE)
        self.pressure = self.node.create_publisher(FluidPressure, 'left/pressure', RELIABLE)
        self.received: List[Tuple[float, float]] = []
        self.node.create_subscription(
            JointState, 'left/pump_command',
            lambda m: self.received.append((time.perf_counter(), m.velocity[0])),
            QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        self.js = JointState(name=['left_finger_joint', 'right_finger_joint'],
                             position=[0.3, 0.3])
        self.fp = FluidPressure(fluid_pressure=ATMOSPHERIC + 20e3, variance=0.0)

    def _spin(self) -> None:
        while self.running and self.context.ok():
            self.executor.spin_once(timeout_sec=0.01)

    def wait_for_peer(self, timeout: float = 30.0) -> None:
        """Wait until the node under test subscribes and publishes."""
        deadline = time.monotonic() + timeout
        while (self.joints.get_subscription_count() < 1 or
               self.node.count_publishers('/spa_gripper/left/pump_command') < 1):
            if time.monotonic() > deadline:
                raise TimeoutError('the node under test did not appear')
            time.sleep(0.05)

    def send(self, rate: float, count: int) -> List[Tuple[float, float]]:
        """
        Publish ``count`` samples at ``rate`` Hz; return (send time, angle) of each.

        Every sample's angle is distinct (0.3 rad + k x 1e-7 rad): a relay echoes it,
        which pairs its replies exactly even after a loss.
        """
        period = 1.0 / rate
        sent = []
        next_time = time.perf_counter()
        for k in range(count):
            while True:
                now = time.perf_counter()
                if now >= next_time:
                    break
                if next_time - now > 3e-4:
                    time.sleep(next_time - now - 2e-4)
            stamp = self.node.get_clock().now().to_msg()
            self.fp.header.stamp = stamp
            self.js.header.stamp = stamp
            angle = 0.3 + 1e-7 * k
            self.js.position = [angle, 0.3]
            self.pressure.publish(self.fp)
            sent.append((time.perf_counter(), angle))
            self.joints.publish(self.js)
            next_time += period
        return sent

    def measure(self, rate: float, seconds: float, pid: int) -> Dict[str, object]:
        """Warm up, go quiet, then send and pair; return the figures."""
        # Quiet gaps stay shorter than the controller's stale window (STALE_PERIODS
        # periods): a stale controller publishes zeros that would break the pairing.
        quiet = min(0.3, 0.4 * STALE_PERIODS / rate)
        self.send(rate, int(rate))              # 1 s of warm-up
        time.sleep(quiet)
        self.received.clear()
        cpu0, wall0 = cpu_seconds(pid), time.perf_counter()
        sent = self.send(rate, int(rate * seconds))
        wall1 = time.perf_counter()
        cpu1 = cpu_seconds(pid)
        time.sleep(quiet)                        # stragglers
        received = list(self.received)
        lost = len(sent) - len(received)
        by_angle = {round(a, 9): t for t, a in sent}
        if received and all(round(v, 9) in by_angle for _, v in received):
            # An echo (the relay): pair by value, exact whatever was lost.
            latency = np.array([t - by_angle[round(v, 9)] for t, v in received]) * 1e6
            paired = 'by value'
        else:
            n = min(len(sent), len(received))
            latency = (np.array([t for t, _ in received[:n]]) -
                       np.array([t for t, _ in sent[:n]])) * 1e6
            paired = 'in order' if lost == 0 else 'in order after a loss (upper bound)'
        return {'paired': paired, 'p50': float(np.percentile(latency, 50)),
                'p99': float(np.percentile(latency, 99)),
                'max': float(latency.max()), 'lost': lost, 'sent': len(sent),
                'cpu': 100.0 * (cpu1 - cpu0) / (wall1 - wall0)}

    def close(self) -> None:
        """Stop spinning and shut the context down."""
        self.running = False
        self.thread.join(timeout=5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def start(command: List[str], env: dict) -> subprocess.Popen:
    """Start a node under test."""
    return subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def run_target(label: str, command, rates, seconds: float,
               domain_id: int, executor: str) -> Dict[float, Dict[str, object]]:
    """Measure one node under test, spinning ``executor``, at every rate."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', SPA_GRIPPER_EXECUTOR=executor)
    os.environ.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out = {}
    for rate in rates:
        proc = start(command(rate), env)
        probe = LatencyProbe(domain_id)
        try:
            probe.wait_for_peer()
            time.sleep(0.5)
            sys.stderr.write(f'  {label} ({executor}) at {rate:g} Hz ...\n')
            out[rate] = probe.measure(rate, seconds, proc.pid)
        finally:
            probe.close()
            stop_processes({label: proc})
    return out


def main() -> int:
    """Measure the relay and the controller; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--rates', type=float, nargs='+', default=[100.0, 500.0, 1000.0])
    parser.add_argument('--executors', nargs='+', default=['single', 'events'],
                        choices=['single', 'events'],
                        help='executors to measure, the baseline first; targets apply to the '
                        'last')
    parser.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 0))
                        % 100 + 120)
    args = parser.parse_args()
    controller = REPO / 'install' / 'spa_gripper' / 'lib' / 'spa_gripper' / 'controller'
    if not controller.is_file():
        print('controller is not installed: run scripts/setup.sh first', file=sys.stderr)
        return 2
    relay = [sys.executable, str(REPO / 'benchmarks' / 'relay_node.py')]

    def controller_command(rate: float) -> List[str]:
        return [str(controller), '--ros-args', '-p', 'finger:=left', '-p',
                f'control_rate:={rate:.1f}', '-p', f'stale_periods:={STALE_PERIODS}']

    results: Dict[Tuple[str, str], Dict[float, Dict[str, object]]] = {}
    for executor in args.executors:
        results['relay', executor] = run_target('relay', lambda rate: relay, args.rates,
                                                args.seconds, args.domain, executor)
        results['controller', executor] = run_target('controller', controller_command,
                                                     args.rates, args.seconds, args.domain,
                                                     executor)
    baseline = args.executors[0]
    print(f'loop latency, sample out -> pump_command back, {args.seconds:g} s per rate '
          f'(us; CPU in % of one core over the window; ratios against the relay on the same '
          f'executor, and in brackets against the {baseline} relay)')
    print()
    print('| rate [Hz] | node | executor | p50 | p99 | max | lost | CPU % | p50 / relay '
          '| p99 / relay | pairing |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    verdicts: List[Tuple[str, bool]] = []
    for rate in args.rates:
        for executor in args.executors:
            r = results['relay', executor][rate]
            b = results['relay', baseline][rate]
            for name in ('relay', 'controller'):
                m = results[name, executor][rate]
                print(f'| {rate:.0f} | {name} | {executor} | {m["p50"]:.0f} | {m["p99"]:.0f} | '
                      f'{m["max"]:.0f} | {m["lost"]}/{m["sent"]} | {m["cpu"]:.1f} | '
                      f'{m["p50"] / r["p50"]:.2f} ({m["p50"] / b["p50"]:.2f}) | '
                      f'{m["p99"] / r["p99"]:.2f} ({m["p99"] / b["p99"]:.2f}) | {m["paired"]} |')
        executor = args.executors[-1]
        r, c = results['relay', executor][rate], results['controller', executor][rate]
        verdicts += [(f'{rate:g} Hz p50 <= 1.2 x relay ({executor})', c['p50'] <= 1.2 * r['p50']),
                     (f'{rate:g} Hz p99 <= 1.5 x relay ({executor})', c['p99'] <= 1.5 * r['p99'])]
        if rate == 1000.0:
            verdicts.append((f'nothing lost at 1000 Hz ({executor})', c['lost'] == 0))
        if rate == 100.0:
            verdicts.append((f'controller CPU at 100 Hz <= 5 % of a core ({executor})',
                             c['cpu'] <= 5.0))
    print()
    print('targets: ' + '; '.join(f'{what}: {"met" if ok else "MISSED"}'
                                  for what, ok in verdicts))
    return 0


if __name__ == '__main__':
    sys.exit(main())
