# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Step experiments: one recorded run, and its CSV form."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Union

import numpy as np
from spa_gripper.core.errors import IdentificationError


INPUT_KINDS = ('motor_speed', 'pressure')
"""What the ``input`` column of an experiment is: pump motor speed (rad/s) or pressure (Pa)."""


_INPUT_COLUMNS = {'motor_speed': 'input_motor_speed_rad_s', 'pressure': 'input_pressure_pa'}


_CSV_COLUMNS = ('time_s', 'angle_rad', 'pressure_pa_gauge')


MIN_SAMPLES = 50


@dataclass(frozen=True)
class StepExperiment:
    """
    One recorded step experiment of one finger.

    Attributes
    ----------
    name : str
        Label (P1, P2, ... in the paper).
    time : numpy.ndarray
        Sample times, s, strictly increasing.
    command : numpy.ndarray
        The commanded input: pump motor speed (rad/s) or pressure (Pa), see ``input_kind``.
    angle : numpy.ndarray
        Measured bending angle, rad.
    pressure : numpy.ndarray
        Measured gauge pressure, Pa.
    input_kind : str
        One of :data:`INPUT_KINDS`.

    """

    name: str
    time: np.ndarray
    command: np.ndarray
    angle: np.ndarray
    pressure: np.ndarray
    input_kind: str = 'motor_speed'

    def __post_init__(self) -> None:
        if self.input_kind not in INPUT_KINDS:
            raise IdentificationError(
                f'{self.name}: input_kind must be one of {INPUT_KINDS}, got {self.input_kind!r}')
        arrays = {}
        for key in ('time', 'command', 'angle', 'pressure'):
            value = np.asarray(getattr(self, key), dtype=float).ravel()
            arrays[key] = value
            object.__setattr__(self, key, value)
        n = arrays['time'].size
        if any(a.size != n for a in arrays.values()):
            raise IdentificationError(f'{self.name}: time, command, angle and pressure differ in '
                                      f'length ({[a.size for a in arrays.values()]})')
        if n < MIN_SAMPLES:
            raise IdentificationError(f'{self.name}: {n} samples; at least {MIN_SAMPLES} needed')
        for key, value in arrays.items():
            if not np.all(np.isfinite(value)):
                raise IdentificationError(f'{self.name}: non-finite values in {key}')
        if np.any(np.diff(arrays['time']) <= 0.0):
            raise IdentificationError(f'{self.name}: time must increase strictly')

    @property
    def sample_period(self) -> float:
        """Median sample period, s."""
        return float(np.median(np.diff(self.time)))

    @property
    def duration(self) -> float:
        """Length of the record, s."""
        return float(self.time[-1] - self.time[0])

    def uniform(self, period: Optional[float] = None) -> 'StepExperiment':
        """Return the run resampled on a uniform grid of ``period`` s (linear interpolation)."""
        period = period or self.sample_period
        t = np.arange(self.time[0], self.time[-1] + 0.5 * period, period)
        t = t[t <= self.time[-1]]

        def at(values: np.ndarray) -> np.ndarray:
            return np.interp(t, self.time, values)

        return StepExperiment(self.name, t - t[0], at(self.command), at(self.angle),
                              at(self.pressure), self.input_kind)


# -- CSV ---------------------------------------------------------------------------------
def save_csv(experiment: StepExperiment, path: Union[str, Path]) -> Path:
    """
    Write ``experiment`` as CSV: a ``# name:`` line, then a header and one row per sample.

    Columns: ``time_s``, ``input_motor_speed_rad_s`` or ``input_pressure_pa``,
    ``angle_rad``, ``pressure_pa_gauge``; full float precision (a CSV read back
    gives the same numbers).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('w', newline='') as f:
        f.write(f'# name: {experiment.name}\n')
        writer = csv.writer(f)
        writer.writerow(['time_s', _INPUT_COLUMNS[experiment.input_kind], 'angle_rad',
                         'pressure_pa_gauge'])
        for row in zip(experiment.time, experiment.command, experiment.angle,
                       experiment.pressure):
            writer.writerow([repr(float(v)) for v in row])
    return path


def load_csv(path: Union[str, Path], name: Optional[str] = None) -> StepExperiment:
    """
    Read a step experiment from CSV (see :func:`save_csv`; ``#`` lines are comments).

    Raises
    ------
    IdentificationError
        If the file is missing, a column is missing or unknown, or a value is not a number.

    """
    path = Path(path)
    if not path.is_file():
        raise IdentificationError(f'{path}: no such file')
    label = name
    rows: List[List[str]] = []
    header: Optional[List[str]] = None
    with path.open(newline='') as f:
        for lineno, row in enumerate(csv.reader(f), start=1):
            if not row or not ''.join(row).strip():
                continue
            if row[0].lstrip().startswith('#'):
                text = ','.join(row).lstrip('# ').strip()
                if text.startswith('name:') and label is None:
                    label = text.split(':', 1)[1].strip()
                continue
            if header is None:
                header = [c.strip() for c in row]
                continue
            rows.append(row)
    if header is None:
        raise IdentificationError(f'{path}: no header row')
    kinds = [k for k, col in _INPUT_COLUMNS.items() if col in header]
    missing = [c for c in _CSV_COLUMNS if c not in header]
    if missing or len(kinds) != 1:
        raise IdentificationError(
            f'{path}: columns must be {_CSV_COLUMNS[0]}, one of {list(_INPUT_COLUMNS.values())}, '
            f'{_CSV_COLUMNS[1]}, {_CSV_COLUMNS[2]}; got {header}')
    index = [header.index(c) for c in
             (_CSV_COLUMNS[0], _INPUT_COLUMNS[kinds[0]], _CSV_COLUMNS[1], _CSV_COLUMNS[2])]
    try:
        data = np.array([[float(r[i]) for i in index] for r in rows], dtype=float)
    except (ValueError, IndexError) as err:
        raise IdentificationError(f'{path}: a row is not four numbers: {err}') from None
    if data.size == 0:
        raise IdentificationError(f'{path}: no data rows')
    return StepExperiment(label or path.stem, data[:, 0] - data[0, 0], data[:, 1], data[:, 2],
                          data[:, 3], kinds[0])
