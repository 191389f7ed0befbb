#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The release: how fast each finger opens, against the fastest opening any pump could give.

In-process, behind the coordinator (the core the nodes run): per design and seed both
fingers are drawn from the design's family, commanded 0 -> 60 deg, left 1.5 s to come to
rest, then released.  Per finger: the 2 % settling time of the opening (the true angle
within 2 % of where it started from, 1.2 deg, and staying so to the end of the 4 s
record) and the coordinator's verdict time (IDLE), against ``opening_bound`` on the
finger's truth from the angle it started at: the shortest settling the pump's rate allows
with the pressure in [floor, ceiling] (a lower bound).  With floor 0 (venting to ambient,
what the gripper does) the ratio says how much the controller leaves on the table; with
floors below 0 (``--vacuum``, kPa) the bound says how much faster a bounded vacuum could
at best open the same finger with the same pump.  The bound with no pump limit at all
(pressure free to jump) is printed beside: the finger's own passive return.

Usage: python benchmarks/release_time.py [--seeds 5] [--designs design1,...]
       [--vacuum 10,20,40]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Dict, List

import numpy as np

from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.time_optimal import opening_bound, PumpLimits
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.grasp.states import GripperState
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.grasp_trials import coordinated_period
from spa_gripper.core.sim.plant import GripperPlant

GOAL = math.radians(60.0)
REST = 1.5        # s after the close's verdict before the release
RECORD = 6.0      # s recorded from the release
BAND = 0.02
BOUND_HOLD = 1.5      # s the bound's angle must stay in the band
BOUND_HORIZON = 5.0   # s: the longest bound searched (Design 2's passive return is 2.4 s)


def settling(times: np.ndarray, angles: np.ndarray, start: float) -> float:
    """Return when ``angles`` last enter ``BAND * start`` of 0 (s from times[0]; inf never)."""
    outside = np.flatnonzero(np.abs(angles) > BAND * start)
    if outside.size == 0:
        return 0.0
    if outside[-1] == angles.size - 1:
        return math.inf
    return float(times[outside[-1] + 1] - times[0])


def one_seed(design_name: str, seed: int, floors: List[float]) -> List[Dict[str, float]]:
    """Close, rest, release one drawn gripper; per finger the figures of its opening."""
    pump, design = load_pump(), load_design(design_name)
    plant = GripperPlant(design, pump, ('left', 'right'), seed=seed)
    controllers = {f: FingerController(ControllerConfig(design, pump)) for f in plant.names}
    config = CoordinatorConfig(design, pump)
    coordinator = Coordinator(config, dt=plant.sensors.model.sample_period)
    limits = PumpLimits(pump, design.chamber_volume, design.safe_pressure)
    t = 0.0
    while coordinator.state != GripperState.IDLE and t < 2.0:
        t = coordinated_period(plant, coordinator, controllers, t)
    coordinator.command(GOAL, t)
    end = t + 12.0
    while t < end and not (coordinator.state == GripperState.IDLE and coordinator.outcome):
        t = coordinated_period(plant, coordinator, controllers, t)
    rest = t + REST
    while t < rest:
        t = coordinated_period(plant, coordinator, controllers, t)
    starts = [f.state.theta for f in plant.fingers]
    coordinator.release(t)
    released, verdict = t, math.inf
    times, angles = [], []
    while t < released + RECORD:
        t = coordinated_period(plant, coordinator, controllers, t)
        times.append(t)
        angles.append([f.state.theta for f in plant.fingers])
        if not math.isfinite(verdict) and coordinator.state == GripperState.IDLE:
            verdict = t - released
    times_arr = np.array([released, *times])
    out = []
    for k, finger in enumerate(plant.fingers):
        truth = finger.truth
        bending = BendingModel(truth.omega_n, truth.damping_ratio, truth.static_gain)
        trace = np.array([starts[k], *(a[k] for a in angles)])
        out.append({
            'settling': settling(times_arr, trace, starts[k]), 'verdict': verdict,
            'start': starts[k], 'zeta': truth.damping_ratio,
            'free': opening_bound(bending, starts[k], 0.0, config.ceiling_pressure,
                                  hold=BOUND_HOLD, horizon=BOUND_HORIZON),
            'bounds': [opening_bound(bending, starts[k], floor, config.ceiling_pressure, limits,
                                     hold=BOUND_HOLD, horizon=BOUND_HORIZON)
                       for floor in floors]})
    return out


def main() -> int:
    """Run the releases and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--designs', default=','.join(DESIGN_NAMES))
    parser.add_argument('--vacuum', default='10,20,40', help='vacuum floors to bound, kPa')
    args = parser.parse_args()
    designs = [d for d in args.designs.split(',') if d]
    vacuum = [float(v) for v in args.vacuum.split(',') if v]
    if args.seeds < 1 or any(d not in DESIGN_NAMES for d in designs) or \
            any(not v > 0.0 for v in vacuum):
        parser.error('--seeds >= 1, known designs, vacuum levels > 0 kPa')
    floors = [0.0, *(-1e3 * v for v in vacuum)]
    started = time.perf_counter()
    print(f'release from {math.degrees(GOAL):.0f} deg at rest, {args.seeds} drawn grippers per '
          'design (seeds 3000...), in-process; 2 % settling of the true angle, s')
    head = ''.join(f'  bound -{v:g} kPa' for v in vacuum)
    print(f'{"design":<8} {"opening p50":>11} {"max":>6} {"verdict p50":>11} '
          f'{"passive p50":>11} {"bound (vent) p50":>16} {"opening / bound p50":>19} '
          f'{"max":>5}{head}   (bound vent / bound vacuum, p50)')
    for n, name in enumerate(designs):
        rows = []
        for k in range(args.seeds):
            sys.stderr.write(f'\r{name}: seed {k + 1}/{args.seeds}   ')
            sys.stderr.flush()
            rows += one_seed(name, 3000 + k, floors)
        opening = np.array([r['settling'] for r in rows])
        verdict = np.array([r['verdict'] for r in rows])
        bounds = np.array([r['bounds'] for r in rows])
        free = np.array([r['free'] for r in rows])
        ratio = opening / bounds[:, 0]
        gains = ''.join(f'  {np.median(bounds[:, j]):6.2f} '
                        f'({np.median(bounds[:, 0] / bounds[:, j]):.2f}x)'
                        for j in range(1, len(floors)))
        print(f'{name:<8} {np.median(opening):11.2f} {np.max(opening):6.2f} '
              f'{np.median(verdict):11.2f} {np.median(free):11.2f} '
              f'{np.median(bounds[:, 0]):16.2f} '
              f'{np.median(ratio):19.2f} {np.max(ratio):5.2f}{gains}')
    sys.stderr.write('\n')
    print(f'{time.perf_counter() - started:.0f} s wall time')
    return 0


if __name__ == '__main__':
    sys.exit(main())
