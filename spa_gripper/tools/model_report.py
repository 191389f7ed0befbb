# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""``model_report``: print the paper's model for one design or Table II for all."""

from __future__ import annotations

import argparse
import math
import sys
from typing import List, Optional

import numpy as np

from spa_gripper.core.errors import SpaGripperError
from spa_gripper.core.model.finger import ActuatorDesign
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.model.system import FullSystemModel

# Table II of the paper, for the side-by-side column.
PAPER_TABLE_II = {
    'design1': (1.812, 4.86), 'design2': (1.372, 16.84),
    'design3': (1.422, 7.10), 'design4': (8.709, 19.64),
}


def _format_poles(poles: np.ndarray) -> str:
    parts = []
    for p in sorted(poles, key=lambda z: (z.real, z.imag), reverse=True):
        if abs(p.imag) < 1e-12:
            parts.append(f'{p.real:.4f}')
        else:
            parts.append(f'{p.real:.4f}{p.imag:+.4f}j')
    return ', '.join(parts)


def design_report(design: ActuatorDesign, pump: SyringePump) -> str:
    """Return the multi-line report of one design driven by ``pump``."""
    full = FullSystemModel.from_design(design, pump)
    wn = design.estimated_natural_frequency
    lines = [
        f'== {design.name} ==',
        f'E = {design.youngs_modulus:.4g} Pa, M = {design.weight:.3g} N '
        f'({design.mass * 1e3:.3f} g), L = {design.length:.3f} m, '
        f'I = {design.second_moment_of_area:.4e} m^4',
        f'estimated wn (eq. 6) = {wn:.4f} rad/s',
    ]
    if design.true_natural_frequency is not None:
        lines.append(
            f'true wn = {design.true_natural_frequency:.3f} +- '
            f'{design.true_natural_frequency_spread:.3f} rad/s, '
            f'error |true - est| / est = {100.0 * design.natural_frequency_error:.2f} %')
    lines += [
        f'damping ratio zeta = {design.damping_ratio:.2f} +- {design.damping_ratio_spread:.2f}',
        f'static gain theta/P = {design.static_gain:.4e} rad/Pa '
        f'(90 deg at {design.bending().pressure_for_angle(math.pi / 2) / 1e3:.1f} kPa), '
        f'b = {full.bending.pressure_gain:.4e} rad/(Pa s^2)',
        f'safe pressure = {design.safe_pressure / 1e3:.1f} kPa gauge, '
        f'max angle = {math.degrees(design.max_angle):.1f} deg',
        f'pump: lead {pump.screw_lead * 1e3:.1f} mm, bore {pump.bore_diameter * 1e3:.1f} mm '
        f'(A_s = {pump.bore_area * 1e6:.1f} mm^2), stroke {pump.stroke * 1e3:.0f} mm, '
        f'motor limit {pump.max_motor_speed:.0f} rad/s',
        f'C_s = {pump.capacitance(design.chamber_volume):.4e} m^3/Pa, '
        f'pump gain g = l A_s / (2 pi C_s) = {full.pump_gain:.2f} Pa/rad '
        f'({full.pump_gain * pump.max_motor_speed / 1e3:.1f} kPa/s at the motor limit)',
        f'full system theta/omega_m = {full.lumped_gain:.5g} / '
        f'(s^3 + {2 * full.damping_ratio * wn:.4f} s^2 + {wn ** 2:.4f} s)',
        f'open-loop poles [rad/s]: {_format_poles(full.poles())}',
    ]
    return '\n'.join(lines)


def table_ii(designs: List[ActuatorDesign]) -> str:
    """Return the Table II reproduction for ``designs``."""
    header = (f'{"design":<8} {"E [MPa]":>8} {"M [N]":>6} {"L [m]":>6} {"true wn":>15} '
              f'{"est. wn":>8} {"paper":>6} {"error":>7} {"paper":>7}')
    lines = ['Table II reproduction (wn in rad/s, error = |true - est| / est)', header]
    for d in designs:
        paper_wn, paper_err = PAPER_TABLE_II.get(d.name, (float('nan'), float('nan')))
        true = f'{d.true_natural_frequency:.3f} +- {d.true_natural_frequency_spread:.3f}'
        lines.append(
            f'{d.name:<8} {d.youngs_modulus / 1e6:>8.2f} {d.weight:>6.2f} {d.length:>6.3f} '
            f'{true:>15} {d.estimated_natural_frequency:>8.3f} {paper_wn:>6.3f} '
            f'{100 * d.natural_frequency_error:>6.2f}% {paper_err:>6.2f}%')
    return '\n'.join(lines)


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``model_report``."""
    parser = argparse.ArgumentParser(
        prog='model_report',
        description='Print the finger + syringe-pump model of a design preset '
                    '(natural frequency, full-system transfer function, poles, pump gain).')
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--design', default=None,
                       help='design preset name (design1..design4) or a YAML path')
    group.add_argument('--all', action='store_true',
                       help='report every Table II design and print the Table II reproduction')
    parser.add_argument('--pump', default='pump', help='pump preset name or YAML path')
    args = parser.parse_args(argv)
    try:
        pump = load_pump(args.pump)
        names = list(DESIGN_NAMES) if args.all else [args.design or 'design1']
        designs = [load_design(n) for n in names]
    except SpaGripperError as err:
        print(f'model_report: error: {err}', file=sys.stderr)
        return 2
    for d in designs:
        print(design_report(d, pump))
        print()
    if args.all:
        print(table_ii(designs))
    return 0


if __name__ == '__main__':
    sys.exit(main())
