#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Would a damping measured at calibration remove Design 4's slow landing? (a study, issue 31)

In-process, per design and seed: one finger drawn from the design's family runs the
calibration's two levels (15 deg, then 35 deg, 2.5 s each, under the production loop 2.5 ms
late, as live).  Over that record (measured angle, true pressure plus the sensor's noise) the
bending model's natural frequency, damping ratio and static gain are fitted: a grid over
wn (+-15 % of the design's) and zeta (0.30-0.94), the gain by least squares for each, the
least residual wins.  Then the finger makes the benchmark's 90 deg step twice: with the
design's model (what the gripper does today) and with the fitted damping in it, each against
the time-optimal bound on the finger's truth.

Nothing here is in the gripper yet: the fit and a retune of the controllers after a
calibration would be the product (see benchmarks/README.md).

Usage: python benchmarks/calibrated_damping.py [--seeds 20] [--designs design4,...]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from typing import Dict, List, Tuple

import numpy as np
from scipy import signal

from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.time_optimal import PumpLimits, time_optimal_step
from spa_gripper.core.model.finger import ActuatorDesign, BendingModel
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.closed_loop import simulate, step_metrics
from spa_gripper.core.sim.plant import GripperPlant
from spa_gripper.core.sim.step_trials import STEP_DURATION, STEP_TARGET, STEP_TIME

LEVELS = (math.radians(15.0), math.radians(35.0))
LEVEL_TIME = 2.5          # s at each level
START = 0.2               # s at rest before the first level
LATENCY = 0.0025          # s from sample to command, as live
WN_GRID = np.linspace(0.85, 1.15, 13)          # x the design's wn
ZETA_GRID = np.arange(0.30, 0.95, 0.01)


def fit_bending(times: np.ndarray, theta: np.ndarray, pressure: np.ndarray,
                omega_n: float) -> Tuple[float, float, float]:
    """Return the (wn rad/s, zeta, static gain rad/Pa) whose response to ``pressure`` fits best."""
    best = (math.inf, omega_n, 0.6, 0.0)
    for wn in omega_n * WN_GRID:
        for zeta in ZETA_GRID:
            _, y, _ = signal.lsim(signal.lti([wn * wn], [1.0, 2.0 * zeta * wn, wn * wn]),
                                  pressure, times)
            gain = float(np.dot(y, theta) / np.dot(y, y))
            residual = float(np.sum((theta - gain * y) ** 2))
            if residual < best[0]:
                best = (residual, float(wn), float(zeta), gain)
    return best[1:]


def calibration_record(design: ActuatorDesign, pump, seed: int,
                       rng: np.random.Generator) -> Tuple[np.ndarray, ...]:
    """Run the two levels on the seeded finger; return times, angles, pressures after START."""
    config = ControllerConfig(design, pump)
    plant = GripperPlant(design, pump, ('left',), seed=seed)

    def setpoint(t: float) -> float:
        return 0.0 if t < START else (LEVELS[0] if t < START + LEVEL_TIME else LEVELS[1])

    trace = simulate(plant, {'left': FingerController(config)}, START + 2 * LEVEL_TIME,
                     setpoint, LATENCY)['left']
    pressure = trace.pressure + rng.normal(0.0, config.noise.pressure_std, trace.time.size)
    keep = trace.time > START
    return trace.time[keep], trace.theta_measured[keep], pressure[keep], plant.fingers[0].truth


def step_ratio(design: ActuatorDesign, model_design: ActuatorDesign, pump, seed: int) -> float:
    """Return the 90 deg step's settling over its bound, controlled on ``model_design``."""
    plant = GripperPlant(design, pump, ('left',), seed=seed)
    trace = simulate(plant, {'left': FingerController(ControllerConfig(model_design, pump))},
                     STEP_DURATION, lambda t: 0.0 if t < STEP_TIME else STEP_TARGET,
                     LATENCY)['left']
    truth = plant.fingers[0].truth
    bound = time_optimal_step(BendingModel(truth.omega_n, truth.damping_ratio, truth.static_gain),
                              STEP_TARGET, PumpLimits(pump, design.chamber_volume,
                                                      design.safe_pressure), dt=0.01)
    return step_metrics(trace, STEP_TARGET, STEP_TIME).settling_time / bound.settling_time


def run_design(name: str, seeds: int) -> Dict[str, List[float]]:
    """Fit and step every seed of one design; return the per-seed figures."""
    pump = load_pump()
    design = load_design(name)
    omega_n = ControllerConfig(design, pump).model.bending.omega_n
    rng = np.random.default_rng(0)
    out: Dict[str, List[float]] = {'zeta_error': [], 'wn_error': [], 'gain_error': [],
                                   'design': [], 'fitted': [], 'truth_zeta': []}
    for k in range(seeds):
        seed = 1000 + k
        times, theta, pressure, truth = calibration_record(design, pump, seed, rng)
        wn, zeta, gain = fit_bending(times, theta, pressure, omega_n)
        out['zeta_error'].append(zeta - truth.damping_ratio)
        out['wn_error'].append(wn / truth.omega_n - 1.0)
        out['gain_error'].append(gain / truth.static_gain - 1.0)
        out['truth_zeta'].append(truth.damping_ratio)
        out['design'].append(step_ratio(design, design, pump, seed))
        out['fitted'].append(step_ratio(design, dataclasses.replace(design, damping_ratio=zeta),
                                        pump, seed))
        print(f'  {name} seed {seed}: zeta {truth.damping_ratio:.3f} fitted {zeta:.2f}; '
              f'step / bound {out["design"][-1]:.2f} (design model) -> {out["fitted"][-1]:.2f} '
              '(fitted damping)', file=sys.stderr, flush=True)
    return out


def main() -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seeds', type=int, default=20)
    parser.add_argument('--designs', default='design4',
                        help=f'comma-separated, of {",".join(DESIGN_NAMES)}')
    args = parser.parse_args()
    names = [n for n in args.designs.split(',') if n]
    if not names or any(n not in DESIGN_NAMES for n in names):
        parser.error(f'--designs: a comma-separated subset of {",".join(DESIGN_NAMES)}')
    start = time.monotonic()
    print(f'{args.seeds} seeded fingers per design; the fit over the two calibration levels '
          f'({", ".join(f"{math.degrees(a):.0f}" for a in LEVELS)} deg, {LEVEL_TIME} s each); '
          f'the 90 deg step {1e3 * LATENCY:.1f} ms late, settling / the bound on the truth')
    print(f'{"design":8s} {"|zeta err| p50/max":>19s} {"|wn err| max":>13s} '
          f'{"|gain err| max":>15s} {"design model mean/max":>22s} '
          f'{"fitted damping mean/max":>24s}')
    for name in names:
        r = run_design(name, args.seeds)
        z = np.abs(r['zeta_error'])
        d, f = np.array(r['design']), np.array(r['fitted'])
        print(f'{name:8s} {np.median(z):9.3f}/{z.max():.3f} '
              f'{100 * np.max(np.abs(r["wn_error"])):12.1f}% '
              f'{100 * np.max(np.abs(r["gain_error"])):14.1f}% '
              f'{d.mean():15.3f}/{d.max():.2f} {f.mean():17.3f}/{f.max():.2f}', flush=True)
    print(f'\n{time.monotonic() - start:.0f} s wall time')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
