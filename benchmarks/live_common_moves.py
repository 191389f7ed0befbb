#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Live twin of ``common_moves.py``: the same commanded close and release through the processes.

Per seed and profile: ``bringup --seed S`` (sim_plant, two controllers and the coordinator,
a DDS domain of its own; ``move_profile`` set with a params file), then, as an arm program
would: wait for ``state`` == IDLE, publish 60 deg on ``command``, wait for IDLE again (the
time from the request is the move's), then call ``release`` and wait for IDLE.  From
``joint_states``: the largest distance between the fingers and the largest excursion past
the goal.  The in-process benchmark runs the same seeds (the same drawn fingers) beside it.

Usage: python benchmarks/live_common_moves.py [--seeds 3] [--design design1]
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Dict, List

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common_moves import GOAL, PROFILES, run as run_in_process  # noqa: E402, I100
from live_node import LiveNode  # noqa: E402, I100
import numpy as np  # noqa: E402
from spa_gripper.core.model.presets import DESIGN_NAMES  # noqa: E402
from spa_gripper.tools.bringup import stop_processes  # noqa: E402


class Arm(LiveNode):
    """What an arm program sees: the public state, the joint states, command and release."""

    def __init__(self, domain: int) -> None:
        super().__init__(domain, 'live_common_moves_arm')
        from rclpy.qos import (DurabilityPolicy, qos_profile_sensor_data, QoSProfile,
                               ReliabilityPolicy)
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64, String
        from std_srvs.srv import Trigger

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.states: List = []
        self.joints: List = []
        self.node.create_subscription(String, '/spa_gripper/state', self._on_state, latched)
        self.node.create_subscription(JointState, '/spa_gripper/joint_states', self._on_joints,
                                      qos_profile_sensor_data)
        self.command = self.node.create_publisher(Float64, '/spa_gripper/command', 10)
        self.release = self.node.create_client(Trigger, '/spa_gripper/release')
        self.Float64, self.Trigger = Float64, Trigger
        self.start()

    def _on_state(self, msg) -> None:
        with self.lock:
            self.states.append((time.monotonic(), msg.data))

    def _on_joints(self, msg) -> None:
        values = dict(zip(msg.name, msg.position))
        with self.lock:
            self.joints.append((time.monotonic(), values.get('left_finger_joint', math.nan),
                                values.get('right_finger_joint', math.nan)))

    def state(self) -> str:
        with self.lock:
            return self.states[-1][1] if self.states else ''

    def left_idle_after(self, since: float, timeout: float) -> float:
        """Time from ``since`` to the first IDLE after a state other than IDLE (inf: none)."""
        def done() -> bool:
            with self.lock:
                later = [(t, s) for t, s in self.states if t > since]
            busy = [t for t, s in later if s != 'IDLE']
            return bool(busy) and any(s == 'IDLE' and t > busy[0] for t, s in later)
        if not self.wait(done, timeout):
            return math.inf
        with self.lock:
            later = [(t, s) for t, s in self.states if t > since]
        first_busy = next(t for t, s in later if s != 'IDLE')
        return next(t for t, s in later if s == 'IDLE' and t > first_busy) - since

    def motion(self, since: float, until: float, goal: float, direction: float):
        with self.lock:
            rows = np.array([(left, right) for t, left, right in self.joints
                             if since <= t <= until])
        if not rows.size:
            return math.nan, math.nan
        return float(np.max(np.abs(rows[:, 0] - rows[:, 1]))), \
            float(np.max(direction * (rows - goal)))


def live_trial(design: str, seed: int, profile: str, domain: int, log_dir: Path) -> Dict:
    """One bringup: command 60 deg, then release; the figures of each."""
    params = log_dir / f'{profile}.yaml'
    params.write_text(f'/**:\n  ros__parameters:\n    move_profile: {profile}\n')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    log = open(log_dir / f'{design}_{seed}_{profile}.log', 'w')
    proc = subprocess.Popen(['bringup', '--design', design, '--seed', str(seed),
                             '--params-file', str(params)], env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    arm = Arm(domain)
    out: Dict = {}
    try:
        if not arm.wait(lambda: arm.state() == 'IDLE' or proc.poll() is not None, 60.0) or \
                proc.poll() is not None:
            raise RuntimeError(f'not ready (state {arm.state() or "none"}); see {log.name}')
        time.sleep(0.5)
        asked = time.monotonic()
        arm.command.publish(arm.Float64(data=GOAL))
        took = arm.left_idle_after(asked, 15.0)
        out['close'] = (took, *arm.motion(asked, asked + min(took, 15.0), GOAL, 1.0))
        time.sleep(0.5)
        if not arm.release.wait_for_service(timeout_sec=10.0):
            raise RuntimeError('no release service')
        asked = time.monotonic()
        arm.release.call_async(arm.Trigger.Request())
        took = arm.left_idle_after(asked, 15.0)
        out['open'] = (took, *arm.motion(asked, asked + min(took, 15.0), 0.0, -1.0))
    finally:
        arm.close()
        stop_processes({'bringup': proc}, timeout=20.0)
        log.close()
    return out


def main() -> int:
    """Run the live moves and their in-process twins; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--design', default='design1', choices=DESIGN_NAMES)
    parser.add_argument('--domain', type=int, default=90 + os.getpid() % 60)
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error('--seeds must be >= 1')
    seeds = list(range(2000, 2000 + args.seeds))
    log_dir = Path(tempfile.mkdtemp(prefix='live_common_moves_'))
    started = time.perf_counter()
    live = {p: [] for p in PROFILES}
    total, done = len(seeds) * len(PROFILES), 0
    for profile in PROFILES:
        for seed in seeds:
            sys.stderr.write(f'\r{done}/{total} {profile} seed {seed}   ')
            sys.stderr.flush()
            live[profile].append(live_trial(args.design, seed, profile, args.domain, log_dir))
            done += 1
    sys.stderr.write(f'\r{total}/{total} done{" " * 20}\n')
    fast = {p: run_in_process(args.design, p, seeds) for p in PROFILES}
    print(f'live common moves, {args.design}: command 0 -> {math.degrees(GOAL):.0f} deg on '
          f'the command topic, then the release service; seeds {seeds[0]}-{seeds[-1]}; '
          f'time = request to the next IDLE on the state topic (live) / the verdict '
          f'(in-process, same fingers)')
    print(f'{"move":<6} {"profile":<7} {"live p50 [s]":>12} {"max":>6} {"in-process p50":>15} '
          f'{"live/in-proc":>12} {"sync max [deg]":>15} {"past goal [deg]":>16}')
    for move in ('close', 'open'):
        for profile in PROFILES:
            rows = [r[move] for r in live[profile]]
            took = np.array([r[0] for r in rows])
            twin = float(np.median([r[move][0] for r in fast[profile]]))
            sync = max(math.degrees(r[1]) for r in rows)
            past = max(math.degrees(r[2]) for r in rows)
            median = float(np.median(took))
            print(f'{move:<6} {profile:<7} {median:12.2f} {float(np.max(took)):6.2f} '
                  f'{twin:15.2f} {median / twin:12.2f} {sync:15.2f} {past:16.2f}')
    for move in ('close', 'open'):
        medians = {p: float(np.median([r[move][0] for r in live[p]])) for p in PROFILES}
        print(f'{move}: live smooth / shaped = {medians["smooth"] / medians["shaped"]:.2f}')
    print(f'{time.perf_counter() - started:.0f} s wall time; logs in {log_dir}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
