# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``calibrate_flex``: fit flex ADC counts to bending angle and write the driver's params YAML.

Input: a CSV with a header and two columns, ``counts`` (the flex ADC reading)
and ``angle_deg`` or ``angle_rad`` (the reference angle, e.g. from a protractor
or a camera).  Output: ``<finger>.flex_coefficients`` under
``sensor_driver: ros__parameters:`` in ``--output`` (other keys in an existing
file are kept), and the residuals printed in degrees.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
import sys
from typing import List, Optional

from spa_gripper.core.errors import ConfigError
from spa_gripper.core.hardware.calibration import fit_flex
import yaml


def read_pairs(path: Path) -> tuple:
    """Read (counts, angles in rad) from a calibration CSV."""
    try:
        with open(path, newline='') as handle:
            rows = list(csv.DictReader(handle))
    except OSError as err:
        raise ConfigError(f'cannot read {path}: {err}') from None
    if not rows:
        raise ConfigError(f'{path}: no data rows')
    columns = set(rows[0])
    if 'counts' not in columns or not columns & {'angle_deg', 'angle_rad'}:
        raise ConfigError(f'{path}: need columns counts and angle_deg or angle_rad, '
                          f'got {sorted(columns)}')
    key = 'angle_deg' if 'angle_deg' in columns else 'angle_rad'
    counts, angles = [], []
    for line, row in enumerate(rows, start=2):
        try:
            c, a = float(row['counts']), float(row[key])
        except (TypeError, ValueError):
            raise ConfigError(f'{path}:{line}: not a number: {row}') from None
        counts.append(c)
        angles.append(math.radians(a) if key == 'angle_deg' else a)
    return counts, angles


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``calibrate_flex``."""
    parser = argparse.ArgumentParser(prog='calibrate_flex',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('csv', type=Path, help='calibration pairs (counts, angle_deg|angle_rad)')
    parser.add_argument('--finger', required=True, choices=['left', 'right'])
    parser.add_argument('--degree', type=int, default=1, help='polynomial degree (1-5)')
    parser.add_argument('--output', type=Path, required=True, help='params YAML to write')
    args = parser.parse_args(argv)
    try:
        counts, angles = read_pairs(args.csv)
        fit = fit_flex(counts, angles, args.degree)
        doc = {}
        if args.output.exists():
            doc = yaml.safe_load(args.output.read_text()) or {}
            if not isinstance(doc, dict):
                raise ConfigError(f'{args.output}: not a ros__parameters file')
    except (ConfigError, yaml.YAMLError) as err:
        print(f'calibrate_flex: error: {err}', file=sys.stderr)
        return 2
    params = doc.setdefault('sensor_driver', {}).setdefault('ros__parameters', {})
    finger = params.setdefault(args.finger, {})
    finger['flex_coefficients'] = list(fit.calibration.coefficients)
    args.output.write_text(yaml.safe_dump(doc, sort_keys=True))
    print(f'{args.finger}: {len(counts)} pairs, degree {args.degree}, coefficients (rad, '
          f'rad/count, ...) {[f"{c:.6g}" for c in fit.calibration.coefficients]}')
    print(f'residuals: rms {math.degrees(fit.rms):.3f} deg, max {math.degrees(fit.max_abs):.3f} '
          f'deg')
    for c, a, r in zip(counts, angles, fit.residuals):
        print(f'  counts {c:7.1f}  angle {math.degrees(a):8.2f} deg  residual '
              f'{math.degrees(r):+7.3f} deg')
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
