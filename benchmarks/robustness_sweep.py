#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Robustness beyond the family the controller was tuned on: steps on fingers drawn wider.

The production controller (tuned on the nominal design) steps 0 -> 60 deg and 0 -> 90 deg on
fingers drawn wider than the presets' spreads (issue 15): static gain +-30 %, damping ratio
U(0.35, 0.8), natural frequency +-10 %, motor lag 40 ms, leak time constant U(60, 120) s, sensor
noise doubled; the plant has no pressure interlock (the controller's governor alone holds the
pressure: a rig without a device interlock).  Per step: overshoot, the peak true pressure
against the controller's ceiling (95 % of safe) and the safe pressure, the final error, and
whether the target is reachable under the ceiling at all (the finger's true static gain times
the ceiling).  A step fails on overshoot > 5 %, a true pressure above the ceiling, or a miss
> 0.5 deg that the controller did not report as unreachable (``FingerController.unreachable``).

The sweep is repeated for each seed (a new set of fingers each), so that one lucky draw
does not pass for the family: the failures are counted per design and per seed.

Usage: python benchmarks/robustness_sweep.py [--draws 6] [--seeds 7 8 9 10]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import math
import sys
from typing import Callable, List

import numpy as np
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.sim.closed_loop import simulate, step_metrics
from spa_gripper.core.sim.plant import FingerTruth, GripperPlant, SensorModel

T_STEP = 0.5
DURATION = 8.0
TARGETS = (math.radians(60.0), math.radians(90.0))


def wide_truth(design, rng: np.random.Generator) -> FingerTruth:
    """One finger drawn from the wider family of this sweep."""
    base = FingerTruth.nominal(design)
    return replace(base, omega_n=base.omega_n * rng.uniform(0.9, 1.1),
                   damping_ratio=rng.uniform(0.35, 0.8),
                   static_gain=design.static_gain * rng.uniform(0.7, 1.3),
                   leak_time_constant=rng.uniform(60.0, 120.0), motor_time_constant=0.04)


def sweep(seed: int, draws: int, pump: SyringePump, sensors: SensorModel,
          progress: Callable[[str], None]) -> List[tuple]:
    """One sweep of fresh fingers (``draws`` per design and target) drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    rows: List[tuple] = []
    for name in DESIGN_NAMES:
        design = load_design(name)
        config = ControllerConfig(design, pump)
        ceiling = config.pressure_ceiling
        for target in TARGETS:
            for _ in range(draws):
                truth = wide_truth(design, rng)
                plant = GripperPlant(design, pump, ('left',), seed=int(rng.integers(1 << 30)),
                                     truths=[truth], sensor_model=sensors,
                                     pressure_limit=math.inf)
                controller = FingerController(config)
                trace = simulate(plant, {'left': controller}, DURATION,
                                 lambda t: 0.0 if t < T_STEP else target)['left']
                m = step_metrics(trace, target, T_STEP)
                reachable = truth.static_gain * ceiling
                rows.append((seed, name, math.degrees(target), truth, m, ceiling,
                             design.safe_pressure, math.degrees(reachable),
                             controller.unreachable))
                progress(f'seed {seed} {name} {math.degrees(target):.0f} deg')
    return rows


def main() -> int:
    """Run the sweeps; print every step and the failures per design and seed."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--draws', type=int, default=6, help='fingers per design and target')
    parser.add_argument('--seeds', type=int, nargs='+', default=[7, 8, 9, 10],
                        help='one sweep of fresh fingers per seed')
    args = parser.parse_args()
    pump = load_pump()
    noise = SensorModel()
    noisy = replace(noise, flex_noise_std=2 * noise.flex_noise_std,
                    pressure_noise_std=2 * noise.pressure_noise_std)
    total = len(args.seeds) * len(DESIGN_NAMES) * len(TARGETS) * args.draws
    done = 0

    def progress(label: str) -> None:
        nonlocal done
        done += 1
        sys.stderr.write(f'\r{done}/{total} {label}   ')

    rows: List[tuple] = []
    for seed in args.seeds:
        rows += sweep(seed, args.draws, pump, noisy, progress)
    sys.stderr.write('\n')
    print(f'robustness sweep: {total} steps ({len(args.seeds)} seeds), wider family (gain '
          '+-30 %, zeta 0.35-0.8, wn +-10 %, motor lag 40 ms, leak 60-120 s, noise x2), no '
          'device interlock')
    print()
    print('| seed | design | target | gain x | zeta | overshoot | peak P / ceiling | '
          'peak P / safe | final error [deg] | reachable [deg] | verdict |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    failures = {(seed, name): [] for seed in args.seeds for name in DESIGN_NAMES}
    for seed, name, target, truth, m, ceiling, safe, reachable, reported in rows:
        design = load_design(name)
        error = math.degrees(m.final) - target
        why = []
        if m.overshoot > 0.05:
            why.append(f'overshoot {100 * m.overshoot:.1f} %')
        if m.peak_pressure > ceiling:
            why.append(f'pressure {100 * m.peak_pressure / safe:.2f} % of safe')
        if abs(error) > 0.5 and reported is None:
            why.append(f'missed by {error:+.1f} deg, unreported' +
                       (' (unreachable)' if reachable < target else ''))
        if why:
            failures[seed, name].append('; '.join(why))
        print(f'| {seed} | {name} | {target:.0f} | {truth.static_gain / design.static_gain:.2f} | '
              f'{truth.damping_ratio:.2f} | {100 * m.overshoot:.1f} % | '
              f'{m.peak_pressure / ceiling:.4f} | {m.peak_pressure / safe:.4f} | '
              f'{error:+.2f} | {reachable:.0f} | {"FAIL: " + "; ".join(why) if why else "ok"} |')
    print()
    per_sweep = len(TARGETS) * args.draws
    for name in DESIGN_NAMES:
        counts = [len(failures[seed, name]) for seed in args.seeds]
        found = [f for seed in args.seeds for f in failures[seed, name]]
        listed = ': ' + ' | '.join(found) if found else ''
        print(f'{name}: {sum(counts)} of {per_sweep * len(args.seeds)} steps failed (per seed '
              + ' / '.join(str(c) for c in counts) + ')' + listed)
    overshoot_max = max(r[4].overshoot for r in rows)
    failed = sum(len(f) for f in failures.values())
    print(f'failed: {failed} of {total} steps')
    print(f'targets (issue 15): overshoot <= 5 % everywhere: '
          f'{"met" if overshoot_max <= 0.05 else "MISSED"} (max {100 * overshoot_max:.1f} %); '
          'true pressure <= ceiling everywhere: '
          f'{"met" if all(r[4].peak_pressure <= r[5] for r in rows) else "MISSED"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
