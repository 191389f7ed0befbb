# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``reproduce_paper``: the paper's tables and figures from simulation, beside its published values.

From the simulated fingers (the presets' families) and the project's own
identification of simulated runs: Table I (N4SID fits of seven step runs), the
damping fit zeta +- delta zeta, Table II (natural frequencies, eq. 6 against the
identified ones), the robustness test ||W_T T||_inf < 1, Table III (steps to 90 deg
per design, with the time-optimal bound), the square wave, the grasp success
rates, and Figs. 3, 5-6, 7 and 9.  Written as one self-contained HTML file (figures
embedded) and a Markdown summary beside the PNG files.

Everything here is simulation: the paper's numbers are hardware measurements, so
agreement is the model being faithful, not a replication of the experiments.
"""

from __future__ import annotations

import argparse
import base64
from dataclasses import dataclass, field
from datetime import datetime, timezone
import html
import math
from pathlib import Path
import random
import sys
import time
from typing import Callable, List, Optional, Sequence

import numpy as np

from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.robustness import (
    bending_response, fit_weight, frequency_grid, multiplicative_deviations, robust_check)
from spa_gripper.core.identification.damping import fit_second_order, summarize_fits
from spa_gripper.core.identification.subspace import identify_subspace
from spa_gripper.core.identification.synthetic import simulate_step_experiments
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.step_trials import (
    controller_factories, paper_lqr_label, PRODUCTION, PRODUCTION_SLOW_MOTOR,
    PRODUCTION_SMOOTH,
    run_square_wave, run_step_trials,
    SQUARE_HALF_PERIOD, STEP_TIME)

PAPER_TABLE_I = [('P1', 5, 97.07), ('P2', 5, 94.63), ('P3', 4, 96.05), ('P4', 6, 96.88),
                 ('P5', 6, 96.44), ('P6', 2, 96.01), ('P7', 4, 93.61)]
PAPER_TABLE_II = {'design1': (1.900, 0.035, 1.812, 4.86), 'design2': (1.141, 0.046, 1.372, 16.84),
                  'design3': (1.523, 0.046, 1.422, 7.10), 'design4': (10.420, 0.094, 8.709, 19.64)}
PAPER_TABLE_III = {'design1': (91.1, 1.13), 'design2': (92.1, 4.09),
                   'design3': (91.9, 2.23), 'design4': (90.5, 0.76)}
PAPER_GRASP = {'open_loop': 0.675, 'coordinated': 0.925}
PAPER_SETTLING = {'design1': 0.8, 'design4': 0.5}   # Section IV: "around" (Fig. 9a)
FIG9_DESIGNS = ('design1', 'design4')


@dataclass
class Table:
    """One table of the report: a caption, column headers and rows of cells."""

    caption: str
    headers: Sequence[str]
    rows: List[Sequence[str]] = field(default_factory=list)

    def markdown(self) -> str:
        """Return the table as GitHub Markdown."""
        lines = [f'**{self.caption}**', '',
                 '| ' + ' | '.join(h.replace('|', '\\|') for h in self.headers) + ' |',
                 '|' + '---|' * len(self.headers)]
        lines += ['| ' + ' | '.join(c.replace('|', '\\|') for c in row) + ' |'
                  for row in self.rows]
        return '\n'.join(lines)

    def html(self) -> str:
        """Return the table as HTML."""
        head = ''.join(f'<th>{html.escape(h)}</th>' for h in self.headers)
        body = ''.join('<tr>' + ''.join(f'<td>{html.escape(c)}</td>' for c in row) + '</tr>'
                       for row in self.rows)
        return (f'<table><caption>{html.escape(self.caption)}</caption>'
                f'<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>')


@dataclass
class Section:
    """A section: title, text, tables and figures (PNG paths with captions)."""

    title: str
    text: str
    tables: List[Table] = field(default_factory=list)
    figures: List[tuple] = field(default_factory=list)


class Progress:
    """A text progress bar on stderr over a known number of work units."""

    def __init__(self, total: int, stream=sys.stderr) -> None:
        self.total, self.done, self.stream = total, 0, stream
        self.started = time.perf_counter()

    def advance(self, label: str, units: int = 1) -> None:
        """Count ``units`` done and redraw with ``label``."""
        self.done = min(self.total, self.done + units)
        filled = int(30 * self.done / self.total)
        elapsed = time.perf_counter() - self.started
        self.stream.write(f'\r[{"#" * filled}{"." * (30 - filled)}] {self.done}/{self.total} '
                          f'{elapsed:5.0f} s  {label:<36}')
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line."""
        self.stream.write('\n')
        self.stream.flush()


@dataclass(frozen=True)
class Settings:
    """How much to run: the full report or a reduced one."""

    runs: int = 7            # identification step runs per design (the paper's seven)
    trials: int = 10         # step trials per design (the paper's ten)
    grasps: int = 80         # grasps per strategy (the paper: 4 objects x 10)
    bound_dt: float = 0.01   # time step of the time-optimal bound, s
    seed: int = 1


def _f(value: float, digits: int = 2) -> str:
    return f'{value:.{digits}f}' if math.isfinite(value) else 'never'


def _fmt_pm(mean: float, spread: float, digits: int = 2) -> str:
    return f'{_f(mean, digits)} ± {_f(spread, digits)}'


def identification_sections(settings: Settings, out: Path, progress: Progress,
                            glance: Table) -> List[Section]:
    """Table I, zeta +- delta zeta, Table II, the robustness test and Figs. 3, 5-6, 7."""
    from spa_gripper.tools.identify import write_figures
    from spa_gripper.tools.robust_check import build

    pump = load_pump()
    table_i = Table(f'Table I: N4SID fit to estimation data, {settings.runs} simulated Design 1 '
                    'step runs',
                    ['run', 'state-space order', 'fit [%]', 'paper order', 'paper fit [%]'])
    table_ii = Table('Table II: natural frequencies [rad/s]; error = |true - est.| / est.',
                     ['design', 'identified wn (sim)', 'paper true wn', 'estimated wn (eq. 6)',
                      'paper estimated', 'error', 'paper error'])
    damping = Table('Damping ratio from the step fits (Section II-A, Fig. 3)',
                    ['design', 'zeta ± delta zeta (sim)', 'paper', 'static gain [rad/kPa]'])
    robust = Table('Robust stability ||W_T T||_inf < 1 of the production controller (Fig. 7)',
                   ['design', '||W_T T||_inf', 'at [rad/s]', 'verdict', '|W_T(0)|',
                    '|W_T(j inf)|'])
    figures = []
    for name in DESIGN_NAMES:
        design = load_design(name)
        runs, _ = simulate_step_experiments(design, pump, settings.runs, settings.seed)
        fits = [fit_second_order(run) for run in runs]
        summary = summarize_fits(fits)
        progress.advance(f'{name}: step fits')
        wn, z = summary.natural_frequency, summary.damping_ratio
        paper_true, paper_spread, paper_est, paper_err = PAPER_TABLE_II[name]
        error = abs(wn.nominal - design.estimated_natural_frequency) / \
            design.estimated_natural_frequency
        table_ii.rows.append([name, _fmt_pm(wn.nominal, wn.perturbation, 3),
                              _fmt_pm(paper_true, paper_spread, 3),
                              f'{design.estimated_natural_frequency:.3f}', f'{paper_est:.3f}',
                              f'{100 * error:.2f} %', f'{paper_err:.2f} %'])
        damping.rows.append([name, _fmt_pm(z.nominal, z.perturbation, 3), '0.6 ± 0.1',
                             f'{summary.static_gain.nominal * 1e3:.5f}'])
        config, weight = build(name, [], [])   # the preset's W_T, as robust_check reads it
        check = robust_check(FingerController(config).gains, weight)
        robust.rows.append([name, f'{check.peak:.4f}', f'{check.peak_frequency:.3g}',
                            'PASS' if check.passed else 'FAIL', f'{weight.dc_gain:.3f}',
                            f'{weight.high_frequency_gain:.3f}'])
        if name != 'design1':
            continue
        # Table I and its figures: the N4SID family of Design 1 (the paper's P1-P7).
        models = []
        for k, run in enumerate(runs):
            models.append(identify_subspace(run))
            progress.advance(f'design1: N4SID {k + 1}/{len(runs)}')
        for k, (run, model) in enumerate(zip(runs, models)):
            paper = PAPER_TABLE_I[k] if k < len(PAPER_TABLE_I) else ('', '', '')
            table_i.rows.append([run.name, str(model.order), f'{model.fit_percent:.2f}',
                                 str(paper[1]), f'{paper[2]:.2f}' if paper[2] != '' else ''])
        fits_pct = [m.fit_percent for m in models]
        glance.rows.append(['N4SID fit to estimation data (Table I)',
                            f'{min(fits_pct):.1f}-{max(fits_pct):.1f} %', '93.6-97.1 %',
                            f'orders {min(m.order for m in models)}-'
                            f'{max(m.order for m in models)} (paper 2-6)'])
        glance.rows.append(['damping ratio, Design 1 (Fig. 3)',
                            _fmt_pm(z.nominal, z.perturbation, 2), '0.60 ± 0.10',
                            'the family is drawn at 0.6 ± 0.1'])
        nominal = design.bending(omega_n=design.identified_natural_frequency)
        omega = frequency_grid(nominal.omega_n)
        deviations = multiplicative_deviations(
            [m.frequency_response(omega) for m in models], bending_response(nominal, omega))
        fitted = fit_weight(omega, deviations)
        paths = write_figures(out, runs, fits, models, omega, deviations, fitted)
        captions = ['Fig. 3: simulated step runs (solid) and fitted second-order models (dashed)',
                    'Figs. 5-6: N4SID models against the runs, and the run minus model errors',
                    'Fig. 7: relative model errors of the N4SID family and the fitted W_T']
        figures += list(zip(paths, captions))
    errors = [float(row[5].rstrip(' %')) for row in table_ii.rows]
    glance.rows.append(['eq. (6) error against the identified wn (Table II)',
                        f'{min(errors):.2f}-{max(errors):.2f} %', '4.86-19.64 %',
                        "the simulated truth is drawn at the paper's true wn"])
    passed = sum(row[3] == 'PASS' for row in robust.rows)
    glance.rows.append(['robust stability ||W_T T||_inf < 1 (Fig. 7)',
                        f'{passed}/{len(robust.rows)} designs pass',
                        'robustly stable (Design 1)', 'production controller, preset W_T'])
    sections = [
        Section('Identification (Section II-C, Table I, Figs. 3, 5, 6)',
                f'{settings.runs} open-loop pressure steps of fingers drawn from the Design 1 '
                'family '
                '(wn, zeta, static gain, leak and sensor noise differ per run), each identified '
                'by N4SID (nfoursid; order chosen as the lowest within 0.5 points of the best '
                'fit) '
                'and by a least-squares second-order fit. The simulated runs follow a '
                'second-order model plus pump and sensor effects, so the fits are higher than '
                "the paper's hardware ones.", [table_i, damping], figures[:2]),
        Section('Natural frequencies (Table II)',
                'The estimated wn is eq. (6) on the Table II parameters; the identified wn is '
                f'the mean ± half-range of the second-order fits of {settings.runs} simulated '
                "runs per design, whose truth is drawn around the paper's true wn.",
                [table_ii]),
        Section('Robustness (Section II-C, Fig. 7)',
                "The production controller's implemented discrete loop against each preset's "
                "W_T (fitted by `identify` on simulated runs); the figure shows Design 1's "
                'family and the W_T fitted to it here.', [robust], figures[2:]),
    ]
    return sections


def step_sections(settings: Settings, out: Path, progress: Progress, glance: Table,
                  p: float = 2000.0) -> List[Section]:
    """Table III with the bound, the square wave table and Fig. 9."""
    pump = load_pump()
    table = Table(f'Table III: step to 90 deg, {settings.trials} fingers per design drawn from '
                  'its family (mean ± std)',
                  ['design', 'controller', 'final [deg]', 'paper [deg]', 'settling [s]',
                   'overshoot [%]', 'bound [s]', 'settling / bound'])
    square = Table('Fig. 9(b) as numbers: square wave 0-60 deg, 4 s period, production LQI '
                   '(the default, at a 0.9 plan rate, and smooth moves); '
                   'per edge: 2 % settling [s] / end error [deg]',
                   ['design'] + [f'edge {k + 1} ({"up" if k % 2 == 0 else "down"})'
                                 for k in range(4)])
    examples, waves = {}, {}
    for name in DESIGN_NAMES:
        design = load_design(name)
        result = run_step_trials(
            design, pump, settings.trials, p, bound_dt=settings.bound_dt,
            progress=lambda k, n=name: progress.advance(f'{n}: step trial {k + 1}'))
        bounds = np.array([b.settling_time for b in result.bounds])
        paper_mean, paper_std = PAPER_TABLE_III[name]
        for label in result.metrics:
            s = result.summary(label)
            settle = _fmt_pm(s['settling_mean'], s['settling_std'])
            if s['unsettled']:
                settle = f'{int(s["unsettled"])}/{settings.trials} never' if \
                    s['unsettled'] == settings.trials else \
                    f'{settle} ({int(s["unsettled"])} never)'
            table.rows.append([
                name, label, _fmt_pm(s['final_mean'], s['final_std']),
                _fmt_pm(paper_mean, paper_std) if label == paper_lqr_label(p) else '',
                settle, f'{100 * s["overshoot_max"]:.1f}',
                _fmt_pm(float(bounds.mean()), float(bounds.std())),
                _f(s['ratio_mean'])])
        prod, paper_sim = result.summary(PRODUCTION), result.summary(paper_lqr_label(p))
        glance.rows.append([f'step to 90 deg, {name}: final angle (Table III)',
                            _fmt_pm(prod['final_mean'], prod['final_std']) + ' deg',
                            _fmt_pm(paper_mean, paper_std) + ' deg',
                            'production LQI; the paper LQR in simulation '
                            + _fmt_pm(paper_sim['final_mean'], paper_sim['final_std'])])
        if name in PAPER_SETTLING:
            note = (f'time-optimal bound {bounds.mean():.2f} s, ratio '
                    f'{_f(prod["ratio_mean"])}')
            if PAPER_SETTLING[name] < bounds.mean():
                # Faster than the simulated finger can possibly be: the rig is not the preset.
                note += ("; the paper is faster than this bound: the presets' ASSUMED gain, "
                         'safe pressure and motor limit are slower than its rig')
            glance.rows.append([f'2 % settling, {name} (Fig. 9a)',
                                f'{_f(prod["settling_mean"])} s', f'~{PAPER_SETTLING[name]} s',
                                note])
        examples[name] = result.examples
        config = ControllerConfig(design, pump)
        for label in (PRODUCTION, PRODUCTION_SLOW_MOTOR, PRODUCTION_SMOOTH):
            _, edges = run_square_wave(design, pump, controller_factories(config, p)[label], 4)
            square.rows.append([f'{name}, {label}'] + [
                f'{_f(e.settling_time)} / {math.degrees(e.end_error):+.2f}' for e in edges])
        if name in FIG9_DESIGNS:
            waves[name] = {label: run_square_wave(design, pump, make, 6)[0]
                           for label, make in controller_factories(config, p).items()}
        progress.advance(f'{name}: square wave')
    path = fig9_figure(examples, waves, out / 'fig9_step_square.png')
    text = ("The paper's LQR (canonical state, Q = p diag(1, 0.1, 0), R = 1, p = "
            f'{p:g}) and the production LQI with a planned reference, on the same drawn '
            "fingers, beside open loop. The paper's values are hardware results of its LQR "
            '(Table III: mean ± std of the final angle over ten steps; Section IV gives '
            'settling around 0.8 s for Design 1 and 0.5 s for Design 4). The bound is the '
            'time-optimal 2 % settling time of each finger under the safe pressure, the stroke, '
            'the motor speed and the isothermal pump rate (successive LPs).')
    return [Section('Step and square-wave responses (Table III, Fig. 9)', text,
                    [table, square], [(path, 'Fig. 9: (a) steps to 90 deg, (b) square wave '
                                       '0-60 deg, Designs 1 and 4, simulation')])]


def fig9_figure(examples: dict, waves: dict, path: Path) -> Path:
    """Fig. 9: steps (first trial) and square waves of Designs 1 and 4 (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    for ax, name in zip(axes[0], FIG9_DESIGNS):
        for label, trace in examples.get(name, {}).items():
            ax.plot(trace.time - STEP_TIME, np.degrees(trace.theta), label=label)
        ax.axhline(90.0, color='k', lw=0.6, ls='--')
        ax.axhspan(88.2, 91.8, color='0.9')
        ax.set(title=f'{name}: step to 90 deg (simulation)', xlabel='time [s]',
               ylabel='bending angle [deg]', xlim=(-0.2, 6.5))
        ax.legend(loc='lower right')
    for ax, name in zip(axes[1], FIG9_DESIGNS):
        trace = None
        for label, trace in waves.get(name, {}).items():
            ax.plot(trace.time, np.degrees(trace.theta), label=label)
        if trace is not None:
            ax.plot(trace.time, np.degrees(trace.reference), 'k--', lw=0.8, label='setpoint')
        ax.set(title=f'{name}: square wave 0-60 deg, {2 * SQUARE_HALF_PERIOD:g} s period',
               xlabel='time [s]', ylabel='bending angle [deg]')
        ax.legend(loc='upper right', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def grasp_section(settings: Settings, progress: Progress, glance: Table) -> Section:
    """Grasp success per strategy (Section IV-C) beside the paper's rates."""
    from spa_gripper.core.sim.grasp_trials import run_grasp, STRATEGIES, summarize_grasps
    from spa_gripper.core.sim.objects import OBJECTS

    design, pump = load_design('design1'), load_pump()
    objects = list(OBJECTS.values())
    table = Table(f'Grasp success: {settings.grasps} grasps per strategy over '
                  f'{len(objects)} objects, Design 1 fingers drawn independently',
                  ['strategy', 'success [%]', 'paper [%]', 'time to HOLDING p50 [s]',
                   'contact dt p95 [ms]', 'outcomes'])
    for strategy in STRATEGIES:
        results = []
        for k in range(settings.grasps):
            seed = 10_000 + k
            offset = random.Random(seed).uniform(-1.0, 1.0) * 1e-3
            results.append(run_grasp(design, pump, objects[k % len(objects)], strategy, seed,
                                     offset))
            if (k + 1) % 10 == 0 or k + 1 == settings.grasps:
                progress.advance(f'grasps: {strategy} {k + 1}/{settings.grasps}',
                                 units=(k % 10) + 1)
        s = summarize_grasps(results)
        outcomes = {}
        for r in results:
            outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
        paper = PAPER_GRASP.get(strategy)
        if paper is not None:
            glance.rows.append([f'grasp success, {strategy} (Section IV-C)',
                                f'{100 * s["success"]:.1f} %', f'{100 * paper:.1f} %',
                                f'{settings.grasps} simulated grasps'])
        table.rows.append([strategy, f'{100 * s["success"]:.1f}',
                           f'{100 * paper:.1f}' if paper is not None else '',
                           _f(s['holding_p50']) if math.isfinite(s['holding_p50']) else '-',
                           f'{1e3 * s["contact_dt_p95"]:.0f}',
                           ', '.join(f'{k} {v}' for k, v in sorted(outcomes.items()))])
    return Section('Two-finger grasping (Section IV-C)',
                   'The paper grasped four foods ten times each: 67.5 % with open-loop and '
                   '92.5 % with closed-loop control. Here the same seeds serve every strategy; '
                   'the hold rule judges the true forces (pushed out, crushed, slipped, held). '
                   '"coordinated" is the synchronised closed loop of the paper, "force_limited" '
                   "the same with the object's safe force.", [table])


def render_html(sections: Sequence[Section], title: str, meta: str) -> str:
    """Return the self-contained HTML report (figures embedded as data URIs)."""
    parts = [f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
             f'<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>',
             f'<h1>{html.escape(title)}</h1><p class="meta">{html.escape(meta)}</p>']
    parts.append('<nav><ol>' + ''.join(
        f'<li><a href="#s{k}">{html.escape(s.title)}</a></li>' for k, s in enumerate(sections))
        + '</ol></nav>')
    for k, section in enumerate(sections):
        parts.append(f'<section id="s{k}"><h2>{html.escape(section.title)}</h2>'
                     f'<p>{html.escape(section.text)}</p>')
        parts += [t.html() for t in section.tables]
        for path, caption in section.figures:
            data = base64.b64encode(Path(path).read_bytes()).decode('ascii')
            parts.append(f'<figure><img alt="{html.escape(caption)}" '
                         f'src="data:image/png;base64,{data}"><figcaption>'
                         f'{html.escape(caption)}</figcaption></figure>')
        parts.append('</section>')
    parts.append('</body></html>')
    return '\n'.join(parts)


_CSS = ('body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;'
        'color:#222}table{border-collapse:collapse;margin:1em 0;font-size:0.9em}'
        'caption{font-weight:bold;text-align:left;padding:0.3em 0}'
        'th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:right}'
        'th:first-child,td:first-child{text-align:left}th{background:#eef}'
        'figure{margin:1em 0}img{max-width:100%}figcaption{font-size:0.9em;color:#555}'
        'td:last-child{text-align:left}.meta{color:#666}')


def render_markdown(sections: Sequence[Section], title: str, meta: str) -> str:
    """Return the Markdown summary (figures as links to the PNG files beside it)."""
    lines = [f'# {title}', '', meta, '']
    for section in sections:
        lines += [f'## {section.title}', '', section.text, '']
        for t in section.tables:
            lines += [t.markdown(), '']
        for path, caption in section.figures:
            lines += [f'![{caption}]({Path(path).name})', '']
    return '\n'.join(lines)


def reproduce(settings: Settings, out: Path,
              progress_factory: Callable[[int], Progress] = Progress) -> List[Path]:
    """
    Run every part and write ``report.html``, ``report.md`` and the PNG files to ``out``.

    Returns
    -------
    list of Path
        The HTML and Markdown files.

    """
    from spa_gripper.core.sim.grasp_trials import STRATEGIES

    out.mkdir(parents=True, exist_ok=True)
    total = (len(DESIGN_NAMES) + settings.runs            # fits, design1's N4SID
             + len(DESIGN_NAMES) * (settings.trials + 1)  # step trials, square waves
             + len(STRATEGIES) * settings.grasps)
    progress = progress_factory(total)
    started = time.perf_counter()
    glance = Table('At a glance: this simulation against the paper',
                   ['quantity', 'simulation', 'paper', 'note'])
    try:
        sections = identification_sections(settings, out, progress, glance)
        sections += step_sections(settings, out, progress, glance)
        sections.append(grasp_section(settings, progress, glance))
    finally:
        progress.close()
    sections.insert(0, Section('Summary', 'Headline figures; the sections below hold the '
                               'full tables and the figures.', [glance]))
    elapsed = time.perf_counter() - started
    stamp = datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    meta = (f'Generated by spa_gripper reproduce_paper on {stamp} in {elapsed:.0f} s: '
            f'{settings.runs} identification runs per design, {settings.trials} step trials '
            f'per design, {settings.grasps} grasps per strategy, seed {settings.seed}. '
            'All results are simulation; the paper columns are its hardware measurements.')
    title = 'spa_gripper: the paper reproduced in simulation'
    html_path, md_path = out / 'report.html', out / 'report.md'
    html_path.write_text(render_html(sections, title, meta), encoding='utf-8')
    md_path.write_text(render_markdown(sections, title, meta), encoding='utf-8')
    return [html_path, md_path]


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``reproduce_paper``."""
    parser = argparse.ArgumentParser(
        prog='reproduce_paper', description=__doc__.strip().splitlines()[0].split(': ', 1)[1],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument('--out', type=Path, default=Path('paper_report'),
                        help='directory for report.html, report.md and the figures')
    parser.add_argument('--runs', type=int, default=argparse.SUPPRESS,
                        help='identification step runs per design '
                        f'(default {Settings.runs}; --quick 3)')
    parser.add_argument('--trials', type=int, default=argparse.SUPPRESS,
                        help='step trials per design '
                        f'(default {Settings.trials}; --quick 2)')
    parser.add_argument('--grasps', type=int, default=argparse.SUPPRESS,
                        help='grasps per strategy '
                        f'(default {Settings.grasps}; --quick 8)')
    parser.add_argument('--seed', type=int, default=Settings.seed, help='identification seed')
    parser.add_argument('--quick', action='store_true',
                        help='a reduced run: fewer runs, trials and grasps, the bound at 20 ms')
    args = parser.parse_args(argv)
    quick = Settings(runs=3, trials=2, grasps=8, bound_dt=0.02) if args.quick else Settings()
    settings = Settings(
        runs=getattr(args, 'runs', quick.runs), trials=getattr(args, 'trials', quick.trials),
        grasps=getattr(args, 'grasps', quick.grasps),
        bound_dt=quick.bound_dt, seed=args.seed)
    if settings.runs < 2 or settings.trials < 1 or settings.grasps < 4:
        parser.error('--runs must be >= 2, --trials >= 1 and --grasps >= 4')
    for path in reproduce(settings, args.out):
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
