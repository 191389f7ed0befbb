#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
How long a setpoint's plan takes, the time the controller node's setpoint callback holds its loop.

Per design and target (from rest at 0 deg, and from 45 deg moving at 0.5 rad/s toward the
target), ``FingerController.set_setpoint`` is timed ``--repeats`` times on a controller
at rest: the shaped plan (the default ``reference_profile``) and, as the baseline measured
in the same run, the smooth polynomial plan.  Printed: median and worst per case in ms,
the shaped / smooth ratio, and the worst against the 10 ms control period (a plan longer
than a period holds the next samples' commands: the node reports them as
``late_commands``, which the motor-lag estimate leaves out).

Usage: python benchmarks/plan_time.py [--repeats 7] [--designs design1,design4]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import List

import numpy as np

from spa_gripper.core.control.finger_controller import (
    controller_config_from_values, FingerController)
from spa_gripper.core.control.trajectory import ReferencePoint
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump

TARGETS_DEG = (30.0, 60.0, 90.0)


def plan_times(design_name: str, profile: str, target: float, moving: bool,
               repeats: int) -> List[float]:
    """Time ``repeats`` setpoint plans of one case, s."""
    design, pump = load_design(design_name), load_pump()
    config = controller_config_from_values(design, pump, {'reference_profile': profile})
    controller = FingerController(config)
    start = math.radians(45.0) if moving else 0.0
    controller.step(start, start / design.static_gain, 0.0)   # at rest, held there
    out = []
    for _ in range(repeats):
        if moving:
            # Moving toward the target, as a replan or a new setpoint mid-move sees it.
            controller.reference = ReferencePoint(start, math.copysign(0.5, target - start))
        began = time.perf_counter()
        controller.set_setpoint(target, 0.01)
        out.append(time.perf_counter() - began)
    return out


def main() -> int:
    """Time the plans; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--designs', default=','.join(DESIGN_NAMES))
    args = parser.parse_args()
    designs = [d for d in args.designs.split(',') if d]
    if args.repeats < 1 or any(d not in DESIGN_NAMES for d in designs):
        parser.error(f'--repeats must be >= 1 and designs among {DESIGN_NAMES}')
    period = 0.01
    print(f'setpoint plan time (FingerController.set_setpoint), {args.repeats} repeats per case; '
          'shaped = the default reference_profile, smooth = the polynomial baseline')
    print(f'{"design":<8} {"start":<16} {"target":>6} {"shaped median":>13} {"worst":>6} '
          f'{"smooth median":>13} {"shaped/smooth":>13}')
    worst_all = 0.0
    cases = [(d, moving, t) for d in designs for moving in (False, True) for t in TARGETS_DEG]
    for k, (name, moving, deg) in enumerate(cases):
        sys.stderr.write(f'\r{k}/{len(cases)} {name} {deg:.0f} deg   ')
        sys.stderr.flush()
        target = math.radians(deg)
        shaped = plan_times(name, 'shaped', target, moving, args.repeats)
        smooth = plan_times(name, 'smooth', target, moving, args.repeats)
        worst_all = max(worst_all, max(shaped))
        print(f'{name:<8} {"45 deg, moving" if moving else "rest at 0":<16} {deg:6.0f} '
              f'{1e3 * np.median(shaped):10.1f} ms {1e3 * max(shaped):6.1f} '
              f'{1e3 * np.median(smooth):10.1f} ms {np.median(shaped) / np.median(smooth):13.1f}')
    sys.stderr.write(f'\r{len(cases)}/{len(cases)} done{" " * 20}\n')
    print(f'worst shaped plan {1e3 * worst_all:.1f} ms = {worst_all / period:.2f} control periods '
          f'({"within" if worst_all <= period else "longer than"} one period)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
