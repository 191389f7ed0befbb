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
from dataclasses import dataclass
import math
import os
from pathlib import Path
import subprocess
import sys
import threading
import time
from typing import Dict, List, Optional, Tuple


def _parse(argv: Optional[List[str]]) -> argparse.Namespace:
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
    from spa_gripper.core.sim.objects import OBJECTS
    if args.object not in OBJECTS:
        parser.error(f'--object must be one of {sorted(OBJECTS)}')
    return args


class DemoProbe:
    """
    What an arm program sees: the public topics recorded, the services called.

    A node of its own, spun on a thread, recording joint angles (rad), gauge
    pressures (Pa), the gripper state and the latest diagnostics.
    """

    def __init__(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        import rclpy
        from rclpy.node import Node
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import FluidPressure, JointState
        from spa_gripper.core.model.finger import FINGERS
        from spa_gripper.core.model.presets import load_pump
        from spa_gripper.nodes.common import LATCHED
        from std_msgs.msg import Float64, String
        from std_srvs.srv import SetBool

        self.rclpy = rclpy
        rclpy.init()
        self.node = Node('sim_demo', namespace='spa_gripper')
        self.lock = threading.Lock()
        self.t0 = time.monotonic()
        self.atmospheric = load_pump().atmospheric_pressure
        self.joints: List[Tuple[float, Dict[str, float]]] = []
        self.pressures: Dict[str, List[Tuple[float, float]]] = {f: [] for f in FINGERS}
        # Contact force per finger, N: the coordinator's estimate and the simulator's truth.
        self.forces: Dict[str, List[Tuple[float, float]]] = {f: [] for f in FINGERS}
        self.true_forces: Dict[str, List[Tuple[float, float]]] = {f: [] for f in FINGERS}
        self.diag: Dict[str, dict] = {}
        self.states: List[str] = []
        node = self.node
        node.create_subscription(JointState, 'joint_states', self._on_joints,
                                 qos_profile_sensor_data)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        node.create_subscription(String, 'state', lambda m: self.states.append(m.data), LATCHED)
        for f in FINGERS:
            node.create_subscription(FluidPressure, f'{f}/pressure',
                                     lambda m, f=f: self._on_pressure(f, m),
                                     qos_profile_sensor_data)
            node.create_subscription(Float64, f'{f}/contact_force',
                                     lambda m, f=f: self._record(self.forces[f], m.data), 50)
            node.create_subscription(Float64, f'sim/{f}/contact_force',
                                     lambda m, f=f: self._record(self.true_forces[f], m.data),
                                     50)
        self.lift = node.create_client(SetBool, 'sim/lift')
        self.SetBool = SetBool
        # The arm program's side: the gripper through its action, as GripperClient drives it.
        from spa_gripper.client import GripperClient
        self.gripper = GripperClient('/spa_gripper', 'sim_demo_arm')
        self.running = threading.Event()
        self.running.set()
        self.spinner = threading.Thread(target=self._spin, daemon=True)
        self.spinner.start()

    def now(self) -> float:
        """Return seconds since the probe started."""
        return time.monotonic() - self.t0

    def _spin(self) -> None:
        while self.running.is_set():
            self.rclpy.spin_once(self.node, timeout_sec=0.05)

    def _on_joints(self, msg) -> None:
        from spa_gripper.nodes.messages import joint_angles
        with self.lock:
            self.joints.append((self.now(), joint_angles(msg, self.pressures)))

    def _record(self, rows: List[Tuple[float, float]], value: float) -> None:
        with self.lock:
            rows.append((self.now(), value))

    def _on_pressure(self, finger: str, msg) -> None:
        from spa_gripper.nodes.messages import gauge_pressure
        try:
            value = gauge_pressure(msg, self.atmospheric)
        except ValueError:
            return
        with self.lock:
            self.pressures[finger].append((self.now(), value))

    def _on_diag(self, msg) -> None:
        with self.lock:
            for s in msg.status:
                self.diag[s.name] = {kv.key: kv.value for kv in s.values}
                self.diag[s.name]['_message'] = s.message

    def diagnostics(self, name: str) -> dict:
        """Return a copy of the latest key/values of one diagnostic status."""
        with self.lock:
            return dict(self.diag.get(name, {}))

    def call(self, client, request, timeout: float = 30.0):
        """Call a service and wait for its answer (TimeoutError after ``timeout`` s)."""
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f'{client.srv_name} did not answer in {timeout} s')
            time.sleep(0.02)
        return future.result()

    def wait_ready(self, procs: dict, timeout: float = 60.0) -> bool:
        """Wait until the gripper is ready (public state IDLE, its action server up)."""
        deadline = time.monotonic() + timeout
        ready = False
        while not ready and time.monotonic() < deadline and \
                all(p.poll() is None for p in procs.values()):
            ready = self.gripper.wait_until_ready(timeout=0.5)
        return ready and self.lift.wait_for_service(timeout_sec=10.0)

    def close(self) -> None:
        """Stop spinning and destroy the node (rclpy is shut down by the caller)."""
        self.running.clear()
        self.spinner.join(timeout=5)
        self.gripper.destroy_node()
        self.node.destroy_node()


