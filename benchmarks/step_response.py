#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Table III in simulation: a step to 90 deg, 10 seeded trials per design, three controllers.

For every design of Table II and every trial a finger is drawn from the design's
family (true wn and spread, zeta 0.6 +- 0.1, static gain +- 15 %), and the same
finger is driven by (a) open loop (a pressure step to the static pressure),
(b) the paper's LQR (canonical state, Q = p diag(1, 0.1, 0), R = 1), and (c) the
production LQI.  Printed per controller: mean +- std of the final angle, the
10-90 % rise time, the 2 % settling time, the overshoot and the peak pressure,
and the ratio of the settling time to the time-optimal 2 % settling time of that
finger under the pump's real limits (pressure ceiling, stroke, motor speed, the
isothermal rate ``dP/dt = K p**2 omega``: successive LPs, each solution feasible,
replayed on the plant; ``spa_gripper.core.control.time_optimal``), with the
relaxation's lower bound beside it.  A PNG of the step and square-wave responses
(the paper's Fig. 9) is written.

Usage: python benchmarks/step_response.py [--trials 10] [--p 2000] [--out DIR]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
import time

import numpy as np

from spa_gripper.core.control.baselines import OpenLoopController, PaperLqrController
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.time_optimal import PumpLimits, time_optimal_step
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.closed_loop import mean_and_std, simulate, step_metrics
from spa_gripper.core.sim.plant import GripperPlant

PAPER_TABLE_III = {'design1': (91.1, 1.13), 'design2': (92.1, 4.09),
                   'design3': (91.9, 2.23), 'design4': (90.5, 0.76)}
T_STEP = 0.5
DURATION = 7.0


def _controllers(config: ControllerConfig, p: float) -> dict:
    return {
        'open loop': lambda: OpenLoopController(config),
        f'paper LQR (p={p:g})': lambda: PaperLqrController(config, p),
        'production LQI': lambda: FingerController(config),
    }


def _bar(done: int, total: int, label: str) -> None:
    width = 30
    filled = int(width * done / total)
    sys.stderr.write(f'\r[{"#" * filled}{"." * (width - filled)}] {done}/{total} {label:<24}')
    sys.stderr.flush()


def run(trials: int, p: float, out: Path) -> int:
    """Run the benchmark and print the table; return a process exit code."""
    pump = load_pump()
    target = math.pi / 2
    total = len(DESIGN_NAMES) * trials
    done = 0
    started = time.perf_counter()
    rows = []
    examples = {}
    for name in DESIGN_NAMES:
        design = load_design(name)
        config = ControllerConfig(design, pump)
        limits = PumpLimits(pump, design.chamber_volume, design.safe_pressure)
        results = {label: [] for label in _controllers(config, p)}
        bounds = []
        for trial in range(trials):
            _bar(done, total, f'{name} trial {trial + 1}')
            for label, make in _controllers(config, p).items():
                plant = GripperPlant(design, pump, ('left',), seed=1000 + trial)
                trace = simulate(plant, {'left': make()}, DURATION,
                                 lambda t: 0.0 if t < T_STEP else target)['left']
                results[label].append(step_metrics(trace, target, T_STEP))
                if trial == 0:
                    examples[(name, label)] = trace
            truth = plant.fingers[0].truth
            bending = BendingModel(truth.omega_n, truth.damping_ratio, truth.static_gain)
            bounds.append(time_optimal_step(bending, target, limits))
            done += 1
        _bar(done, total, f'{name} done')
        rows.append((name, results, bounds))
    sys.stderr.write('\n')
    elapsed = time.perf_counter() - started

    print(f'Table III in simulation: step 0 -> 90 deg, {trials} seeded trials per design '
          f'(truth drawn from the family), {DURATION - T_STEP:.1f} s after the step.')
    print('final = mean true angle over the last 0.5 s; rise = 10-90 %; settling = 2 % band '
          '(last entry into 90 deg +- 2 %);')
    print('bound = time-optimal 2 % settling of the same finger under the safe pressure, the '
          'stroke, the motor speed and the isothermal')
    print('pump rate (successive LPs, scipy HiGHS; [lower bound of the chord relaxation]; '
          'plant = the optimum replayed open loop on the plant);')
    print('ratio = settling / bound, mean over trials.\n')
    header = (f'{"design":<8} {"controller":<20} {"final [deg]":>14} {"|err| [deg]":>12} '
              f'{"rise [s]":>12} {"settling [s]":>13} {"overshoot":>10} {"peak P [kPa]":>13} '
              f'{"ratio":>6}')
    print(header)
    print('-' * len(header))
    verdict = []
    for name, results, steps in rows:
        b = np.array([s.settling_time for s in steps])
        relaxed = np.array([s.relaxed_settling_time for s in steps])
        replayed = np.array([s.plant_settling_time for s in steps])
        assert all(s.feasible for s in steps), 'a bound trajectory broke the motor limit
        paper_mean, paper_std = PAPER_TABLE_III[name]
        settle_by_label = {}
        for label, metrics in results.items():
            finals = [math.degrees(m.final) for m in metrics]
            errors = [abs(f - 90.0) for f in finals]
            settle = [m.settling_time for m in metrics]
            ratio = [s / bb for s, bb in zip(settle, b)]
            fm, fs = mean_and_std(finals)
            em, es = mean_and_std(errors)
            rm, rs = mean_and_std([m.rise_time for m in metrics])
            sm, ss = mean_and_std(settle)
            unsettled = sum(1 for s in settle if not math.isfinite(s))
            om = max(m.overshoot for m in metrics)
            pm = max(m.peak_pressure for m in metrics) / 1e3
            qm = mean_and_std(ratio)[0]
            settle_txt = f'{sm:5.2f}+-{ss:4.2f}' if unsettled == 0 else \
                f'{unsettled}/{len(settle)} never'
            print(f'{name:<8} {label:<20} {fm:7.2f}+-{fs:4.2f} {em:5.2f}+-{es:4.2f} '
                  f'{rm:5.2f}+-{rs:4.2f} {settle_txt:>13} {100 * om:9.1f}% {pm:13.1f} '
                  f'{qm:6.2f}')
            settle_by_label[label] = (sm, unsettled, em, es, om, qm)
        print(f'{name:<8} {"time-optimal bound":<20} {"":>14} {"":>12} {"":>12} '
              f'{b.mean():5.2f}+-{b.std():4.2f}  [{relaxed.mean():.2f}, plant '
              f'{replayed.mean():.2f}]')
        print(f'{name:<8} {"paper (hardware)":<20} {paper_mean:7.2f}+-{paper_std:4.2f}')
        print()
        prod = settle_by_label['production LQI']
        paper = settle_by_label[f'paper LQR (p={p:g})']
        verdict.append((name, prod, paper))
    print('Targets for the production LQI (simulation): mean |err| <= 0.3 deg, std <= 0.3 deg, '
          'overshoot <= 2 %, settling <= 1.25 x bound, faster than the paper LQR.')
    for name, prod, paper in verdict:
        sm, unsettled, em, es, om, qm = prod
        faster = unsettled == 0 and (paper[1] > 0 or sm < paper[0])
        checks = [f'|err| {em:.2f}{"<=" if em <= 0.3 else ">"}0.3',
                  f'std {es:.2f}{"<=" if es <= 0.3 else ">"}0.3',
                  f'overshoot {100 * om:.1f}%{"<=" if om <= 0.02 else ">"}2%',
                  f'settling/bound {qm:.2f}{"<=" if qm <= 1.25 else ">"}1.25',
                  'faster than paper LQR' if faster else 'NOT faster than paper LQR']
        print(f'  {name}: ' + '; '.join(checks))
    print(f'\n{total * 3} simulations of {DURATION:.0f} s in {elapsed:.1f} s wall time.')
    _square_wave_table(pump, p)
    _figure(examples, pump, out, p)
    return 0


SQUARE_HIGH = math.radians(60.0)
SQUARE_HALF_PERIOD = 2.0
SQUARE_EDGES = 6


def _square(t: float) -> float:
    return SQUARE_HIGH if (t // SQUARE_HALF_PERIOD) % 2 == 0 else 0.0


def _square_wave_table(pump, p: float) -> None:
    """
    The paper's Fig. 9 as numbers: a 0-60 deg square wave, 4 s period, one finger per design.

    Per edge: the 2 % settling time (into 60 deg +- 1.2 deg of the new level, within the half
    period; '-' if never), the overshoot past the new level (% of the 60 deg span) and the
    tracking error at the end of the half period (deg).
    """
    print("\nsquare wave 0 -> 60 deg, 4 s period (the paper's Fig. 9), seed 1000, "
          f'{SQUARE_EDGES} edges: per edge settling [s] / overshoot [% of span] / end error '
          '[deg]')
    band = 0.02 * SQUARE_HIGH
    for name in DESIGN_NAMES:
        design = load_design(name)
        config = ControllerConfig(design, pump)
        for label, make in _controllers(config, p).items():
            plant = GripperPlant(design, pump, ('left',), seed=1000)
            trace = simulate(plant, {'left': make()}, SQUARE_EDGES * SQUARE_HALF_PERIOD,
                             _square)['left']
            cells = []
            for k in range(SQUARE_EDGES):
                t0 = k * SQUARE_HALF_PERIOD
                sel = (trace.time >= t0) & (trace.time < t0 + SQUARE_HALF_PERIOD)
                t, y = trace.time[sel] - t0, trace.theta[sel]
                level = _square(t0)
                outside = np.nonzero(np.abs(y - level) > band)[0]
                settle = 0.0 if not outside.size else (
                    float(t[outside[-1] + 1]) if outside[-1] + 1 < t.size else math.inf)
                rising = level > 0.0
                past = (np.max(y) - level) if rising else (level - np.min(y))
                overshoot = max(0.0, float(past)) / SQUARE_HIGH
                end = math.degrees(float(np.mean(y[-10:])) - level)
                cells.append(f'{settle:.2f}' if math.isfinite(settle) else '-')
                cells[-1] += f' / {100 * overshoot:.1f} / {end:+.2f}'
            print(f'  {name:<8} {label:<20} ' + ' | '.join(cells))


def _figure(examples: dict, pump, out: Path, p: float) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    for ax, name in zip(axes[0], ('design1', 'design4')):
        for (n, label), trace in examples.items():
            if n == name:
                ax.plot(trace.time - T_STEP, np.degrees(trace.theta), label=label)
        ax.axhline(90.0, color='k', lw=0.6, ls='--')
        ax.axhspan(88.2, 91.8, color='0.9')
        ax.set(title=f'{name}: step to 90 deg (simulation)', xlabel='time [s]',
               ylabel='bending angle [deg]', xlim=(-0.2, DURATION - T_STEP))
        ax.legend(loc='lower right')
    hi = math.radians(60.0)
    for ax, name in zip(axes[1], ('design1', 'design4')):
        design = load_design(name)
        config = ControllerConfig(design, pump)
        for label, make in _controllers(config, p).items():
            plant = GripperPlant(design, pump, ('left',), seed=1000)
            trace = simulate(plant, {'left': make()}, 12.0,
                             lambda t: hi if (t // 2.0) % 2 == 0 else 0.0)['left']
            ax.plot(trace.time, np.degrees(trace.theta), label=label)
        ax.plot(trace.time, np.degrees(trace.reference), 'k--', lw=0.8, label='setpoint')
        ax.set(title=f'{name}: square wave 0-60 deg, 4 s period', xlabel='time [s]',
               ylabel='bending angle [deg]')
        ax.legend(loc='upper right', fontsize=8)
    fig.tight_layout()
    path = out / 'step_response.png'
    fig.savefig(path, dpi=110)
    print(f'figure: {path}')


def main() -> int:
    """Parse the arguments and run."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--trials', type=int, default=10)
    parser.add_argument('--p', type=float, default=2000.0, help='paper LQR weight p')
    parser.add_argument('--out', type=Path, default=Path(__file__).parent / 'out')
    args = parser.parse_args()
    if args.trials < 1:
        parser.error('--trials must be >= 1')
    return run(args.trials, args.p, args.out)


if __name__ == '__main__':
    sys.exit(main())
