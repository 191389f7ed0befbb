# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Units, physical constants and the sanity ranges that catch unit slips."""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
from spa_gripper.core.errors import ModelParameterError, UnitsError


def python_control():
    """Return the python-control module, imported on first use."""
    # python-control (and the matplotlib and scipy.signal it loads, ~80 MB) is imported where
    # it is used: the plant and coordinator processes never need it.
    import control
    return control


STANDARD_GRAVITY = 9.80665
"""Standard gravity, m/s^2; converts Table II's weights (N) to masses (kg)."""


STANDARD_ATMOSPHERE = 101325.0
"""Standard atmospheric pressure, Pa."""


PSI = 6894.757293168
"""One pound per square inch, Pa."""

PRESSURE_SENSOR_FULL_SCALE = 80.0 * PSI
"""Full scale of the rig's (and the paper's) ratiometric pressure sensor, Pa gauge (0-80 psi)."""


def gauge_from_absolute(absolute: float, atmospheric: float) -> float:
    """Return the gauge pressure (Pa) of an absolute pressure (Pa) at ambient ``atmospheric``."""
    return absolute - atmospheric


def absolute_from_gauge(gauge: float, atmospheric: float) -> float:
    """Return the absolute pressure (Pa) of a gauge pressure (Pa) at ambient ``atmospheric``."""
    return gauge + atmospheric


# Sane ranges, SI units.  A value outside them is almost always a units slip
# (MPa for Pa, mm for m, grams for kg), so it raises UnitsError with a hint.
_RANGES = {
    'youngs_modulus': (1.0e3, 1.0e11, 'Pa (0.34 MPa is 340000 Pa)'),
    'weight': (1.0e-4, 100.0, 'N (Table II prints the weight M in N)'),
    'length': (1.0e-3, 2.0, 'm (94 mm is 0.094 m)'),
    'second_moment_of_area': (1.0e-16, 1.0e-4, 'm^4'),
    'static_gain': (1.0e-8, 1.0e-2, 'rad/Pa'),
    'safe_pressure': (1.0e3, 2.0e6, 'Pa gauge (80 psi is 551581 Pa)'),
    'chamber_volume': (1.0e-8, 1.0e-2, 'm^3 (15 mL is 1.5e-5 m^3)'),
    'screw_lead': (1.0e-5, 0.1, 'm per revolution (8 mm is 0.008 m)'),
    'bore_diameter': (1.0e-3, 0.2, 'm (26.7 mm is 0.0267 m)'),
    'stroke': (1.0e-3, 1.0, 'm'),
    'max_motor_speed': (1.0e-2, 1.0e4, 'rad/s'),
    'tube_volume': (0.0, 1.0e-2, 'm^3'),
    'atmospheric_pressure': (5.0e4, 1.2e5, 'Pa absolute'),
}


def unit_hint(key: str) -> str:
    """Return the example of a sane-range entry (``94 mm is 0.094 m``), or ''."""
    text = _RANGES[key][2]
    return text[text.index('(') + 1:text.rindex(')')] if '(' in text else ''


DAMPING_RATIO_RANGE = (0.05, 2.0)
"""Accepted damping ratios; outside it the second-order fit is meaningless."""


def check_quantity(name: str, value: float, *, key: Optional[str] = None) -> float:
    """
    Validate one SI quantity against its sane range.

    Parameters
    ----------
    name : str
        Name used in the error message.
    value : float
        The value, SI units.
    key : str, optional
        Key into the range table when it differs from ``name``.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ModelParameterError
        If the value is not a finite real number or is not positive where it
        must be.
    UnitsError
        If the value is finite but outside the range that makes physical
        sense in SI units.

    """
    lo, hi, unit = _RANGES[key or name]
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ModelParameterError(f'{name} must be a real number in {unit}, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ModelParameterError(f'{name} must be finite, got {value}')
    if lo > 0.0 and value <= 0.0:
        raise ModelParameterError(f'{name} must be positive, got {value} {unit.split()[0]}')
    if value < lo or value > hi:
        raise UnitsError(
            f'{name}={value:g} is outside [{lo:g}, {hi:g}]; the value must be in {unit}')
    return value


def check_damping_ratio(name: str, value: float) -> float:
    """
    Validate a damping ratio (dimensionless) against ``DAMPING_RATIO_RANGE``.

    Raises
    ------
    ModelParameterError
        If it is not finite or outside the accepted range.

    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise ModelParameterError(f'{name} must be a real number, got {value!r}')
    value = float(value)
    lo, hi = DAMPING_RATIO_RANGE
    if not math.isfinite(value) or not lo <= value <= hi:
        raise ModelParameterError(f'{name} must lie in [{lo}, {hi}], got {value}')
    return value
