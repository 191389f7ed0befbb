#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Profile the per-step hot paths with pyinstrument and check what they must not contain.

Profiled: (1) the controller's per-sample path (``FingerController.step`` tracking a
move, with the setpoint planning outside the timed loop), (2) the plant's simulation
step (``GripperPlant.advance`` + ``measure``), (3) one coordinated grasp of the
Monte Carlo benchmark.  Printed: pyinstrument's flat profile (self time per function)
of each, and a check that no Riccati solve, matrix inversion, matrix exponential or
linear solve runs in paths (1) and (2) (those belong to design time and construction).

Usage: python benchmarks/profile_hot_paths.py [--steps 20000]
"""

from __future__ import annotations

import argparse
import math
import sys
from unittest import mock

import numpy as np
from pyinstrument import Profiler
import scipy.linalg

from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.model.presets import load_design, load_pump
from spa_gripper.core.sim.grasp_trials import run_grasp
from spa_gripper.core.sim.objects import OBJECTS
from spa_gripper.core.sim.plant import GripperPlant

FORBIDDEN = {
    'numpy.linalg.inv': (np.linalg, 'inv'), 'numpy.linalg.solve': (np.linalg, 'solve'),
    'numpy.linalg.pinv': (np.linalg, 'pinv'), 'scipy.linalg.expm': (scipy.linalg, 'expm'),
    'scipy.linalg.solve_discrete_are': (scipy.linalg, 'solve_discrete_are'),
    'scipy.linalg.solve_continuous_are': (scipy.linalg, 'solve_continuous_are'),
}


def profile(label: str, work) -> None:
    """Run ``work`` under pyinstrument and print the flat profile (top self times)."""
    profiler = Profiler(interval=0.0005)
    profiler.start()
    work()
    profiler.stop()
    text = profiler.output_text(flat=True, show_all=False, time='percent_of_total')
    lines = [ln for ln in text.splitlines() if ln.strip()]
    print(f'--- {label}')
    print('\n'.join(lines[:14]))


def forbidden_calls(work) -> dict:
    """Count calls of the forbidden heavy routines while ``work`` runs."""
    counts = dict.fromkeys(FORBIDDEN, 0)
    patches = []
    for name, (module, attr) in FORBIDDEN.items():
        original = getattr(module, attr)

        def counting(*args, _name=name, _original=original, **kwargs):
            counts[_name] += 1
            return _original(*args, **kwargs)
        patches.append(mock.patch.object(module, attr, counting))
    for p in patches:
        p.start()
    try:
        work()
    finally:
        for p in patches:
            p.stop()
    return counts


def main() -> int:
    """Profile the three paths and check the two per-step ones."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--steps', type=int, default=20000)
    args = parser.parse_args()
    design, pump = load_design('design1'), load_pump()
    controller = FingerController(ControllerConfig(design, pump))
    controller.step(0.0, 0.0, 0.0)
    controller.set_setpoint(math.radians(60.0), 0.0)
    plant = GripperPlant(design, pump, ('left', 'right'), seed=1)

    def control_steps() -> None:
        for k in range(1, args.steps):
            controller.step(0.5 + 1e-5 * k, 30e3, 0.01 * k)

    def sim_steps() -> None:
        for _ in range(args.steps // 4):
            plant.set_command('left', 5.0)
            plant.set_command('right', -5.0)
            plant.advance(0.01)
            plant.measure()

    def grasp() -> None:
        run_grasp(design, pump, OBJECTS['tomato'], 'coordinated', seed=3, offset=5e-4)

    profile(f'controller step x {args.steps}', control_steps)
    profile(f'plant step (2 fingers) x {args.steps // 4}', sim_steps)
    profile('one coordinated grasp (Monte Carlo unit)', grasp)
    failures = 0
    for label, work in (('controller step', control_steps), ('plant step', sim_steps)):
        counts = forbidden_calls(work)
        used = {k: v for k, v in counts.items() if v}
        failures += bool(used)
        print(f'{label}: heavy linear algebra in the per-step path: '
              f'{used if used else "none (met)"}')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