@dataclass
class DemoRun:
    """The times (s since start) and replies of one grasp, lift and release."""

    t_grasp: float
    t_holding: float
    t_release: float
    lift: Tuple[float, float]   # when the arm lifted and put down, s (nan: no lift)
    grasped: bool
    outcome: str
    released: bool


def _grasp_lift_release(probe: DemoProbe, args: argparse.Namespace) -> DemoRun:
    t_grasp = probe.now()
    reply = probe.gripper.grasp(timeout=30.0)
    t_holding = probe.now()
    grasped = reply.succeeded and reply.stalled
    print(f'grasp: {reply.status}, stalled={reply.stalled}, estimated force '
          f'{reply.effort:.2f} N per finger, state {reply.state}')
    outcome = 'not grasped'
    lift = (math.nan, math.nan)
    if grasped:
        probe.call(probe.lift, probe.SetBool.Request(data=True))
        t_lift = probe.now()
        time.sleep(args.lift)
        outcome = probe.diagnostics(f'sim_plant: object {args.object}').get('outcome', '?')
        probe.call(probe.lift, probe.SetBool.Request(data=False))
        lift = (t_lift, probe.now())
    time.sleep(0.5)
    t_release = probe.now()
    released = probe.gripper.release(timeout=30.0)
    print(f'release: {released.status}, reached_goal={released.reached_goal}')
    time.sleep(0.5)
    return DemoRun(t_grasp, t_holding, t_release, lift, grasped, outcome, released.succeeded)


