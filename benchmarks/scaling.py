#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
How the per-step cost grows with the number of fingers and with the control rate.

In one process, as a plant process and a controller process would run them:

* fingers 2, 4, 8, 16: one :class:`~spa_gripper.core.sim.plant.GripperPlant` with N fingers
  (cost of one 10 ms simulation step: advance + sensor sampling) and N
  :class:`~spa_gripper.core.control.finger_controller.FingerController` (cost of one control
  step of all N, tracking a move);
* control rate 100, 500, 1000 Hz: one finger's control step and simulation step at that
  period, and their cost per simulated second.

Each figure is the best of ``--repeats`` timed runs of ``--steps`` steps (the machine is
shared).  Linearity: a least-squares line through cost against N and its R^2; "linear"
when the cost per finger at 16 fingers is within 30 % of that at 2.

Usage: python benchmarks/scaling.py [--steps 2000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Callable, List

import numpy as np

from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.model.presets import load_design, load_pump
from spa_gripper.core.sim.plant import GripperPlant


def best_per_step(run: Callable[[int], None], steps: int, repeats: int) -> float:
    """Best time per step, s, of ``repeats`` runs of ``steps`` steps."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(steps)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


def linearity(counts: List[int], costs: List[float]) -> str:
    """Describe how ``costs`` grow with ``counts``: the fitted line, R^2, per-unit drift."""
    slope, intercept = np.polyfit(counts, costs, 1)
    fitted = np.polyval([slope, intercept], counts)
    ss_res = float(np.sum((np.array(costs) - fitted) ** 2))
    ss_tot = float(np.sum((np.array(costs) - np.mean(costs)) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    per_first = costs[0] / counts[0]
    per_last = costs[-1] / counts[-1]
    drift = per_last / per_first - 1.0
    # Linear: the cost per finger does not grow with the count (within timing noise).
    verdict = 'linear' if abs(drift) <= 0.3 else f'not linear ({100 * drift:+.0f} % per finger)'
    return (f'{verdict}: {slope * 1e6:.2f} us per finger + {intercept * 1e6:.2f} us, '
            f'R^2 {r2:.4f}; per finger {per_first * 1e6:.2f} us at {counts[0]}, '
            f'{per_last * 1e6:.2f} us at {counts[-1]}')


def main() -> int:
    """Print the two tables."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--steps', type=int, default=2000)
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args()
    design, pump = load_design('design1'), load_pump()
    config = ControllerConfig(design, pump)
    counts = [2, 4, 8, 16]
    plant_costs, control_costs = [], []
    print('per-step cost against the number of fingers (one process each, 100 Hz, 1 ms '
          'plant sub-steps)')
    print(f'{"fingers":>8} {"sim step [us]":>14} {"per finger":>11} {"control step [us]":>18} '
          f'{"per finger":>11}')
    for n in counts:
        names = [f'f{i}' for i in range(n)]
        plant = GripperPlant(design, pump, names, seed=1)
        controllers = [FingerController(config) for _ in names]
        for c in controllers:
            c.step(0.0, 0.0, 0.0)
            c.set_setpoint(math.radians(60.0), 0.0)
        clock = {'t': 0.0}

        def sim(steps: int) -> None:
            for _ in range(steps):
                for name in names:
                    plant.set_command(name, 5.0)
                plant.advance(0.01)
                plant.measure()

        def control(steps: int) -> None:
            t = clock['t']
            for _ in range(steps):
                t += 0.01
                for c in controllers:
                    c.step(0.5, 30e3, t)
            clock['t'] = t

        sim_cost = best_per_step(sim, max(200, args.steps // n), args.repeats)
        ctrl_cost = best_per_step(control, max(200, args.steps // n), args.repeats)
        plant_costs.append(sim_cost)
        control_costs.append(ctrl_cost)
        print(f'{n:8d} {sim_cost * 1e6:14.1f} {sim_cost / n * 1e6:11.2f} '
              f'{ctrl_cost * 1e6:18.1f} {ctrl_cost / n * 1e6:11.2f}')
    print(f'simulation: {linearity(counts, plant_costs)}')
    print(f'control:    {linearity(counts, control_costs)}')

    print('\nper-step cost against the control rate (one finger)')
    print(f'{"rate [Hz]":>9} {"control step [us]":>18} {"per sim. second [ms]":>21} '
          f'{"sim step [us]":>14} {"per sim. second [ms]":>21}')
    for rate in (100.0, 500.0, 1000.0):
        dt = 1.0 / rate
        controller = FingerController(ControllerConfig(design, pump, control_rate=rate))
        controller.step(0.0, 0.0, 0.0)
        controller.set_setpoint(math.radians(60.0), 0.0)
        plant = GripperPlant(design, pump, ('left',), seed=1)
        clock = {'t': 0.0}

        def control_one(steps: int) -> None:
            t = clock['t']
            for _ in range(steps):
                t += dt
                controller.step(0.5, 30e3, t)
            clock['t'] = t

        def sim_one(steps: int) -> None:
            for _ in range(steps):
                plant.set_command('left', 5.0)
                plant.advance(dt)
                plant.measure()

        c_cost = best_per_step(control_one, args.steps, args.repeats)
        s_cost = best_per_step(sim_one, args.steps, args.repeats)
        print(f'{rate:9.0f} {c_cost * 1e6:18.1f} {c_cost * rate * 1e3:21.2f} '
              f'{s_cost * 1e6:14.1f} {s_cost * rate * 1e3:21.2f}')
    print('(a control step costs the same at every rate, so its cost per simulated second grows '
          'linearly with the rate; the plant integrates 1 ms sub-steps whatever the rate, but '
          'each step also samples the sensors and pays the call overhead, which then dominate)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
