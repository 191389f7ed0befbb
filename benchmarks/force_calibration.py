#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Settled contact-force error of force-limited grasps, with and without the calibration move.

Each grasp draws both fingers from a Design's family (static gain off the
design's by U(-+gain_error): the +-15 % family of grasp_success.py and a wider
+-30 % one), asks for the object's safe force (``safe_grasp_force``) and
compares the plant's *true* contact force at the end of the hold (after the
lift) with the request.  The same seeds run twice: with the design's nominal
gain (the baseline) and after ``Coordinator.calibrate`` on the free fingers
(the object is placed once it is done).  Calibrations the coordinator refuses
are counted; their grasps run with the gains kept.

Usage: python benchmarks/force_calibration.py [--grasps 200] [--design design1]
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from spa_gripper.core.model.presets import load_design, load_pump
from spa_gripper.core.sim.grasp_trials import (
    percentile, run_grasp, safe_grasp_force, seeded_trials)
from spa_gripper.core.sim.objects import OBJECTS

FAMILIES = (0.15, 0.30)
"""Half-widths of the static-gain error the fingers are drawn with."""


def main() -> int:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--grasps', type=int, default=200,
                        help='grasps per family and arm (nominal, calibrated)')
    parser.add_argument('--design', default='design1', help='preset design name')
    parser.add_argument('--offset-mm', type=float, default=1.0,
                        help='largest object offset from the centre, mm')
    parser.add_argument('--lift', type=float, default=1.5,
                        help='lift duration, s (the settled force is read at its end)')
    args = parser.parse_args()
    if args.grasps < len(OBJECTS):
        parser.error(f'--grasps must be >= {len(OBJECTS)}')
    design, pump = load_design(args.design), load_pump()
    objects = list(OBJECTS.values())
    trials = seeded_trials(objects, args.grasps, 20_000, args.offset_mm)
    total = len(FAMILIES) * 2 * len(trials)
    done = 0
    started = time.perf_counter()
    rows = {}
    for family in FAMILIES:
        for calibrate in (False, True):
            for obj, seed, offset in trials:
                r = run_grasp(design, pump, obj, 'force_limited', seed, offset,
                              calibrate=calibrate, gain_error=family,
                              lift_duration=args.lift)
                request = safe_grasp_force(obj)
                entry = rows.setdefault((family, calibrate, obj.name),
                                        {'errors': [], 'outcomes': [], 'refused': 0})
                entry['errors'] += [abs(f - request) / request for f in r.settled_forces]
                entry['outcomes'].append(r.outcome)
                entry['refused'] += r.calibration.startswith('calibration refused')
                done += 1
                if done % 10 == 0 or done == total:
                    filled = int(30 * done / total)
                    sys.stderr.write(f'\r[{"#" * filled}{"." * (30 - filled)}] {done}/{total}')
                    sys.stderr.flush()
    sys.stderr.write('\n')
    elapsed = time.perf_counter() - started
    print(f'{args.grasps} seeded force-limited grasps per family and arm, {args.design} '
          f'fingers drawn independently, offsets within +-{args.offset_mm:g} mm, lift '
          f'{args.lift:g} s; error = |true force at the end of the lift - request| / '
          'request, per finger.\n')
    header = (f'{"object":<11} {"gain family":>11} {"nominal p50/p95/max [%]":>24} '
              f'{"calibrated p50/p95/max [%]":>27} {"p95 ratio":>9}  held (nom/cal)')
    print(header)
    print('-' * len(header))
    for obj in objects:
        for family in FAMILIES:
            nominal = rows[(family, False, obj.name)]
            calibrated = rows[(family, True, obj.name)]
            figures = []
            for entry in (nominal, calibrated):
                e = entry['errors']
                figures.append(tuple(100 * percentile(e, q) for q in (50, 95, 100)))
            ratio = figures[1][1] / figures[0][1] if figures[0][1] > 0 else math.nan
            held = [f'{sum(o == "held" for o in e["outcomes"])}/{len(e["outcomes"])}'
                    for e in (nominal, calibrated)]
            print(f'{obj.name:<11} {"+-" + format(100 * family, ".0f") + " %":>11} '
                  f'{"%5.1f / %5.1f / %5.1f" % figures[0]:>24} '
                  f'{"%5.1f / %5.1f / %5.1f" % figures[1]:>27} {ratio:9.2f}  '
                  f'{held[0]} / {held[1]}')
    refused = sum(v['refused'] for (f, c, n), v in rows.items() if c)
    print(f'\ncalibrations refused: {refused} of {len(FAMILIES) * len(trials)}; '
          f'{elapsed:.0f} s in all')
    return 0


if __name__ == '__main__':
    sys.exit(main())