def _report(probe: DemoProbe, run: DemoRun, args: argparse.Namespace) -> None:
    obj = probe.diagnostics(f'sim_plant: object {args.object}')
    coord = probe.diagnostics('coordinator')
    with probe.lock:
        rows = list(probe.joints)
        pressures = {f: list(v) for f, v in probe.pressures.items()}
        forces = {f: list(v) for f, v in probe.forces.items()}
        true_forces = {f: list(v) for f, v in probe.true_forces.items()}
    contact = [float(obj.get(f'{f}_contact_time', -1.0)) for f in ('left', 'right')]
    touched = [c - probe.t0 for c in contact if c > 0]
    first_contact = min(touched) if touched else run.t_holding
    closing = [j for t, j in rows if run.t_grasp <= t < first_contact]
    sync = max((abs(j['left'] - j['right']) for j in closing), default=float('nan'))
    peak = max(p for f in pressures for t, p in pressures[f] if t >= run.t_grasp) / 1e3
    print('\nreport')
    for f, c in zip(('left', 'right'), contact):
        print(f'  {f} contact: ' + (f'{c - probe.t0 - run.t_grasp:.3f} s after the grasp call'
                                    if c > 0 else 'none'))
    if all(c > 0 for c in contact):
        print(f'  contact-time difference: {abs(contact[0] - contact[1]) * 1e3:.0f} ms')
    print(f'  peak |left - right| while closing: {math.degrees(sync):.2f} deg '
          f'(coordinator: {math.degrees(float(coord.get("peak_sync_error_rad", "nan"))):.2f}'
          f' deg)')
    print(f'  time to HOLDING: {run.t_holding - run.t_grasp:.2f} s; peak pressure {peak:.1f} kPa')
    print(f'  peak contact force {float(obj.get("peak_force_n", "nan")):.2f} N, object slide '
          f'{float(obj.get("slide_m", "nan")) * 1e3:.1f} mm')
    print(f'  outcome of the hold rule while lifted: {run.outcome}')
    _plot(rows, pressures, (forces, true_forces), run, args.png)
    print(f'figure: {args.png.resolve()}')


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``sim_demo``."""
    args = _parse(argv)
    from spa_gripper.core.sim.objects import HoldOutcome
    from spa_gripper.tools.bringup import commands, stop_processes

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    procs = {label: subprocess.Popen(cmd, env=env) for label, cmd in commands(
        True, args.design, '', '/spa_gripper', args.seed, args.object, args.offset).items()}
    probe = DemoProbe()
    try:
        # Ready is what the arm can see: the coordinator's public state reads IDLE.
        if not probe.wait_ready(procs):
            print(f'sim_demo: the gripper did not become ready (state '
                  f'{probe.states[-1] if probe.states else "never published"})',
                  file=sys.stderr)
            return 1
        print(f'gripper ready ({args.design}, state IDLE after {probe.now():.1f} s); '
              f'grasping a {args.object} placed {args.offset * 1e3:+.1f} mm off centre')
        run = _grasp_lift_release(probe, args)
        _report(probe, run, args)
        code = 0 if run.outcome == HoldOutcome.HELD and run.released else 1
        print('outcome:', 'OK' if code == 0 else 'FAILED')
        return code
    finally:
        probe.close()
        stop_processes(procs)
        probe.rclpy.try_shutdown()


def _plot(rows, pressures, forces, run: DemoRun, path: Path) -> None:
    """Angles, pressures and contact forces (estimated and true) against time, lift shaded."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t0 = run.t_grasp
    estimated, true = forces
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for f, color in (('left', 'C0'), ('right', 'C1')):
        ax1.plot([t - t0 for t, _ in rows], [math.degrees(j[f]) for _, j in rows],
                 color=color, label=f)
        ax2.plot([t - t0 for t, _ in pressures[f]], [p / 1e3 for _, p in pressures[f]],
                 color=color, label=f)
        ax3.plot([t - t0 for t, _ in estimated[f]], [v for _, v in estimated[f]],
                 color=color, label=f'{f} estimated')
        ax3.plot([t - t0 for t, _ in true[f]], [v for _, v in true[f]], color=color, ls=':',
                 label=f'{f} true (simulator)')
    for ax in (ax1, ax2, ax3):
        if math.isfinite(run.lift[0]):
            ax.axvspan(run.lift[0] - t0, run.lift[1] - t0, color='0.9', zorder=0)
        top = ax.get_ylim()[1]
        for k, (mark, label) in enumerate(((run.t_holding, 'holding'), (run.lift[0], 'lift'),
                                           (run.t_release, 'release'))):
            if math.isfinite(mark):
                ax.axvline(mark - t0, color='k', lw=0.7, ls='--')
                # Staggered: HOLDING and the lift come a moment apart.
                ax.text(mark - t0, top * (1.0 - 0.09 * (k % 2)), f' {label}', fontsize=8,
                        va='top')
    ax1.set(ylabel='bending angle [deg]', title='sim_demo: grasp, hold, lift, release')
    ax2.set(ylabel='gauge pressure [kPa]')
    ax3.set(ylabel='contact force [N]', xlabel='time since the grasp call [s]')
    for ax in (ax1, ax2, ax3):
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == '__main__':
    sys.exit(main())
