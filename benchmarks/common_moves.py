#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The coordinator's common moves: a commanded close and the release, shaped against smooth.

Both fingers are drawn independently from the design's family (true wn and spread, zeta
0.6 +- 0.1, static gain +- 15 %), each with its production controller, behind the
coordinator (in-process, the same core the nodes run).  Per seed the gripper is commanded
0 -> 60 deg (MOVING until IDLE), then released (OPENING until IDLE), once with
``move_profile: shaped`` (the default) and once with ``smooth`` (the polynomial of before).
Printed per design and profile: the time from the request to the coordinator's verdict
(median and worst), the share of moves reported done, the largest distance between the
fingers during the move (synchronisation) and the largest overshoot past the goal, and the
ratio of the medians shaped / smooth.

Usage: python benchmarks/common_moves.py [--seeds 10] [--designs design1,design4]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import math
import sys
import time
from typing import Dict, List, Tuple

import numpy as np

from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.grasp.states import GripperState
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.grasp_trials import coordinated_period
from spa_gripper.core.sim.plant import GripperPlant

GOAL = math.radians(60.0)
TIMEOUT = 12.0
PROFILES = ('shaped', 'smooth')


def one_move(plant: GripperPlant, coordinator: Coordinator,
             controllers: Dict[str, FingerController], request, goal: float,
             t: float) -> Tuple[float, bool, float, float]:
    """
    Run one request (command or release) until the coordinator's verdict.

    Returns
    -------
    tuple
        (time to the verdict (s; inf if none within TIMEOUT), success, peak sync error
        (rad), overshoot past the goal (rad)), and the time the run stopped.

    """
    start, asked = t, False
    peak_sync, past = 0.0, 0.0
    direction = 1.0
    while t - start < TIMEOUT:
        if not asked:
            thetas = [finger.state.theta for finger in plant.fingers]
            direction = 1.0 if goal >= float(np.mean(thetas)) else -1.0
            request(t)
            asked, start = True, t
        elif coordinator.state == GripperState.IDLE:
            return t - start, bool(coordinator.outcome and coordinator.outcome.success), \
                peak_sync, past, t
        t = coordinated_period(plant, coordinator, controllers, t)
        truth = [finger.state.theta for finger in plant.fingers]
        peak_sync = max(peak_sync, abs(truth[0] - truth[1]))
        past = max(past, max(direction * (x - goal) for x in truth))
    return math.inf, False, peak_sync, past, t


def run(design_name: str, profile: str, seeds, move_rate: float = 0.8) -> List[dict]:
    """Close and open drawn grippers of one design (``seeds``: a count from 2000, or a list)."""
    pump = load_pump()
    design = load_design(design_name)
    out = []
    for seed in (range(2000, 2000 + seeds) if isinstance(seeds, int) else seeds):
        plant = GripperPlant(design, pump, ('left', 'right'), seed=seed)
        controllers = {f: FingerController(ControllerConfig(design, pump)) for f in plant.names}
        coordinator = Coordinator(replace(CoordinatorConfig(design, pump), move_profile=profile,
                                          move_rate_fraction=move_rate),
                                  dt=plant.sensors.model.sample_period)
        # Let the controllers and the coordinator start (READY from fresh data).
        t = 0.0
        while coordinator.state != GripperState.IDLE and t < 2.0:
            t = coordinated_period(plant, coordinator, controllers, t)
        row = {}
        for name, goal, request in (
                ('close', GOAL, lambda now: coordinator.command(GOAL, now)),
                ('open', 0.0, coordinator.release)):
            took, ok, sync, past, t = one_move(plant, coordinator, controllers, request, goal, t)
            row[name] = (took, ok, sync, past)
        out.append(row)
    return out


def main() -> int:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--designs', default=','.join(DESIGN_NAMES))
    parser.add_argument('--move-rate', type=float, default=CoordinatorConfig.move_rate_fraction,
                        help="the coordinator's move_rate_fraction")
    args = parser.parse_args()
    designs = [d for d in args.designs.split(',') if d]
    unknown = [d for d in designs if d not in DESIGN_NAMES]
    if args.seeds < 1 or unknown:
        parser.error(f'--seeds must be >= 1; unknown designs {unknown}')
    started = time.perf_counter()
    print(f'common moves: command 0 -> {math.degrees(GOAL):.0f} deg, then release, '
          f'{args.seeds} drawn grippers per design (seeds 2000...), in-process')
    print(f'{"design":<8} {"move":<6} {"profile":<7} {"verdict p50 [s]":>15} {"max [s]":>8} '
          f'{"done":>6} {"sync max [deg]":>15} {"past goal [deg]":>16} {"p50 ratio":>10}')
    total = len(designs) * len(PROFILES)
    done = 0
    for name in designs:
        results = {}
        for profile in PROFILES:
            sys.stderr.write(f'\r{done}/{total} {name} {profile:<8}')
            sys.stderr.flush()
            results[profile] = run(name, profile, args.seeds, args.move_rate)
            done += 1
        for move in ('close', 'open'):
            medians = {}
            for profile in PROFILES:
                rows = [r[move] for r in results[profile]]
                took = np.array([r[0] for r in rows])
                medians[profile] = float(np.median(took))
                ok = sum(1 for r in rows if r[1])
                sync = max(math.degrees(r[2]) for r in rows)
                past = max(math.degrees(r[3]) for r in rows)
                ratio = medians[profile] / medians['shaped'] if profile == 'smooth' else 1.0
                print(f'{name:<8} {move:<6} {profile:<7} {medians[profile]:15.2f} '
                      f'{float(np.max(took)):8.2f} {ok:>3}/{len(rows):<2} {sync:15.2f} '
                      f'{past:16.2f} {ratio if profile == "smooth" else 1.0:10.2f}')
    sys.stderr.write(f'\r{total}/{total} done{" " * 20}\n')
    print(f'p50 ratio = smooth / shaped (above 1: shaped is faster). '
          f'{time.perf_counter() - started:.1f} s wall time.')
    return 0


if __name__ == '__main__':
    sys.exit(main())
