# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``sim_demo``: bring up the simulated gripper, step both fingers, print a report.

Starts ``sim_plant`` and one ``controller`` per finger as separate processes
(the installed executables beside this one), commands both fingers to a step
over the real topics, records ``joint_states`` and the pressures, prints the
2 % settling time, final error and peak pressure of each finger, opens the
fingers again, shuts the processes down and writes a PNG of the run.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time
from typing import Dict, List, Optional

FINGERS = ('left', 'right')


def _executable(name: str) -> str:
    here = Path(sys.argv[0]).resolve().parent
    candidate = here / name
    return str(candidate) if candidate.is_file() else name


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``sim_demo``."""
    parser = argparse.ArgumentParser(prog='sim_demo', description=__doc__.strip().splitlines()[0])
    parser.add_argument('--design', default='design1', help='design preset (design1..design4)')
    parser.add_argument('--angle', type=float, default=90.0, help='step size, deg')
    parser.add_argument('--seed', type=int, default=0, help='seed of the simulated fingers')
    parser.add_argument('--hold', type=float, default=5.0, help='seconds to record the step')
    parser.add_argument('--png', type=Path, default=Path('sim_demo.png'), help='figure path')
    args = parser.parse_args(argv)

    import rclpy
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import FluidPressure, JointState
    from spa_gripper.core.config import load_design, load_pump
    from spa_gripper.core.simulate import settling_time
    from std_msgs.msg import Float64

    design = load_design(args.design)
    atm = load_pump().atmospheric_pressure
    target = math.radians(args.angle)
    if not 0.0 < target <= design.max_angle:
        parser.error(f'--angle must lie in (0, {math.degrees(design.max_angle):.0f}] deg')
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    common = ['-p', f'design_preset:={args.design}']
    procs = [subprocess.Popen([_executable('sim_plant'), '--ros-args', *common,
                               '-p', f'seed:={args.seed}'], env=env)]
    for f in FINGERS:
        procs.append(subprocess.Popen([_executable('controller'), '--ros-args', *common,
                                       '-p', f'finger:={f}', '-r',
                                       f'__node:=controller_{f}'], env=env))
    rclpy.init()
    node = Node('sim_demo', namespace='spa_gripper')
    lock = threading.Lock()
    t0 = time.monotonic()
    joints: List = []
    pressures: Dict[str, List] = {f: [] for f in FINGERS}
    commands: Dict[str, int] = dict.fromkeys(FINGERS, 0)

    def on_joints(msg) -> None:
        with lock:
            joints.append((time.monotonic() - t0, dict(zip(msg.name, msg.position))))

    node.create_subscription(JointState, 'joint_states', on_joints, qos_profile_sensor_data)
    for f in FINGERS:
        node.create_subscription(
            FluidPressure, f'{f}/pressure',
            lambda m, f=f: pressures[f].append((time.monotonic() - t0, m.fluid_pressure - atm)),
            qos_profile_sensor_data)
        node.create_subscription(Float64, f'{f}/pump_command',
                                 lambda m, f=f: commands.__setitem__(f, commands[f] + 1),
                                 qos_profile_sensor_data)
    setpoints = {f: node.create_publisher(Float64, f'{f}/setpoint', 10) for f in FINGERS}
    running = threading.Event()
    running.set()

    def spin() -> None:
        while running.is_set():
            rclpy.spin_once(node, timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    code = 0
    try:
        deadline = time.monotonic() + 30.0
        while not (all(c > 10 for c in commands.values())
                   and all(p.get_subscription_count() for p in setpoints.values())):
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                print('sim_demo: the gripper did not come up', file=sys.stderr)
                return 1
            time.sleep(0.05)
        print(f'gripper up: sim_plant + 2 controllers ({args.design}); step to '
              f'{args.angle:.0f} deg on both fingers')
        t_step = time.monotonic() - t0
        for p in setpoints.values():
            p.publish(Float64(data=target))
        time.sleep(args.hold)
        t_open = time.monotonic() - t0
        for p in setpoints.values():
            p.publish(Float64(data=0.0))
        time.sleep(3.0)
        with lock:
            rows = list(joints)
        print(f'\n{"finger":<7} {"2 % settling [s]":>17} {"final [deg]":>12} '
              f'{"error [deg]":>12} {"peak P [kPa]":>13}')
        for f in FINGERS:
            name = f'{f}_finger_joint'
            sel = [(t - t_step, j[name]) for t, j in rows if t_step <= t < t_open]
            times = [t for t, _ in sel]
            values = [v for _, v in sel]
            settle = settling_time(times, values, target, 0.02)
            tail = [v for t, v in sel if t > t_open - t_step - 0.5]
            final = math.degrees(sum(tail) / len(tail))
            peak = max(p for t, p in pressures[f] if t_step <= t < t_open) / 1e3
            print(f'{f:<7} {settle:17.2f} {final:12.2f} {final - args.angle:12.2f} '
                  f'{peak:13.1f}')
            if not math.isfinite(settle) or abs(final - args.angle) > 1.0 or \
                    peak * 1e3 > design.safe_pressure:
                code = 1
        sync = max(abs(j.get('left_finger_joint', 0.0) - j.get('right_finger_joint', 0.0))
                   for t, j in rows if t >= t_step)
        print(f'peak |left - right| while moving: {math.degrees(sync):.2f} deg '
              f'(independent controllers, no coordinator)')
        _plot(rows, pressures, t_step, args.png)
        print(f'figure: {args.png.resolve()}')
        print('outcome:', 'OK' if code == 0 else 'FAILED')
    finally:
        running.clear()
        spinner.join(timeout=5)
        node.destroy_node()
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        rclpy.try_shutdown()
    return code


def _plot(rows, pressures, t_step: float, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for f in FINGERS:
        ax1.plot([t - t_step for t, _ in rows],
                 [math.degrees(j[f'{f}_finger_joint']) for _, j in rows], label=f)
        ax2.plot([t - t_step for t, _ in pressures[f]], [p / 1e3 for _, p in pressures[f]],
                 label=f)
    ax1.set(ylabel='bending angle [deg]', title='sim_demo: both fingers, real topics')
    ax2.set(ylabel='gauge pressure [kPa]', xlabel='time since the step [s]')
    ax1.legend()
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == '__main__':
    sys.exit(main())
