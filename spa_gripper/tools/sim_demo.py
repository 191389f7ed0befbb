# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``sim_demo``: the simulated gripper grasps, holds, lifts and releases an object.

Starts the whole stack as ``bringup`` does (sim_plant with an object, two
controllers, the coordinator) and drives it only through the public API: the
``grasp`` service, the simulated arm's ``sim/lift``, the ``release`` service.
Prints contact times, the sync error, the peak pressure and the outcome of the
hold rule, and writes a PNG of both fingers' angle and pressure.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import subprocess
import sys
import threading
import time
from typing import Dict, List, Optional


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``sim_demo``."""
    parser = argparse.ArgumentParser(prog='sim_demo', description=__doc__.strip().splitlines()[0])
    parser.add_argument('--design', default='design1', help='design preset (design1..design4)')
    parser.add_argument('--object', default='tomato',
                        help='tomato, strawberry, egg or sponge')
    parser.add_argument('--offset', type=float, default=0.0005,
                        help='object offset toward the right finger, m')
    parser.add_argument('--seed', type=int, default=0, help='seed of the simulated fingers')
    parser.add_argument('--lift', type=float, default=2.0, help='seconds the arm lifts')
    parser.add_argument('--png', type=Path, default=Path('sim_demo.png'), help='figure path')
    args = parser.parse_args(argv)

    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import FluidPressure, JointState
    from spa_gripper.core.model.presets import load_pump
    from spa_gripper.core.sim.objects import OBJECTS
    from spa_gripper.nodes.common import LATCHED
    from spa_gripper.tools.bringup import commands, stop_processes
    from std_msgs.msg import String
    from std_srvs.srv import SetBool, Trigger

    if args.object not in OBJECTS:
        parser.error(f'--object must be one of {sorted(OBJECTS)}')
    atm = load_pump().atmospheric_pressure
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    procs = {label: subprocess.Popen(cmd, env=env) for label, cmd in commands(
        True, args.design, '', '/spa_gripper', args.seed, args.object, args.offset).items()}
    rclpy.init()
    node = Node('sim_demo', namespace='spa_gripper')
    lock = threading.Lock()
    t0 = time.monotonic()
    joints: List = []
    pressures: Dict[str, List] = {'left': [], 'right': []}
    diag: Dict[str, dict] = {}
    states: List[str] = []

    def on_joints(msg) -> None:
        with lock:
            joints.append((time.monotonic() - t0, dict(zip(msg.name, msg.position))))

    def on_diag(msg) -> None:
        with lock:
            for s in msg.status:
                diag[s.name] = {kv.key: kv.value for kv in s.values}
                diag[s.name]['_message'] = s.message

    node.create_subscription(JointState, 'joint_states', on_joints, qos_profile_sensor_data)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
    node.create_subscription(String, 'state', lambda m: states.append(m.data), LATCHED)
    for f in pressures:
        node.create_subscription(
            FluidPressure, f'{f}/pressure',
            lambda m, f=f: pressures[f].append((time.monotonic() - t0, m.fluid_pressure - atm)),
            qos_profile_sensor_data)
    clients = {name: node.create_client(Trigger, name) for name in ('grasp', 'release')}
    lift = node.create_client(SetBool, 'sim/lift')
    running = threading.Event()
    running.set()

    def spin() -> None:
        while running.is_set():
            rclpy.spin_once(node, timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()

    def call(client, request, timeout: float = 30.0):
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f'{client.srv_name} did not answer in {timeout} s')
            time.sleep(0.02)
        return future.result()

    code = 0
    try:
        # Ready is what the arm can see: the coordinator's public state reads IDLE.
        deadline = time.monotonic() + 60.0
        ready = False
        while not ready and time.monotonic() < deadline and \
                all(p.poll() is None for p in procs.values()):
            ready = bool(states) and states[-1] == 'IDLE'
            time.sleep(0.05)
        ready = ready and all(c.wait_for_service(timeout_sec=10.0)
                              for c in [*clients.values(), lift])
        if not ready:
            print(f'sim_demo: the gripper did not become ready (state '
                  f'{states[-1] if states else "never published"})', file=sys.stderr)
            return 1
        print(f'gripper ready ({args.design}, state IDLE after {time.monotonic() - t0:.1f} s); '
              f'grasping a {args.object} placed {args.offset * 1e3:+.1f} mm off centre')
        t_grasp = time.monotonic() - t0
        reply = call(clients['grasp'], Trigger.Request())
        t_holding = time.monotonic() - t0
        print(f'grasp: success={reply.success}: {reply.message}')
        if reply.success:
            call(lift, SetBool.Request(data=True))
            time.sleep(args.lift)
            with lock:
                outcome = diag.get(f'sim_plant: object {args.object}', {}).get('outcome', '?')
            call(lift, SetBool.Request(data=False))
        else:
            outcome = 'not grasped'
        time.sleep(0.5)
        with lock:
            obj = dict(diag.get(f'sim_plant: object {args.object}', {}))
            coord = dict(diag.get('coordinator', {}))
        t_release = time.monotonic() - t0
        reply_release = call(clients['release'], Trigger.Request())
        print(f'release: success={reply_release.success}: {reply_release.message}')
        time.sleep(0.5)
        with lock:
            rows = list(joints)
        contact = [float(obj.get(f'{f}_contact_time', -1.0)) for f in ('left', 'right')]
        touched = [c - t0 for c in contact if c > 0]
        first_contact = min(touched) if touched else t_holding
        closing = [j for t, j in rows if t_grasp <= t < first_contact]
        sync = max((abs(j['left_finger_joint'] - j['right_finger_joint']) for j in closing),
                   default=float('nan'))
        peak = max(p for f in pressures for t, p in pressures[f] if t >= t_grasp) / 1e3
        print('\nreport')
        for f, c in zip(('left', 'right'), contact):
            print(f'  {f} contact: ' + (f'{c - t0 - t_grasp:.3f} s after the grasp call'
                                        if c > 0 else 'none'))
        if all(c > 0 for c in contact):
            print(f'  contact-time difference: {abs(contact[0] - contact[1]) * 1e3:.0f} ms')
        print(f'  peak |left - right| while closing: {math.degrees(sync):.2f} deg '
              f'(coordinator: {math.degrees(float(coord.get("peak_sync_error_rad", "nan"))):.2f}'
              f' deg)')
        print(f'  time to HOLDING: {t_holding - t_grasp:.2f} s; peak pressure {peak:.1f} kPa')
        print(f'  peak contact force {float(obj.get("peak_force_n", "nan")):.2f} N, object slide '
              f'{float(obj.get("slide_m", "nan")) * 1e3:.1f} mm')
        print(f'  outcome of the hold rule while lifted: {outcome}')
        _plot(rows, pressures, t_grasp, (t_holding, t_release), args.png)
        print(f'figure: {args.png.resolve()}')
        if outcome != 'held' or not reply_release.success:
            code = 1
        print('outcome:', 'OK' if code == 0 else 'FAILED')
    finally:
        running.clear()
        spinner.join(timeout=5)
        node.destroy_node()
        stop_processes(procs)
        rclpy.try_shutdown()
    return code


def _plot(rows, pressures, t_grasp: float, marks, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for f in ('left', 'right'):
        ax1.plot([t - t_grasp for t, _ in rows],
                 [math.degrees(j[f'{f}_finger_joint']) for _, j in rows], label=f)
        ax2.plot([t - t_grasp for t, _ in pressures[f]], [p / 1e3 for _, p in pressures[f]],
                 label=f)
    for ax in (ax1, ax2):
        for mark, label in zip(marks, ('holding', 'release')):
            ax.axvline(mark - t_grasp, color='k', lw=0.7, ls='--')
            ax.text(mark - t_grasp, ax.get_ylim()[1], label, fontsize=8, va='top')
    ax1.set(ylabel='bending angle [deg]', title='sim_demo: grasp, hold, lift, release')
    ax2.set(ylabel='gauge pressure [kPa]', xlabel='time since the grasp call [s]')
    ax1.legend()
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == '__main__':
    sys.exit(main())
