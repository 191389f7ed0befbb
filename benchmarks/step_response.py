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

Usage: python benchmarks/step_response.py [--trials 10] [--p 2000] [--out DIR] [--command-delay S]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
import time

import numpy as np

from spa_gripper.core.control.finger_controller import ControllerConfig
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.step_trials import (
    controller_factories, paper_lqr_label, PRODUCTION, PRODUCTION_SLOW_MOTOR,
    PRODUCTION_SMOOTH,
    run_square_wave, run_step_trials,
    SQUARE_HALF_PERIOD, STEP_DURATION, STEP_TIME)

PAPER_TABLE_III = {'design1': (91.1, 1.13), 'design2': (92.1, 4.09),
                   'design3': (91.9, 2.23), 'design4': (90.5, 0.76)}
T_STEP = STEP_TIME
DURATION = STEP_DURATION
SQUARE_EDGES = 6


def _bar(done: int, total: int, label: str) -> None:
    width = 30
    filled = int(width * done / total)
    sys.stderr.write(f'\r[{"#" * filled}{"." * (width - filled)}] {done}/{total} {label:<24}')
    sys.stderr.flush()


def run(trials: int, p: float, out: Path, command_delay: float = 0.0) -> int:
    """Run the benchmark and print the table; return a process exit code."""
    pump = load_pump()
    total = len(DESIGN_NAMES) * trials
    started = time.perf_counter()
    rows = []
    examples = {}
    for index, name in enumerate(DESIGN_NAMES):
        design = load_design(name)
        _bar(index * trials, total, f'{name} trial 1')
        result = run_step_trials(design, pump, trials, p, progress=lambda k, i=index, n=name: _bar(
            i * trials + k + 1, total, f'{n} trial {k + 1}'), command_delay=command_delay)
        for label, trace in result.examples.items():
            examples[(name, label)] = trace
        rows.append(result)
    sys.stderr.write('\n')
    elapsed = time.perf_counter() - started

    print(f'Table III in simulation: step 0 -> 90 deg, {trials} seeded trials per design '
          f'(truth drawn from the family), {DURATION - T_STEP:.1f} s after the step.')
    print('final = mean true angle over the last 0.5 s; rise = 10-90 %; settling = 2 % band '
          '(last entry into 90 deg +- 2 %);')
    if command_delay > 0.0:
        print(f'every command takes effect {1e3 * command_delay:g} ms after its sample (the live '
              "loop's latency; sim_plant reports it as command_latency_*);")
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
    for result in rows:
        name = result.name
        b = np.array([s.settling_time for s in result.bounds])
        relaxed = np.array([s.relaxed_settling_time for s in result.bounds])
        replayed = np.array(result.replayed)
        assert all(s.feasible for s in result.bounds), 'a bound trajectory broke the motor limit'
        paper_mean, paper_std = PAPER_TABLE_III[name]
        summaries = {}
        for label in result.metrics:
            s = summaries[label] = result.summary(label)
            unsettled = int(s['unsettled'])
            settle_txt = f'{s["settling_mean"]:5.2f}+-{s["settling_std"]:4.2f}' \
                if unsettled == 0 else f'{unsettled}/{trials} never'
            print(f'{name:<8} {label:<20} {s["final_mean"]:7.2f}+-{s["final_std"]:4.2f} '
                  f'{s["error_mean"]:5.2f}+-{s["error_std"]:4.2f} '
                  f'{s["rise_mean"]:5.2f}+-{s["rise_std"]:4.2f} {settle_txt:>13} '
                  f'{100 * s["overshoot_max"]:9.1f}% {s["peak_pressure_max"] / 1e3:13.1f} '
                  f'{s["ratio_mean"]:6.2f}')
        print(f'{name:<8} {"time-optimal bound":<20} {"":>14} {"":>12} {"":>12} '
              f'{b.mean():5.2f}+-{b.std():4.2f}  [{relaxed.mean():.2f}, plant '
              f'{replayed.mean():.2f}]')
        print(f'{name:<8} {"paper (hardware)":<20} {paper_mean:7.2f}+-{paper_std:4.2f}')
        print()
        for label in (PRODUCTION, PRODUCTION_SLOW_MOTOR, PRODUCTION_SMOOTH):
            verdict.append((f'{name} {label}', summaries[label],
                            summaries[paper_lqr_label(p)]))
    print('Targets for the production LQI (simulation): mean |err| <= 0.3 deg, std <= 0.3 deg, '
          'overshoot <= 2 %, settling <= 1.25 x bound, faster than the paper LQR.')
    for name, prod, paper in verdict:
        em, es, om, qm = (prod['error_mean'], prod['error_std'], prod['overshoot_max'],
                          prod['ratio_mean'])
        faster = prod['unsettled'] == 0 and (paper['unsettled'] > 0
                                             or prod['settling_mean'] < paper['settling_mean'])
        checks = [f'|err| {em:.2f}{"<=" if em <= 0.3 else ">"}0.3',
                  f'std {es:.2f}{"<=" if es <= 0.3 else ">"}0.3',
                  f'overshoot {100 * om:.1f}%{"<=" if om <= 0.02 else ">"}2%',
                  f'settling/bound {qm:.2f}{"<=" if qm <= 1.25 else ">"}1.25',
                  'faster than paper LQR' if faster else 'NOT faster than paper LQR']
        print(f'  {name}: ' + '; '.join(checks))
    print(f'\n{total * len(rows[0].metrics)} simulations of {DURATION:.0f} s and {total} bounds '
          f'in {elapsed:.1f} s wall time.')
    _square_wave_table(pump, p, command_delay)
    _figure(examples, pump, out, p)
    return 0


def _square_wave_table(pump, p: float, command_delay: float = 0.0) -> None:
    """The paper's Fig. 9 as numbers (see step_trials.run_square_wave)."""
    print("\nsquare wave 0 -> 60 deg, 4 s period (the paper's Fig. 9), seed 1000, "
          f'{SQUARE_EDGES} edges: per edge settling [s] / overshoot [% of span] / end error '
          '[deg]')
    for name in DESIGN_NAMES:
        design = load_design(name)
        config = ControllerConfig(design, pump)
        for label, make in controller_factories(config, p).items():
            _, edges = run_square_wave(design, pump, make, SQUARE_EDGES,
                                       command_delay=command_delay)
            cells = [(f'{e.settling_time:.2f}' if math.isfinite(e.settling_time) else '-')
                     + f' / {100 * e.overshoot:.1f} / {math.degrees(e.end_error):+.2f}'
                     for e in edges]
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
    for ax, name in zip(axes[1], ('design1', 'design4')):
        design = load_design(name)
        config = ControllerConfig(design, pump)
        for label, make in controller_factories(config, p).items():
            trace, _ = run_square_wave(design, pump, make, int(12.0 / SQUARE_HALF_PERIOD))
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
    parser.add_argument('--command-delay', type=float, default=0.0, metavar='SECONDS',
                        help='time from each sample to its command taking effect (the live '
                        "loop's latency; default 0)")
    args = parser.parse_args()
    if args.trials < 1:
        parser.error('--trials must be >= 1')
    if not 0.0 <= args.command_delay < 0.01:
        parser.error('--command-delay must lie in [0, 0.01) s (one control period)')
    return run(args.trials, args.p, args.out, args.command_delay)


if __name__ == '__main__':
    sys.exit(main())
