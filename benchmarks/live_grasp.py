#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Live grasps: the real processes over DDS, driven only through the public contract.

Per trial: ``bringup --object O --object-offset X --seed S`` (a fresh gripper on
a DDS domain of its own), wait for ``state`` == IDLE (the public ready signal),
call ``grasp``, lift with ``sim/lift`` for ``--lift`` s, read the hold rule's
outcome and the plant's measured contact forces from sim_plant's
/diagnostics, put down, ``release``, Ctrl-C bringup.  The trials are the
fast simulation's (``spa_gripper.core.sim.grasp_trials``, same objects, seeds and
offsets), which is run on them too.

Prints: live success, false successes (HOLDING while the plant measured less
than 0.2 N on either finger), time from bringup to ready (p50, p95), the fast
simulation's success on the same trials, and each failure.  ``--hogs N`` runs N
busy CPU-hog processes beside the stack (the loaded-machine run).

Usage: python benchmarks/live_grasp.py [--trials 40] [--hogs 0] [--offset-mm 1.0] [--nice N]
       [--params-file FILE]
"""

from __future__ import annotations

import argparse
from collections import Counter
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Optional, Sequence

from live_node import LiveNode  # noqa: I100 (this folder, run as a script)
import numpy as np
from procstat import start_hogs, stop_hogs

FALSE_SUCCESS_FORCE = 0.2   # N: HOLDING with less than this on a finger is a false success
LATCHED_DEPTH = 1


class Arm(LiveNode):
    """An arm program's view of one gripper: state, diagnostics, the services."""

    poll_period = 0.02

    def __init__(self, domain: int) -> None:
        super().__init__(domain, 'live_grasp_arm')
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64, String
        from std_srvs.srv import SetBool, Trigger

        latched = QoSProfile(depth=LATCHED_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.states: List = []
        self.objects: List = []
        self.coordinator: List = []
        self.node.create_subscription(String, '/spa_gripper/state', self._on_state, latched)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.clients = {n: self.node.create_client(Trigger, f'/spa_gripper/{n}')
                        for n in ('grasp', 'release')}
        self.lift = self.node.create_client(SetBool, '/spa_gripper/sim/lift')
        self.place = self.node.create_client(SetBool, '/spa_gripper/sim/place')
        self.true_forces = {'left': math.nan, 'right': math.nan}
        for f in self.true_forces:
            self.node.create_subscription(
                Float64, f'/spa_gripper/sim/{f}/contact_force',
                lambda m, f=f: self.true_forces.__setitem__(f, m.data), 10)
        self.Trigger, self.SetBool = Trigger, SetBool
        from spa_gripper.client import GripperClient
        self.gripper = GripperClient('/spa_gripper', 'live_grasp_client', context=self.context)
        self.start()

    def _on_state(self, msg) -> None:
        with self.lock:
            self.states.append((time.monotonic(), msg.data))

    def _on_diag(self, msg) -> None:
        now = time.monotonic()
        for s in msg.status:
            if s.name.startswith('sim_plant: object'):
                with self.lock:
                    self.objects.append((now, {kv.key: kv.value for kv in s.values}))
            elif s.name == 'coordinator':
                with self.lock:
                    self.coordinator.append((now, {kv.key: kv.value for kv in s.values}))

    def state(self) -> str:
        with self.lock:
            return self.states[-1][1] if self.states else ''

    def call(self, client, request, timeout: float = 30.0):
        if not client.wait_for_service(timeout_sec=10.0):
            raise TimeoutError(f'{client.srv_name} is not available')
        future = client.call_async(request)
        if not self.wait(future.done, timeout):
            raise TimeoutError(f'{client.srv_name} did not answer in {timeout} s')
        return future.result()

    def object_report(self, since: float, timeout: float = 3.0) -> Optional[dict]:
        """Return the first object diagnostics report received after ``since``."""
        return self._report(self.objects, since, timeout)

    def coordinator_report(self, since: float, timeout: float = 3.0) -> Optional[dict]:
        """Return the first coordinator diagnostics report received after ``since``."""
        return self._report(self.coordinator, since, timeout)

    def _report(self, reports: List, since: float, timeout: float) -> Optional[dict]:
        def found():
            with self.lock:
                return [v for t, v in reports if t > since]
        self.wait(lambda: bool(found()), timeout)
        after = found()
        return after[0] if after else None

    def close(self) -> None:
        self.running = False
        self.thread.join(timeout=5)
        self.gripper.destroy_node()
        super().close()


def run_trial(obj: str, seed: int, offset: float, domain: int, lift: float,
              log_dir: Path, nice: Optional[int] = None, force: Optional[float] = None,
              params_files: Sequence[str] = (), calibrate: bool = False) -> Dict:
    """
    One live grasp through the public contract; returns its figures.

    ``force`` None: the grasp service (the squeeze rule); a force: the gripper_cmd action
    through GripperClient with that max_effort (N per finger).  ``calibrate``: once ready,
    the object is taken away (sim/place), the gripper calibrated (``calibrate``) and the
    object put back before the grasp.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    log = open(log_dir / f'trial_{seed}.log', 'w')
    started = time.monotonic()
    extra = [] if nice is None else ['--nice', str(nice)]
    extra += [arg for path in params_files for arg in ('--params-file', path)]
    proc = subprocess.Popen(['bringup', '--object', obj, '--object-offset', f'{offset:.6f}',
                             '--seed', str(seed), *extra], env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    arm = Arm(domain)
    out = {'object': obj, 'seed': seed, 'offset': offset, 'ready_s': math.nan,
           'success': False, 'false_success': False, 'outcome': '', 'reply': ''}
    try:
        if not arm.wait(lambda: arm.state() == 'IDLE' or proc.poll() is not None, 60.0) or \
                proc.poll() is not None:
            out['outcome'] = f'not ready (state {arm.state() or "none"})'
            return out
        out['ready_s'] = time.monotonic() - started
        if calibrate:
            arm.call(arm.place, arm.SetBool.Request(data=False))
            began = time.monotonic()
            result = arm.gripper.calibrate(timeout=30.0)
            out['calibration_s'] = time.monotonic() - began
            out['calibration'] = result.message
            placed = arm.call(arm.place, arm.SetBool.Request(data=True))
            if not result.succeeded or not placed.success:
                out['outcome'] = 'not calibrated: ' + (result.message if not result.succeeded
                                                       else placed.message)
                return out
        asked = time.monotonic()
        if force is None:
            reply = arm.call(arm.clients['grasp'], arm.Trigger.Request())
            grasped, out['reply'] = reply.success, reply.message
        else:
            result = arm.gripper.grasp(force=force, timeout=30.0)
            grasped = result.succeeded and result.stalled
            out['reply'] = result.message
            out['estimated_force'] = result.effort
        # The grasp answers when the gripper holds (HOLDING) or gives up.
        out['grasp_s'] = time.monotonic() - asked
        if not grasped:
            out['outcome'] = 'grasp refused or failed: ' + out['reply'].split(';')[0]
        else:
            t_hold = time.monotonic()
            report = arm.object_report(t_hold)
            hold_offset = float(report['offset_m']) if report else math.nan
            forces = (float(report['left_force_n']), float(report['right_force_n'])) \
                if report else (math.nan, math.nan)
            out['holding_forces'] = forces
            out['false_success'] = not min(forces) >= FALSE_SUCCESS_FORCE
            # Detection delay per finger: the plant's true first touch to the coordinator
            # declaring contact, both on the machine's monotonic clock (sim_plant converts
            # its plant time; a catch-up between the two would shift it, rare when idle).
            declared = arm.coordinator_report(t_hold)
            if report and declared:
                out['detection_delays'] = tuple(
                    float(declared[f'{f}_contact_declared_time']) -
                    float(report[f'{f}_contact_time'])
                    if float(declared[f'{f}_contact_declared_time']) > 0.0 and
                    float(report[f'{f}_contact_time']) > 0.0 else math.nan
                    for f in ('left', 'right'))
            arm.call(arm.lift, arm.SetBool.Request(data=True))
            t_lift = time.monotonic()
            time.sleep(lift)
            with arm.lock:
                out['settled_forces'] = (arm.true_forces['left'], arm.true_forces['right'])
            # A report from inside the lift window judges the hold rule.
            report = arm.object_report(t_lift + 0.3)
            arm.call(arm.lift, arm.SetBool.Request(data=False))
            # Put down, the table's friction keeps the object where the lift left it.
            after = arm.object_report(time.monotonic())
            out['slide'] = abs(float(after['offset_m']) - hold_offset) if after else math.nan
            outcome = report['outcome'] if report else 'no report'
            out['outcome'] = outcome
            out['peak_force'] = float(report['peak_force_n']) if report else math.nan
            out['success'] = outcome == 'held'
        arm.call(arm.clients['release'], arm.Trigger.Request())
    except TimeoutError as err:
        out['outcome'] = f'timeout: {err}'
    finally:
        arm.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
        out['exit_code'] = code
        log.close()
    return out


def main() -> int:
    """Run the live trials and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--trials', type=int, default=40)
    parser.add_argument('--params-file', action='append', default=[],
                        help="passed on to bringup (e.g. the coordinator's approach_speed)")
    parser.add_argument('--hogs', type=int, default=0, help='busy CPU-hog processes beside')
    parser.add_argument('--offset-mm', type=float, default=1.0)
    parser.add_argument('--lift', type=float, default=1.5, help='lift duration, s')
    parser.add_argument('--first-seed', type=int, default=30_000)
    parser.add_argument('--strategy', choices=('coordinated', 'force_limited'),
                        default='coordinated', help='the grasp service (squeeze rule), or the '
                        "gripper_cmd action with each object's safe force")
    parser.add_argument('--nice', type=int, default=None,
                        help="bringup's --nice for the gripper processes (default: bringup's)")
    parser.add_argument('--calibrate', action='store_true',
                        help='calibrate the free fingers before each grasp (sim/place, '
                        'calibrate), live and in the fast simulation')
    args = parser.parse_args()
    if args.trials < 1:
        parser.error('--trials must be >= 1')
    from spa_gripper.core.grasp.coordinator import CoordinatorConfig
    from spa_gripper.core.model.presets import load_design, load_pump
    from spa_gripper.core.sim.grasp_trials import run_grasp, safe_grasp_force
    from spa_gripper.core.sim.objects import OBJECTS

    names = sorted(OBJECTS)
    trials = []
    for k in range(args.trials):
        seed = args.first_seed + k
        rng = random.Random(seed)
        trials.append((names[k % len(names)], seed,
                       rng.uniform(-args.offset_mm, args.offset_mm) * 1e-3))
    design, pump = load_design('design1'), load_pump()
    fast = [run_grasp(design, pump, OBJECTS[o], args.strategy, s, x, lift_duration=args.lift,
                      calibrate=args.calibrate)
            for o, s, x in trials]
    forces = {o: (safe_grasp_force(OBJECTS[o]) if args.strategy == 'force_limited' else None)
              for o in names}
    base = int(os.environ.get('ROS_DOMAIN_ID', '120'))
    hogs = start_hogs(args.hogs)
    results = []
    log_dir = Path(tempfile.mkdtemp(prefix='live_grasp_'))
    began = time.monotonic()
    try:
        for k, (obj, seed, offset) in enumerate(trials):
            r = run_trial(obj, seed, offset, 1 + (base + k) % 100, args.lift, log_dir,
                          args.nice, forces[obj], args.params_file, args.calibrate)
            results.append(r)
            ok = sum(x['success'] for x in results)
            sys.stderr.write(f'\r[{k + 1}/{len(trials)}] {ok} held, '
                             f'{sum(x["false_success"] for x in results)} false, '
                             f'{time.monotonic() - began:.0f} s ')
            sys.stderr.flush()
    finally:
        stop_hogs(hogs)
    sys.stderr.write('\n')
    n = len(results)
    live = sum(r['success'] for r in results) / n
    sim = sum(r.success for r in fast) / n
    false = sum(r['false_success'] for r in results)
    ready = np.array([r['ready_s'] for r in results if math.isfinite(r['ready_s'])])
    nice = "bringup's default" if args.nice is None else args.nice
    calibrated = ', calibrated before each grasp' if args.calibrate else ''
    print(f'live grasps over DDS ({args.strategy}{calibrated}), {n} trials ({args.hogs} CPU '
          'hogs beside the stack, '
          f'gripper at nice {nice}), '
          f'objects {", ".join(names)}, offsets up to +-{args.offset_mm:g} mm; '
          f'{time.monotonic() - began:.0f} s; logs in {log_dir}')
    print(f'  live success        {live:6.1%}  (target >= {"95" if args.hogs else "97"} %)')
    print(f'  fast simulation     {sim:6.1%}  on the same trials; live - fast '
          f'{(live - sim) * 100:+.1f} pp (target within 3 pp)')
    print(f'  false successes     {false:6d}  (HOLDING while the plant measured < '
          f'{FALSE_SUCCESS_FORCE} N on a finger; target 0)')
    if ready.size:
        print(f'  bringup -> ready    p50 {np.percentile(ready, 50):.2f} s, p95 '
              f'{np.percentile(ready, 95):.2f} s, max {ready.max():.2f} s')
    grasp = np.array([r['grasp_s'] for r in results if r['success'] and 'grasp_s' in r])
    if grasp.size:
        print(f'  grasp -> HOLDING    p50 {np.percentile(grasp, 50):.2f} s, '
              f'max {grasp.max():.2f} s '
              f'(the grasp service answered; the fast simulation: p50 '
              f'{np.percentile([r.time_to_holding for r in fast if r.success], 50):.2f} s)')
    print(f'  bringup exit codes  {dict(Counter(r["exit_code"] for r in results))}')
    cal = np.array([r['calibration_s'] for r in results if 'calibration_s' in r])
    if cal.size:
        print(f'  calibrate           p50 {np.percentile(cal, 50):.2f} s, max {cal.max():.2f} s '
              f'(the calibrate service answered); e.g. {results[0].get("calibration", "")}')
    if args.strategy == 'force_limited':
        for o in names:
            rs = [r for r in results if r['object'] == o and 'settled_forces' in r]
            if not rs:
                continue
            true = [f for r in rs for f in r['settled_forces']]
            errors = [abs(f - forces[o]) / forces[o] for f in true]
            fast_errors = [abs(f - forces[o]) / forces[o] for r in fast
                           if r.object_name == o for f in r.settled_forces]
            peak = max(r.get('peak_force', math.nan) for r in rs)
            print(f'  force {o:<11} request {forces[o]:.2f} N: settled {min(true):.2f}-'
                  f'{max(true):.2f} N, |error| p50 {100 * np.percentile(errors, 50):.0f} % '
                  f'p95 {100 * np.percentile(errors, 95):.0f} % (fast simulation p95 '
                  f'{100 * np.percentile(fast_errors, 95):.0f} %); peak {peak:.2f} N '
                  f'(crush {OBJECTS[o].crush_force:g} N)')
    target = CoordinatorConfig(design, pump).calibrated_grasp_force
    print('  per object (live | fast simulation on the same trials): detection = the true '
          'first touch to the coordinator declaring contact, per finger (p50 / p95), peak and '
          'settled = the true force against the crush force (max), slide = object movement '
          'from HOLDING to the end of the lift (max), time to HOLDING p50')
    for o in names:
        rs = [r for r in results if r['object'] == o]
        fs = [f for r, f in zip(results, fast) if r['object'] == o]
        crush = OBJECTS[o].crush_force
        live_peak = max((r.get('peak_force', math.nan) for r in rs), default=math.nan)
        live_settled = max((max(r['settled_forces']) for r in rs if 'settled_forces' in r),
                           default=math.nan)
        live_slide = max((r.get('slide', math.nan) for r in rs), default=math.nan)
        live_hold = np.median([r['grasp_s'] for r in rs if 'grasp_s' in r] or [math.nan])
        fast_peak = max(f.peak_force for f in fs)
        fast_settled = max((max(f.settled_forces) for f in fs if f.settled_forces),
                           default=math.nan)
        fast_slide = max(f.hold_slide for f in fs)
        fast_hold = np.median([f.time_to_holding for f in fs])
        live_delays = [d for r in rs for d in r.get('detection_delays', ()) if math.isfinite(d)]
        fast_delays = [d for f in fs for d in f.detection_delays if math.isfinite(d)]

        def p50_95(values) -> str:
            if not values:
                return '- / -'
            return (f'{1e3 * np.percentile(values, 50):.0f} / '
                    f'{1e3 * np.percentile(values, 95):.0f}')
        force_error = ''
        if args.calibrate and args.strategy == 'coordinated':
            # The calibrated default grasp's target: the true settled force against it.
            def error_p95(forces) -> float:
                errors = [abs(f / target - 1.0) for f in forces]
                return 100 * np.percentile(errors, 95) if errors else math.nan
            force_error = (
                f'force error p95 '
                f'{error_p95([f for r in rs for f in r.get("settled_forces", ())]):.1f} | '
                f'{error_p95([x for f in fs for x in f.settled_forces]):.1f} %, ')
        print(f'    {o:<11} detection {p50_95(live_delays)} | {p50_95(fast_delays)} ms, '
              f'peak {100 * live_peak / crush:3.0f} | {100 * fast_peak / crush:3.0f} '
              f'%, settled {100 * live_settled / crush:3.0f} | '
              f'{100 * fast_settled / crush:3.0f} %, {force_error}slide {1e3 * live_slide:.2f} | '
              f'{1e3 * fast_slide:.2f} mm, HOLDING {live_hold:.2f} | {fast_hold:.2f} s; '
              f'held {sum(r["success"] for r in rs)}/{len(rs)} | '
              f'{sum(f.success for f in fs)}/{len(fs)}')
    by = Counter((r['object'], r['success']) for r in results)
    print('  per object          ' + ', '.join(
        f'{o} {by[(o, True)]}/{by[(o, True)] + by[(o, False)]}' for o in names))
    for r, f in zip(results, fast):
        if not r['success'] or r['false_success'] or not f.success:
            print(f'  - {r["object"]} seed {r["seed"]} offset {r["offset"] * 1e3:+.2f} mm: '
                  f'live {r["outcome"]}{" FALSE SUCCESS" if r["false_success"] else ""}; '
                  f'fast {f.outcome}; reply: {r["reply"][:160]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
