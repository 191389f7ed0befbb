# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Raw ADC readings to SI units: flex sensor to rad, pressure sensor to Pa.

The flex calibration is a polynomial in the ADC counts (linear by default),
fitted by :func:`fit_flex` from recorded (counts, angle) pairs.  The pressure
sensor is ratiometric: 0.5-4.5 V for 0-80 psi on a 0-5 V, 10-bit ADC.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence, Tuple

import numpy as np
from spa_gripper.core.errors import ConfigError
from spa_gripper.core.model.units import PRESSURE_SENSOR_FULL_SCALE
from spa_gripper.core.parameters import param


SENSOR_RANGE_TOLERANCE = 0.02
"""Fraction of the supply (20 counts, 0.1 V) a pressure reading may lie outside the sensor's
output band and still be clipped, not a fault (offset and noise)."""


@dataclass(frozen=True)
class FlexCalibration:
    """
    Flex ADC counts to bending angle: ``theta = sum(c[k] * counts**k)`` (rad).

    Attributes
    ----------
    coefficients : tuple of float
        Polynomial coefficients, lowest order first (rad, rad/count, ...).
    adc_max : int
        Largest valid reading; a reading above it is a fault.

    """

    coefficients: Tuple[float, ...] = field(
        default=(-100.0 * math.radians(0.25), math.radians(0.25)), metadata=param(
            'Flex counts to angle, rad = sum c[k] counts^k, lowest order first (calibrate_flex '
            'fits them).', 'rad', kind='double_array'))
    adc_max: int = 1023

    def __post_init__(self) -> None:
        if not 1 <= len(self.coefficients) <= 6:
            raise ConfigError('flex calibration needs 1 to 6 coefficients')
        if not all(math.isfinite(c) for c in self.coefficients):
            raise ConfigError(f'flex calibration coefficients must be finite: {self.coefficients}')

    def angle(self, counts: int) -> float:
        """Convert a flex reading in counts to rad; ValueError if out of range."""
        if not 0 <= counts <= self.adc_max:
            raise ValueError(f'flex reading {counts} outside 0..{self.adc_max}')
        return float(np.polynomial.polynomial.polyval(counts, self.coefficients))

    def fault(self, counts: int) -> str:
        """Return why a reading cannot be a bend ('' if it can): a rail means an open or short."""
        if not 0 < counts < self.adc_max:
            return f'flex reading {counts} at a rail (open or shorted sensor)'
        return ''


@dataclass(frozen=True)
class PressureCalibration:
    """
    Ratiometric pressure sensor: ``P = (counts / adc_max - v_low) / (v_high - v_low) * range``.

    Attributes
    ----------
    full_scale : float
        Gauge pressure at the high output, Pa (80 psi).
    low_fraction, high_fraction : float
        Output at zero and full scale, as fractions of the supply (0.1 and 0.9).
    adc_max : int
        ADC full scale.

    """

    full_scale: float = field(default=PRESSURE_SENSOR_FULL_SCALE, metadata=param(
        "Gauge pressure at the sensor's high output.", 'Pa', 1.0e3, 1.0e7))
    low_fraction: float = field(default=0.1, metadata=param(
        'Sensor output at zero pressure, as a fraction of the supply.', '', 0.0, 1.0))
    high_fraction: float = field(default=0.9, metadata=param(
        'Sensor output at full scale, as a fraction of the supply.', '', 0.0, 1.0))
    adc_max: int = 1023

    def __post_init__(self) -> None:
        if not math.isfinite(self.full_scale) or self.full_scale <= 0.0:
            raise ConfigError(f'pressure full scale must be positive, got {self.full_scale}')
        if not 0.0 <= self.low_fraction < self.high_fraction <= 1.0:
            raise ConfigError('pressure output fractions must satisfy 0 <= low < high <= 1')

    def fault(self, counts: int) -> str:
        """
        Return why a reading cannot come from a working sensor (an empty string if it can).

        A reading more than ``SENSOR_RANGE_TOLERANCE`` of the supply outside the sensor's
        output band (0.5-4.5 V) cannot come from a working sensor: near 0 V an open wire
        or a dead sensor, near 5 V a short (docs/protocol.md, Calibration).
        """
        fraction = counts / self.adc_max
        if fraction < self.low_fraction - SENSOR_RANGE_TOLERANCE:
            return (f"pressure reading {counts} ({5.0 * fraction:.2f} V) below the sensor's "
                    f'{5.0 * self.low_fraction:.2f} V floor: open wire or dead sensor')
        if fraction > self.high_fraction + SENSOR_RANGE_TOLERANCE:
            return (f"pressure reading {counts} ({5.0 * fraction:.2f} V) above the sensor's "
                    f'{5.0 * self.high_fraction:.2f} V ceiling: shorted or overranged sensor')
        return ''

    def gauge(self, counts: int) -> float:
        """Return the gauge pressure (Pa) of a reading, clipped to the sensor's range."""
        if not 0 <= counts <= self.adc_max:
            raise ValueError(f'pressure reading {counts} outside 0..{self.adc_max}')
        fraction = (counts / self.adc_max - self.low_fraction) / (
            self.high_fraction - self.low_fraction)
        return min(max(fraction, 0.0), 1.0) * self.full_scale


@dataclass(frozen=True)
class FlexFit:
    """Result of :func:`fit_flex`: the calibration and its residuals (rad)."""

    calibration: FlexCalibration
    residuals: np.ndarray

    @property
    def rms(self) -> float:
        """Root-mean-square residual, rad."""
        return float(np.sqrt(np.mean(self.residuals ** 2)))

    @property
    def max_abs(self) -> float:
        """Largest absolute residual, rad."""
        return float(np.max(np.abs(self.residuals)))


def fit_flex(counts: Sequence[float], angles: Sequence[float], degree: int = 1) -> FlexFit:
    """
    Least-squares fit of a flex calibration polynomial.

    Parameters
    ----------
    counts : sequence of float
        Flex ADC readings.
    angles : sequence of float
        The matching reference angles, rad.
    degree : int
        Polynomial degree, 1 (linear) to 5.

    Returns
    -------
    FlexFit
        Calibration and residuals (measured angle minus fitted), rad.

    Raises
    ------
    ConfigError
        With too few pairs for the degree, non-finite data or a bad degree.

    """
    x = np.asarray(counts, dtype=float)
    y = np.asarray(angles, dtype=float)
    if not 1 <= degree <= 5:
        raise ConfigError(f'degree must lie in 1..5, got {degree}')
    if x.shape != y.shape or x.ndim != 1:
        raise ConfigError('counts and angles must be 1-D sequences of equal length')
    if len(x) < degree + 2:
        raise ConfigError(f'a degree-{degree} fit needs at least {degree + 2} pairs, got {len(x)}')
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ConfigError('calibration data must be finite')
    if np.ptp(x) == 0.0:
        raise ConfigError('calibration data must span more than one flex reading')
    poly = np.polynomial.Polynomial.fit(x, y, degree).convert()
    coefficients = tuple(float(c) for c in poly.coef) + (0.0,) * (degree + 1 - len(poly.coef))
    residuals = y - np.polynomial.polynomial.polyval(x, coefficients)
    return FlexFit(FlexCalibration(coefficients), residuals)
