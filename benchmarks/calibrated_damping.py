#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The damping the calibration measures, and the 90 deg step on it (issue 31; in-process).

Per design and seed, the gripper's own path in the core: a ``Coordinator`` calibrates the
seed's two drawn fingers (``calibrate_free``: the two levels, the gains, then the damping
fit of :func:`~spa_gripper.core.grasp.calibration.fit_damping`), and both fingers then make
the benchmark's 90 deg step twice, 2.5 ms late as live: with controllers on the design's
damping (the baseline, the same run) and with controllers tuned on the fitted one (what a
controller node does once the coordinator publishes it).  Each settling is taken over the
time-optimal bound on that finger's truth.  ``live_step.py --calibrate`` is the live twin.

Usage: python benchmarks/calibrated_damping.py [--seeds 10] [--designs design4,...]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Dict, List

import numpy as np
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.time_optimal import PumpLimits, time_optimal_step
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.model.finger import BendingModel, FINGERS
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.closed_loop import simulate, step_metrics
from spa_gripper.core.sim.grasp_trials import calibrate_free
from spa_gripper.core.sim.plant import GripperPlant
from spa_gripper.core.sim.step_trials import STEP_DURATION, STEP_TARGET, STEP_TIME

LATENCY = 0.0025          # s from sample to command, as live


def calibrated_damping(name: str, seed: int) -> Dict[str, float]:
    """Calibrate the seed's fingers through the core coordinator; return its fitted damping."""
    design, pump = load_design(name), load_pump()
    plant = GripperPlant(design, pump, FINGERS, seed=seed)
    coordinator = Coordinator(CoordinatorConfig(design, pump), plant.sensors.model.sample_period)
    config = ControllerConfig(design, pump)
    calibrate_free(plant, coordinator, {f: FingerController(config) for f in FINGERS})
    return dict(coordinator.damping_ratios)


def step_ratios(name: str, seed: int, damping: Dict[str, float]) -> Dict[str, float]:
    """Each finger's 90 deg step settling over its bound, on ``damping`` (none: the design's)."""
    design, pump = load_design(name), load_pump()
    plant = GripperPlant(design, pump, FINGERS, seed=seed)
    controllers = {f: FingerController(ControllerConfig(
        design, pump, model_damping_ratio=damping.get(f, 0.0))) for f in FINGERS}
    traces = simulate(plant, controllers, STEP_DURATION,
                      lambda t: 0.0 if t < STEP_TIME else STEP_TARGET, LATENCY)
    out = {}
    limits = PumpLimits(pump, design.chamber_volume, design.safe_pressure)
    for f, finger in zip(FINGERS, plant.fingers):
        truth = finger.truth
        bound = time_optimal_step(BendingModel(truth.omega_n, truth.damping_ratio,
                                               truth.static_gain), STEP_TARGET, limits, dt=0.01)
        out[f] = step_metrics(traces[f], STEP_TARGET, STEP_TIME).settling_time / \
            bound.settling_time
    return out


def run_design(name: str, seeds: int) -> Dict[str, List[float]]:
    """Calibrate and step every seed of one design; return the per-finger figures."""
    out: Dict[str, List[float]] = {'zeta_error': [], 'design': [], 'fitted': []}
    for seed in range(1000, 1000 + seeds):
        damping = calibrated_damping(name, seed)
        truth = GripperPlant(load_design(name), load_pump(), FINGERS, seed=seed).fingers
        baseline, tuned = step_ratios(name, seed, {}), step_ratios(name, seed, damping)
        for f, finger in zip(FINGERS, truth):
            out['zeta_error'].append(damping.get(f, math.nan) - finger.truth.damping_ratio)
            out['design'].append(baseline[f])
            out['fitted'].append(tuned[f])
            print(f'  {name} seed {seed} {f}: zeta {finger.truth.damping_ratio:.3f} fitted '
                  f'{damping.get(f, math.nan):.3f}; step / bound {baseline[f]:.2f} (design '
                  f'damping) -> {tuned[f]:.2f} (fitted)', file=sys.stderr, flush=True)
    return out


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seeds', type=int, default=10, help='seeds per design (2 fingers each)')
    parser.add_argument('--designs', default='design4',
                        help=f'comma-separated, of {",".join(DESIGN_NAMES)}')
    args = parser.parse_args()
    names = [n for n in args.designs.split(',') if n]
    if not names or any(n not in DESIGN_NAMES for n in names) or args.seeds < 1:
        parser.error(f'--designs: a comma-separated subset of {",".join(DESIGN_NAMES)}; '
                     '--seeds >= 1')
    start = time.monotonic()
    print(f'{args.seeds} seeded grippers per design, calibrated by the core coordinator; the '
          f'90 deg step {1e3 * LATENCY:.1f} ms late, settling / the bound on the truth')
    print(f'{"design":8s} {"fitted":>7s} {"|zeta err| p50/max":>19s} '
          f'{"design damping mean/max":>24s} {"fitted damping mean/max":>24s}')
    for name in names:
        r = run_design(name, args.seeds)
        z = np.abs(np.array(r['zeta_error']))
        fitted = int(np.sum(np.isfinite(z)))
        z = z[np.isfinite(z)]
        d, f = np.array(r['design']), np.array(r['fitted'])
        print(f'{name:8s} {fitted:3d}/{d.size:<3d} {np.median(z):9.3f}/{z.max():.3f} '
              f'{d.mean():17.3f}/{d.max():.2f} {f.mean():17.3f}/{f.max():.2f}', flush=True)
    print(f'\n{time.monotonic() - start:.0f} s wall time')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
