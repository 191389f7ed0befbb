# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``identify``: damping fit, N4SID plant family and robustness weight W_T from step runs.

Inputs are CSV files (see :func:`spa_gripper.core.identification.records.save_csv`) and
rosbag2 directories (``joint_states``, ``<finger>/pressure``, ``<finger>/pump_command``),
or ``--simulate N`` seeded runs of the design's simulated family.  Output: a
``ros__parameters`` YAML the nodes load with ``--params-file`` (the identified
``design.*`` values and ``robustness.weight_*``), a printed report (the paper's
Table I and its zeta +- delta zeta) and PNG figures (the paper's Figs. 3, 5, 6, 7).
"""

from __future__ import annotations

import argparse
from datetime import datetime, timezone
import math
from pathlib import Path
import sys
from typing import List, Optional, Sequence

import numpy as np

from spa_gripper.core.control.robustness import (
    bending_response, fit_weight, frequency_grid, multiplicative_deviations, RobustnessWeight)
from spa_gripper.core.errors import SpaGripperError
from spa_gripper.core.identification.bags import load_bag
from spa_gripper.core.identification.damping import (
    fit_second_order, FitSummary, SecondOrderFit, summarize_fits)
from spa_gripper.core.identification.records import load_csv, save_csv, StepExperiment
from spa_gripper.core.identification.subspace import identify_subspace, SubspaceModel
from spa_gripper.core.identification.synthetic import simulate_step_experiments
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.presets import load_design, load_pump


def load_experiments(paths: Sequence[str], finger: str) -> List[StepExperiment]:
    """Load every CSV file and bag directory in ``paths``."""
    runs = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir() or path.suffix in ('.db3', '.mcap'):
            bag = path if path.is_dir() else path.parent
            runs.append(load_bag(bag, finger, name=bag.name))
        else:
            runs.append(load_csv(path))
    return runs


def nominal_model(summary: FitSummary, design, source: str) -> BendingModel:
    """Return the nominal bending model: the identified means, or the preset's model."""
    if source == 'identified':
        return BendingModel(summary.natural_frequency.nominal, summary.damping_ratio.nominal,
                            summary.static_gain.nominal)
    wn = design.identified_natural_frequency
    return BendingModel(wn, design.damping_ratio, design.static_gain)


NO_SPREAD = 0.01
"""A family whose wn and zeta spreads are below 1 % of their values is one finger."""


def report(fits: Sequence[SecondOrderFit], models: Sequence[SubspaceModel],
           summary: FitSummary, weight: RobustnessWeight, nominal: BendingModel) -> str:
    """Return the printed report."""
    lines = ['Second-order fits (least squares, driven by the measured pressure; '
             '+- is 1.96 x the Jacobian standard error):',
             f'{"run":<6} {"zeta":>15} {"wn [rad/s]":>17} {"K [rad/kPa]":>12} '
             f'{"delay [ms]":>10} {"fit [%]":>8} | {"N4SID order":>11} {"fit [%]":>8}']
    for f, m in zip(fits, models):
        se = f.standard_errors
        lines.append(
            f'{f.name:<6} {f.damping_ratio:7.4f} +- {1.96 * se["damping_ratio"]:.4f} '
            f'{f.natural_frequency:8.4f} +- {1.96 * se["natural_frequency"]:.4f} '
            f'{f.static_gain * 1e3:12.5f} {f.dead_time * 1e3:10.1f} {f.fit_percent:8.2f} | '
            f'{m.order:>11d} {m.fit_percent:8.2f}')
    z, w = summary.damping_ratio, summary.natural_frequency
    lines += [
        '',
        f'zeta = {z.nominal:.3f} +- {z.perturbation:.3f} (range half-width over '
        f'{summary.count} runs; paper 0.6 +- 0.1), {100 * z.confidence:.0f} % CI of the '
        f'mean [{z.ci_low:.3f}, {z.ci_high:.3f}]',
        f'wn = {w.nominal:.4f} +- {w.perturbation:.4f} rad/s, CI [{w.ci_low:.4f}, '
        f'{w.ci_high:.4f}]',
        f'K = {summary.static_gain.nominal:.4e} rad/Pa +- '
        f'{100 * summary.static_gain.perturbation / summary.static_gain.nominal:.1f} %',
        f'N4SID fit to estimation data: {min(m.fit_percent for m in models):.1f} - '
        f'{max(m.fit_percent for m in models):.1f} % (paper Table I: 93.6 - 97.1 %); '
        f'order criterion: {models[0].criterion}',
        f'nominal model: wn {nominal.omega_n:.4f} rad/s, zeta {nominal.damping_ratio:.3f}, '
        f'K {nominal.static_gain:.4e} rad/Pa',
        f'W_T(s) = ({_poly(weight.numerator)}) / ({_poly(weight.denominator)}); '
        f'|W_T(0)| = {weight.dc_gain:.3f}, |W_T(j inf)| = {weight.high_frequency_gain:.3f}',
    ]
    if one_finger(summary):
        # Runs of one finger: W_T then fits run-to-run noise (five live identifications of
        # one simulated finger gave ||W_T T|| from 0.35 to 1.02 for the same loop).
        lines.append(
            'WARNING: the runs show almost no spread (wn +- '
            f'{100 * w.perturbation / w.nominal:.2f} %, zeta +- {z.perturbation:.4f}): they look '
            'like one finger, so a W_T fitted to them fits run-to-run noise and says nothing '
            'about other fingers of the design. Record several fingers and identify them '
            'together (--scope all) for a W_T to rely on.')
    return '\n'.join(lines)


def one_finger(summary: FitSummary) -> bool:
    """Whether the runs' wn and zeta spreads are both below :data:`NO_SPREAD`."""
    w, z = summary.natural_frequency, summary.damping_ratio
    return w.perturbation < NO_SPREAD * w.nominal and z.perturbation < NO_SPREAD * z.nominal


def _poly(coefficients: Sequence[float]) -> str:
    n = len(coefficients) - 1
    terms = []
    for i, c in enumerate(coefficients):
        power = n - i
        terms.append(f'{c:.5g}' + ('' if power == 0 else ' s' if power == 1 else f' s^{power}'))
    return ' + '.join(terms)


def parameters_scope(scope: str, finger: str) -> str:
    """
    Return the node pattern of the written block: one finger's controller, or every node.

    ``finger`` scope: ``/**/controller_<finger>`` (bringup's name for that finger's
    controller, in any namespace), so a lab with two different fingers passes one file per
    finger; ``all``: ``/**`` (a design family, e.g. ``--simulate``).
    """
    if scope == 'all':
        return '/**'
    if scope != 'finger':
        raise ValueError(f'scope must be finger or all, got {scope!r}')
    return f'/**/controller_{finger}'


def write_parameters(path: Path, summary: FitSummary, weight: Optional[RobustnessWeight],
                     source: str, runs: Sequence[str], nominal_source: str,
                     nodes: str = '/**') -> None:
    """Write the ``ros__parameters`` YAML the nodes ``nodes`` load with ``--params-file``."""
    z, w, k = summary.damping_ratio, summary.natural_frequency, summary.static_gain
    stamp = datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    lines = [
        f'# Identified by spa_gripper identify, {stamp}, from {len(runs)} runs: '
        f'{", ".join(runs)}',
        f'# ({source}). design.* are the identified nominal values (means over runs);',
        '# *_spread are the half-widths of the observed ranges.  ' + (
            'robustness.weight_* is' if weight is not None else
            "No robustness.weight_*: the preset's W_T"),
        f'# W_T(s) in descending powers of s, against the {nominal_source} nominal model.'
        if weight is not None else '# stays (it describes a family of fingers).',
        '# Use: controller --ros-args --params-file config/designN.yaml --params-file '
        'this.yaml',
        f'# or bringup --params-file this.yaml (it applies to: {nodes})',
        f'{nodes}:',
        '  ros__parameters:',
    ]
    if nominal_source == 'identified':
        lines += [
            '    design:',
            f'      true_natural_frequency: {w.nominal!r}',
            f'      true_natural_frequency_spread: {w.perturbation!r}',
            f'      damping_ratio: {z.nominal!r}',
            f'      damping_ratio_spread: {z.perturbation!r}',
            f'      static_gain: {k.nominal!r}',
        ]
    if weight is not None:
        lines += [
            '    robustness:',
            f'      weight_numerator: [{", ".join(repr(float(c)) for c in weight.numerator)}]',
            f'      weight_denominator: '
            f'[{", ".join(repr(float(c)) for c in weight.denominator)}]',
        ]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text('\n'.join(lines) + '\n')


def write_figures(directory: Path, runs: Sequence[StepExperiment],
                  fits: Sequence[SecondOrderFit], models: Sequence[SubspaceModel],
                  omega: np.ndarray, deviations: np.ndarray,
                  weight: RobustnessWeight) -> List[Path]:
    """Write the paper's Figs. 3, 5, 6 and 7 as PNG files; return their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    out = []
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for run, fit in zip(runs, fits):
        u = run.uniform()
        line, = ax.plot(u.time, np.degrees(u.angle), lw=1.0, alpha=0.8, label=f'{run.name}')
        ax.plot(u.time, np.degrees(fit.model_angle(run)), '--', color=line.get_color(), lw=1.0)
    ax.set(xlabel='time [s]', ylabel='bending angle [deg]',
           title='Step responses (solid) and fitted second-order models (dashed)')
    ax.legend(ncol=4, fontsize=8)
    ax.grid(alpha=0.3)
    out.append(_save(fig, directory / 'step_fits.png'))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for run, model in zip(runs, models):
        u = run.uniform(model.dt)
        y = u.angle - u.angle[0]
        y_model = model.simulate(u.pressure - u.pressure[0])
        line, = ax1.plot(u.time, np.degrees(y), lw=1.0, alpha=0.8,
                         label=f'{run.name} (n={model.order}, {model.fit_percent:.1f} %)')
        ax1.plot(u.time, np.degrees(y_model), '--', color=line.get_color(), lw=1.0)
        ax2.plot(u.time, np.degrees(y - y_model), color=line.get_color(), lw=1.0)
    ax1.set(ylabel='angle change [deg]', title='N4SID models (dashed) against the runs')
    ax1.legend(ncol=2, fontsize=8)
    ax2.set(xlabel='time [s]', ylabel='error [deg]', title='Run minus N4SID model')
    for a in (ax1, ax2):
        a.grid(alpha=0.3)
    out.append(_save(fig, directory / 'n4sid_fits.png'))

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for run, dev in zip(runs, deviations):
        ax.loglog(omega, dev, lw=1.0, alpha=0.8, label=run.name)
    dense = np.logspace(math.log10(omega[0]), math.log10(omega[-1]) + 1.0, 400)
    ax.loglog(dense, weight.magnitude(dense), 'k', lw=2.0, label='|W_T|')
    ax.axvline(omega[-1], color='grey', ls=':', lw=1.0)
    ax.set(xlabel='frequency [rad/s]', ylabel='|G_k / G - 1|',
           title='Relative model errors and the robustness weight W_T')
    ax.legend(ncol=4, fontsize=8)
    ax.grid(alpha=0.3, which='both')
    out.append(_save(fig, directory / 'weight.png'))
    return out


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


def main(argv: Optional[List[str]] = None) -> int:
    """Run ``identify``."""
    parser = argparse.ArgumentParser(
        prog='identify', description=__doc__.strip().splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument('data', nargs='*', help='CSV files and/or rosbag2 directories')
    parser.add_argument('--finger', default='left', choices=('left', 'right'),
                        help='the finger the runs are of: read from bags, and the controller '
                        'the written parameters are for (default left)')
    parser.add_argument('--scope', choices=('finger', 'all'), default=None,
                        help="whom the written parameters apply to: 'finger' (that finger's "
                        "controller only; the default for recorded data) or 'all' (every "
                        'node; the default for --simulate, a design family)')
    weights = parser.add_mutually_exclusive_group()
    weights.add_argument('--keep-preset-weight', action='store_true',
                         help="write no robustness.weight_*: the preset's W_T (from a family "
                         'of fingers) stays (what happens anyway when the runs are of one '
                         'finger)')
    weights.add_argument('--write-weight', action='store_true',
                         help='write the fitted W_T even when the runs show almost no spread '
                         '(it then fits run-to-run noise)')
    parser.add_argument('--design', default='design1',
                        help='design preset (nominal model with --nominal preset, sim family)')
    parser.add_argument('--simulate', type=int, default=0, metavar='N',
                        help='identify N seeded simulated runs of the design family instead')
    parser.add_argument('--seed', type=int, default=0, help='seed of --simulate')
    parser.add_argument('--save-csv', type=Path, help='write the runs used as CSV here')
    parser.add_argument('--nominal', choices=('identified', 'preset'), default='identified',
                        help='nominal model of the deviations: the identified means or the '
                        'preset the controller uses')
    parser.add_argument('--orders', type=int, nargs='+', default=[2, 3, 4, 5, 6],
                        help='N4SID orders to try')
    parser.add_argument('--grid-high', type=float, default=5.0,
                        help='top of the W_T grid, multiples of the nominal wn (the band a '
                        'step excites)')
    parser.add_argument('--weight-order', type=int, default=2, help='sections of W_T')
    parser.add_argument('--high-frequency-gain', type=float, default=2.0,
                        help='least |W_T| beyond the grid (distrust of unexcited dynamics)')
    parser.add_argument('--out', type=Path, default=Path('identified.yaml'),
                        help='parameters YAML to write')
    parser.add_argument('--figures', type=Path, help='directory for the PNG figures')
    args = parser.parse_args(argv)
    try:
        design = load_design(args.design)
        if args.simulate:
            runs, _ = simulate_step_experiments(design, load_pump(), args.simulate, args.seed)
            source = f'simulated {args.design} family, seed {args.seed}'
        elif args.data:
            runs = load_experiments(args.data, args.finger)
            source = 'recorded data'
        else:
            parser.error('give CSV files or bags, or --simulate N')
        if args.save_csv:
            for run in runs:
                save_csv(run, args.save_csv / f'{run.name}.csv')
        fits = []
        models = []
        for i, run in enumerate(runs, start=1):
            print(f'[{i}/{len(runs)}] {run.name}: {run.time.size} samples, '
                  f'{run.duration:.1f} s', file=sys.stderr)
            fits.append(fit_second_order(run))
            models.append(identify_subspace(run, orders=args.orders))
        summary = summarize_fits(fits)
        nominal = nominal_model(summary, design, args.nominal)
        omega = frequency_grid(nominal.omega_n, high=args.grid_high)
        deviations = multiplicative_deviations(
            [m.frequency_response(omega) for m in models], bending_response(nominal, omega))
        weight = fit_weight(omega, deviations, order=args.weight_order,
                            high_frequency_gain=args.high_frequency_gain)
    except SpaGripperError as err:
        print(f'identify: {err}', file=sys.stderr)
        return 1
    print(report(fits, models, summary, weight, nominal))
    keep_preset = args.keep_preset_weight or (one_finger(summary) and not args.write_weight)
    if keep_preset and not args.keep_preset_weight:
        print("W_T not written: the preset's W_T stays (--write-weight writes the fitted one)")
    scope = args.scope or ('all' if args.simulate else 'finger')
    write_parameters(args.out, summary, None if keep_preset else weight, source,
                     [r.name for r in runs], args.nominal, parameters_scope(scope, args.finger))
    print(f'wrote {args.out}')
    if args.figures:
        for path in write_figures(args.figures, runs, fits, models, omega, deviations, weight):
            print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
