#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
CPU and resident memory of the whole simulated gripper at its default rates.

Starts the processes ``bringup`` starts (sim_plant, two controllers, the coordinator;
design1, 100 Hz) on a DDS domain of its own, waits until the controllers publish, lets
the stack settle, then measures each process's user + system CPU time over
``--seconds`` (from /proc/<pid>/stat) and its resident set (VmRSS), idle and while
the coordinator moves both fingers back and forth.  Targets: <= 25 % of one core and
<= 400 MB RSS in total.

Usage: python benchmarks/stack_load.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys
import threading
import time
from typing import Dict

from procstat import cpu_seconds, rss_mb
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from spa_gripper.tools.bringup import commands, stop_processes
from std_msgs.msg import Float64

REPO = Path(__file__).resolve().parents[1]


def measure(procs: Dict[str, subprocess.Popen], seconds: float) -> Dict[str, tuple]:
    """CPU % of one core and RSS (MB) of every process over ``seconds``."""
    start = {k: cpu_seconds(p.pid) for k, p in procs.items()}
    t0 = time.perf_counter()
    time.sleep(seconds)
    wall = time.perf_counter() - t0
    return {k: (100.0 * (cpu_seconds(p.pid) - start[k]) / wall, rss_mb(p.pid))
            for k, p in procs.items()}


def main() -> int:
    """Start the stack, measure idle and moving, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 0))
                        % 100 + 110)
    args = parser.parse_args()
    lib = REPO / 'install' / 'spa_gripper' / 'lib' / 'spa_gripper'
    if not (lib / 'sim_plant').is_file():
        print('not installed: run scripts/setup.sh first', file=sys.stderr)
        return 2
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    procs: Dict[str, subprocess.Popen] = {}
    for label, cmd in commands(True, 'design1', '', '/spa_gripper', 0).items():
        cmd = [str(lib / Path(cmd[0]).name), *cmd[1:]]
        procs[label] = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL, start_new_session=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain)
    node = Node('stack_load_probe', namespace='/spa_gripper', context=context)
    seen = {'n': 0}
    node.create_subscription(Float64, 'left/pump_command',
                             lambda _m: seen.__setitem__('n', seen['n'] + 1),
                             qos_profile_sensor_data)
    command = node.create_publisher(Float64, 'command', 10)
    stop = threading.Event()
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 60.0
        while seen['n'] < 200:
            if time.monotonic() > deadline:
                print('the stack did not come up', file=sys.stderr)
                return 1
            time.sleep(0.1)
        time.sleep(3.0)
        sys.stderr.write(f'measuring idle for {args.seconds:g} s ...\n')
        idle = measure(procs, args.seconds)

        def mover() -> None:
            angle = 1.0
            while not stop.is_set():
                command.publish(Float64(data=angle))
                angle = 1.0 if angle == 0.2 else 0.2
                stop.wait(3.0)

        sys.stderr.write(f'measuring while moving for {args.seconds:g} s ...\n')
        threading.Thread(target=mover, daemon=True).start()
        moving = measure(procs, args.seconds)
    finally:
        stop.set()
        spinner.join(timeout=5)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        stop_processes(procs)
    print(f'whole simulated stack at default rates (design1, 100 Hz), {args.seconds:g} s per '
          'phase; CPU in % of one core')
    print(f'{"process":<18} {"CPU idle":>9} {"CPU moving":>11} {"RSS [MB]":>9}')
    for label in procs:
        print(f'{label:<18} {idle[label][0]:9.1f} {moving[label][0]:11.1f} '
              f'{moving[label][1]:9.1f}')
    total_idle = sum(v[0] for v in idle.values())
    total_moving = sum(v[0] for v in moving.values())
    total_rss = sum(v[1] for v in moving.values())
    print(f'{"total":<18} {total_idle:9.1f} {total_moving:11.1f} {total_rss:9.1f}')
    print(f'targets: CPU <= 25 % of one core: {"met" if total_moving <= 25.0 else "MISSED"} '
          f'({total_moving:.1f} %); RSS <= 400 MB: {"met" if total_rss <= 400.0 else "MISSED"} '
          f'({total_rss:.0f} MB)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
