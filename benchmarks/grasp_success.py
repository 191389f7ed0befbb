#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Grasp success in simulation: open loop vs independent controllers vs the coordinator.

Every grasp draws both fingers independently from the Design 1 family (true wn
and spread, zeta 0.6 +- 0.1, static gain +- 15 %: mismatched fingers; ``--design``:
another preset, though the grasp defaults were tuned on Design 1 alone) and places
one of the four objects up to ``--offset-mm`` off centre; the same seeds serve
every strategy, and the default grasp once more after a calibration of the free
fingers.  The hold rule (spa_gripper/core/sim/objects.py, fixed before any
tuning) judges the true forces: pushed out, crushed, slipped, held.

Usage: python benchmarks/grasp_success.py [--grasps 200] [--offset-mm 1.0] [--gain-error 0.15]
       [--design design1]
"""

from __future__ import annotations

import argparse
from collections import Counter
import math
import sys
import time

from spa_gripper.core.grasp.coordinator import CoordinatorConfig
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.grasp_trials import (
    percentile, run_grasp, safe_grasp_force, seeded_trials, STRATEGIES, summarize_grasps)
from spa_gripper.core.sim.objects import HoldOutcome, OBJECTS

PAPER = {'open_loop': 0.675, 'coordinated': 0.925}


def main() -> int:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--grasps', type=int, default=200, help='grasps per strategy')
    parser.add_argument('--offset-mm', type=float, default=1.0,
                        help='largest object offset from the centre, mm')
    parser.add_argument('--gain-error', type=float, default=0.15,
                        help="half-width of the fingers' relative static-gain error")
    parser.add_argument('--design', default='design1', choices=DESIGN_NAMES,
                        help='finger preset (config/<name>.yaml); the defaults are tuned on '
                        'design1')
    args = parser.parse_args()
    if args.grasps < 4:
        parser.error('--grasps must be >= 4')
    design, pump = load_design(args.design), load_pump()
    objects = list(OBJECTS.values())
    trials = seeded_trials(objects, args.grasps, 10_000, args.offset_mm)
    results = {s: [] for s in STRATEGIES}
    total = args.grasps * len(STRATEGIES)
    started = time.perf_counter()
    done = 0
    for strategy in STRATEGIES:
        for obj, seed, offset in trials:
            results[strategy].append(run_grasp(design, pump, obj, strategy, seed, offset,
                                               gain_error=args.gain_error))
            done += 1
            if done % 10 == 0 or done == total:
                filled = int(30 * done / total)
                sys.stderr.write(f'\r[{"#" * filled}{"." * (30 - filled)}] {done}/{total} '
                                 f'{strategy:<12}')
                sys.stderr.flush()
    # The default grasp again on the same trials, after a calibration of the free fingers.
    calibrated = []
    for k, (obj, seed, offset) in enumerate(trials):
        calibrated.append(run_grasp(design, pump, obj, 'coordinated', seed, offset,
                                    calibrate=True, gain_error=args.gain_error))
        if (k + 1) % 10 == 0 or k + 1 == len(trials):
            sys.stderr.write(f'\r{" " * 34} {k + 1}/{len(trials)} calibrated      ')
            sys.stderr.flush()
    sys.stderr.write('\n')
    elapsed = time.perf_counter() - started
    total += len(trials)

    print(f'{args.grasps} seeded grasps per strategy over {len(objects)} objects '
          f'({", ".join(o.name for o in objects)}), {design.name} fingers drawn independently, '
          f'object offset uniform within +-{args.offset_mm:g} mm.')
    print('contact dt = |t_contact,left - t_contact,right| (true contact, plant); sync = peak '
          '|theta_left - theta_right| before the first contact; holding = time to HOLDING.\n')
    header = (f'{"strategy":<12} {"success":>8} {"paper":>6} {"contact dt p50/p95 [ms]":>24} '
              f'{"sync p50/max [deg]":>19} {"holding p50 [s]":>16}  outcomes')
    print(header)
    print('-' * len(header))
    figures = {}
    for strategy in STRATEGIES:
        s = summarize_grasps(results[strategy])
        figures[strategy] = s
        outcomes = Counter(r.outcome for r in results[strategy])
        paper = PAPER.get(strategy)
        paper_txt = f'{100 * paper:5.1f}%' if paper is not None else '     -'
        holding = f'{s["holding_p50"]:.2f}' if math.isfinite(s['holding_p50']) else '-'
        print(f'{strategy:<12} {100 * s["success"]:7.1f}% {paper_txt:>6} '
              f'{1e3 * s["contact_dt_p50"]:11.0f} / {1e3 * s["contact_dt_p95"]:<10.0f} '
              f'{math.degrees(s["sync_p50"]):8.2f} / {math.degrees(s["sync_max"]):<8.2f} '
              f'{holding:>16}  {dict(outcomes)}')
    print('\nper object, success %:')
    for obj in objects:
        row = []
        for strategy in STRATEGIES:
            rs = [r for r in results[strategy] if r.object_name == obj.name]
            row.append(f'{strategy} {100 * sum(r.success for r in rs) / len(rs):5.1f}')
        print(f'  {obj.name:<11} ' + '   '.join(row))
    print("\nforce_limited (the object's safe force, safe_grasp_force): true settled force per "
          'finger against the request, peak force against the crush force:')
    for obj in objects:
        rs = [r for r in results['force_limited'] if r.object_name == obj.name]
        request = safe_grasp_force(obj)
        settled = [f for r in rs for f in r.settled_forces]
        errors = [abs(f - request) / request for f in settled]
        peak = max(r.peak_force for r in rs)
        crushed = sum(r.outcome == HoldOutcome.CRUSHED for r in rs)
        print(f'  {obj.name:<11} request {request:4.2f} N: settled {min(settled):.2f}-'
              f'{max(settled):.2f} N, |error| p50 {100 * percentile(errors, 50):4.1f} % max '
              f'{100 * max(errors):4.1f} %; peak {peak:.2f} N (crush {obj.crush_force:g} N), '
              f'crushed {crushed}/{len(rs)}')
    print('\nthe default grasp (coordinated: Trigger, or an action without max_effort) per '
          'object, design gains vs calibrated first (calibrate, then calibrated_grasp_force and '
          'calibrated_approach_speed): detection = true contact to the coordinator declaring '
          'it, per finger; peak and settled = the true force against the crush force; slide = '
          "the object's largest movement from where it was at HOLDING through the hold and "
          'lift; force error = |true settled - calibrated_grasp_force| / it (calibrated: the '
          'target; design gains hold by the squeeze rule, no target); estimate error = '
          '|reported - true| / true, settled.')
    target = CoordinatorConfig(design, pump).calibrated_grasp_force
    head = (f'  {"object":<11} {"gains":<10} {"detection p50/p95 [ms]":>22} '
            f'{"peak/crush max [%]":>18} {"settled/crush max [%]":>21} '
            f'{"force err p95 [%]":>17} {"estimate err p95 [%]":>20} '
            f'{"slide p95/max [mm]":>18} {"HOLDING p50 [s]":>15}  outcomes')
    print(head)
    for obj in objects:
        for label, rs in (('design', results['coordinated']), ('calibrated', calibrated)):
            rs = [r for r in rs if r.object_name == obj.name]
            delays = [d for r in rs for d in r.detection_delays]
            crush = obj.crush_force
            peak = max(r.peak_force for r in rs) / crush
            settled = max((max(r.settled_forces) for r in rs if r.settled_forces),
                          default=math.nan) / crush
            slides = [1e3 * r.hold_slide for r in rs]
            holding = percentile([r.time_to_holding for r in rs], 50)
            true = [f for r in rs for f in r.settled_forces]
            force_error = f'{100 * percentile([abs(f / target - 1) for f in true], 95):17.1f}' \
                if label == 'calibrated' else f'{"-":>17}'
            estimate_error = percentile([abs(e / f - 1) for r in rs for e, f in
                                         zip(r.settled_estimates, r.settled_forces)], 95)
            print(f'  {obj.name:<11} {label:<10} {1e3 * percentile(delays, 50):10.0f} / '
                  f'{1e3 * percentile(delays, 95):<9.0f} {100 * peak:18.0f} '
                  f'{100 * settled:21.0f} {force_error} {100 * estimate_error:20.1f} '
                  f'{percentile(slides, 95):9.2f} / '
                  f'{percentile(slides, 100):<6.2f} {holding:15.2f}  '
                  f'{dict(Counter(r.outcome for r in rs))}')
    c, b = figures['coordinated'], figures['independent']
    print('\nTargets (coordinator): success >= 97 %: '
          f'{100 * c["success"]:.1f} % {"met" if c["success"] >= 0.97 else "MISSED"}; '
          f'contact dt p95 <= 50 ms: {1e3 * c["contact_dt_p95"]:.0f} ms '
          f'{"met" if c["contact_dt_p95"] <= 0.05 else "MISSED"}; '
          f'sync error below independent: p50 {math.degrees(c["sync_p50"]):.2f} vs '
          f'{math.degrees(b["sync_p50"]):.2f} deg '
          f'{"met" if c["sync_p50"] < b["sync_p50"] else "MISSED"}')
    print(f'{total} grasps simulated in {elapsed:.1f} s wall time.')
    return 0


if __name__ == '__main__':
    sys.exit(main())
