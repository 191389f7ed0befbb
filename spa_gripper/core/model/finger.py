# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Physical model of one soft pneumatic finger driven by a syringe pump.

Implements section III of the paper (Euler-beam natural frequency, second
order bending model, syringe-pump pressure model, third-order full system)
in SI units:

* bending: ``theta'' + 2 zeta wn theta' + wn**2 theta = b P`` with ``P`` the
  gauge pressure (Pa) and ``b = static_gain * wn**2`` (rad/(Pa s^2));
* natural frequency: ``wn = sqrt(2 E I / (M L**2))`` (rad/s);
* syringe pump: ``v_s = l omega_m / (2 pi)``, ``Q_s = A_s v_s``,
  ``dP/dt = Q_s / C_s`` (eqs. 7-9);
* full system: ``theta/omega_m = g b / (s (s**2 + 2 zeta wn s + wn**2))``
  with ``g = l A_s / (2 pi C_s)`` (Pa/rad).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Optional, Tuple, TYPE_CHECKING

import numpy as np
from spa_gripper.core.errors import ModelParameterError, UnitsError
from spa_gripper.core.model.units import (
    _RANGES, check_damping_ratio, check_quantity, DAMPING_RATIO_RANGE, python_control,
    STANDARD_GRAVITY, unit_hint)
from spa_gripper.core.parameters import param

if TYPE_CHECKING:  # python-control loads lazily (see python_control)
    import control


def natural_frequency(youngs_modulus: float, second_moment_of_area: float,
                      mass: float, length: float) -> float:
    """
    Euler-beam natural frequency of a cantilevered finger, eq. (6).

    Parameters
    ----------
    youngs_modulus : float
        E, Pa.
    second_moment_of_area : float
        I, m^4.
    mass : float
        M, kg.
    length : float
        L, m.

    Returns
    -------
    float
        ``sqrt(2 E I / (M L**2))``, rad/s.

    """
    for name, value in (('youngs_modulus', youngs_modulus), ('mass', mass),
                        ('length', length), ('second_moment_of_area', second_moment_of_area)):
        if not math.isfinite(value) or value <= 0.0:
            raise ModelParameterError(f'{name} must be positive and finite, got {value}')
    return math.sqrt(2.0 * youngs_modulus * second_moment_of_area / (mass * length ** 2))


def second_moment_for_frequency(omega_n: float, youngs_modulus: float,
                                mass: float, length: float) -> float:
    """
    Invert eq. (6): the I that gives natural frequency ``omega_n``.

    Parameters
    ----------
    omega_n : float
        Target natural frequency, rad/s.
    youngs_modulus, mass, length : float
        E (Pa), M (kg), L (m).

    Returns
    -------
    float
        ``omega_n**2 M L**2 / (2 E)``, m^4.

    """
    if not math.isfinite(omega_n) or omega_n <= 0.0:
        raise ModelParameterError(f'omega_n must be positive and finite, got {omega_n}')
    return omega_n ** 2 * mass * length ** 2 / (2.0 * youngs_modulus)


FINGERS = ('left', 'right')

RESPONSE_RESTART_GAP = 0.5
"""s: a gap between samples longer than this restarts a response driven by the measured
pressure (:meth:`BendingModel.advance_response`: the contact detector's prediction, the
calibration's level fit) from the measurement; a shorter one (lost samples, a plant held up)
is integrated through on the pressure after it.  Restarted at 0.1 s, a level's gain came out
6-14 % off when 0.12-0.2 s of samples went missing mid-level; integrated through, under 0.5 %."""
"""The gripper's fingers, in wire order."""


def bending_rows(omega_n: float, damping_ratio: float, pressure_gain: float) -> np.ndarray:
    """
    Return the bending rows of the state matrix on x = [theta, theta_dot, P].

    ``theta'' = -wn^2 theta - 2 zeta wn theta' + b P`` as the 2 x 3 block
    [[0, 1, 0], [-wn^2, -2 zeta wn, b]] (1/s, 1/s^2, rad/(Pa s^2)).
    """
    wn, z = omega_n, damping_ratio
    return np.array([[0.0, 1.0, 0.0], [-wn ** 2, -2.0 * z * wn, pressure_gain]])


@dataclass(frozen=True)
class ActuatorDesign:
    """
    One soft pneumatic finger design (a row of the paper's Table II).

    Attributes
    ----------
    name : str
        Preset name, e.g. ``design1``.
    youngs_modulus : float
        E, Pa.
    weight : float
        Weight of the finger, N (Table II prints M in newtons).
    length : float
        L, m.
    second_moment_of_area : float
        I of the equivalent beam, m^4.
    damping_ratio : float
        Nominal zeta (paper: 0.6).
    damping_ratio_spread : float
        Perturbation of zeta (paper: 0.1).
    static_gain : float
        Steady bending per gauge pressure theta/P, rad/Pa.
    safe_pressure : float
        Highest gauge pressure the finger may see, Pa.
    chamber_volume : float
        Air volume inside the finger at rest, m^3.
    max_angle : float
        Largest bending angle a command may ask for, rad.
    true_natural_frequency : float or None
        Measured wn (Table II "True"), rad/s.
    true_natural_frequency_spread : float
        Its standard deviation, rad/s.

    """

    name: str = field(metadata=param('Design name (the preset).', kind='string'))
    youngs_modulus: float = field(metadata=param(
        "Young's modulus E of the finger's silicone.", 'Pa', *_RANGES['youngs_modulus'][:2],
        hint=unit_hint('youngs_modulus')))
    weight: float = field(metadata=param(
        'Weight M of the finger (Table II prints it in N).', 'N', *_RANGES['weight'][:2],
        hint=unit_hint('weight')))
    length: float = field(metadata=param(
        'Finger length L.', 'm', *_RANGES['length'][:2], hint=unit_hint('length')))
    second_moment_of_area: float = field(metadata=param(
        'Second moment of area I of the equivalent beam.', 'm^4',
        *_RANGES['second_moment_of_area'][:2],
        hint=unit_hint('second_moment_of_area')))
    damping_ratio: float = field(default=0.6, metadata=param(
        'Nominal damping ratio zeta.', '', *DAMPING_RATIO_RANGE))
    damping_ratio_spread: float = field(default=0.1, metadata=param(
        'Perturbation of zeta between fingers (below damping_ratio).', '', 0.0,
        DAMPING_RATIO_RANGE[1]))
    static_gain: float = field(default=3.0e-5, metadata=param(
        'Steady bending per gauge pressure, theta / P.', 'rad/Pa', *_RANGES['static_gain'][:2],
        hint=unit_hint('static_gain')))
    safe_pressure: float = field(default=100.0e3, metadata=param(
        'Highest gauge pressure the finger may see.', 'Pa', *_RANGES['safe_pressure'][:2],
        hint=unit_hint('safe_pressure')))
    chamber_volume: float = field(default=15.0e-6, metadata=param(
        'Air volume inside the finger at rest.', 'm^3', *_RANGES['chamber_volume'][:2],
        hint=unit_hint('chamber_volume')))
    max_angle: float = field(default=math.radians(120.0), metadata=param(
        'Largest bending angle a command may ask for.', 'rad', 1.0e-3, math.pi))
    true_natural_frequency: Optional[float] = field(default=None, metadata=param(
        'Measured natural frequency (Table II "True", or identify\'s fit); unset: none.',
        'rad/s', 1.0e-3, 1.0e3, kind='double'))
    true_natural_frequency_spread: float = field(default=0.0, metadata=param(
        'Standard deviation of the measured natural frequency between fingers.', 'rad/s',
        0.0, 1.0e3))

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelParameterError('design name must be a non-empty string')
        for key in ('youngs_modulus', 'weight', 'length', 'second_moment_of_area',
                    'static_gain', 'safe_pressure', 'chamber_volume'):
            check_quantity(key, getattr(self, key))
        check_damping_ratio('damping_ratio', self.damping_ratio)
        spread = self.damping_ratio_spread
        if not math.isfinite(spread) or spread < 0.0 or spread >= self.damping_ratio:
            raise ModelParameterError(
                f'damping_ratio_spread must lie in [0, damping_ratio), got {spread}')
        if not math.isfinite(self.max_angle) or not 0.0 < self.max_angle <= math.pi:
            raise UnitsError(f'max_angle must lie in (0, pi] rad, got {self.max_angle}')
        if self.max_angle > self.static_gain * self.safe_pressure:
            raise ModelParameterError(
                f'max_angle {self.max_angle:.3f} rad needs more than the safe pressure '
                f'({self.static_gain * self.safe_pressure:.3f} rad at {self.safe_pressure:g} Pa)')
        if self.true_natural_frequency is not None:
            wn = self.true_natural_frequency
            if not math.isfinite(wn) or not 0.0 < wn < 1.0e3:
                raise UnitsError(f'true_natural_frequency must lie in (0, 1000) rad/s, got {wn}')
        s = self.true_natural_frequency_spread
        if not math.isfinite(s) or s < 0.0:
            raise ModelParameterError(f'true_natural_frequency_spread must be >= 0, got {s}')

    @property
    def mass(self) -> float:
        """Mass of the finger, kg (weight / standard gravity)."""
        return self.weight / STANDARD_GRAVITY

    @property
    def estimated_natural_frequency(self) -> float:
        """Natural frequency from Euler beam theory, eq. (6), rad/s."""
        return natural_frequency(self.youngs_modulus, self.second_moment_of_area,
                                 self.mass, self.length)

    @property
    def identified_natural_frequency(self) -> float:
        """Return the measured wn when there is one, else the eq. (6) estimate, rad/s."""
        if self.true_natural_frequency is not None:
            return self.true_natural_frequency
        return self.estimated_natural_frequency

    @property
    def natural_frequency_error(self) -> Optional[float]:
        """Relative error ``|true - est| / est`` of eq. (6) (Table II), or None."""
        if self.true_natural_frequency is None:
            return None
        est = self.estimated_natural_frequency
        return abs(self.true_natural_frequency - est) / est

    @property
    def max_angle_pressure(self) -> float:
        """Return the static gauge pressure that holds ``max_angle``, Pa."""
        return self.max_angle / self.static_gain

    def bending(self, omega_n: Optional[float] = None,
                damping_ratio: Optional[float] = None) -> 'BendingModel':
        """
        Return the second-order bending model of this finger.

        Parameters
        ----------
        omega_n : float, optional
            Natural frequency to use, rad/s; the Euler-beam estimate by default.
        damping_ratio : float, optional
            Damping ratio to use; the nominal one by default.

        """
        return BendingModel(
            omega_n=self.estimated_natural_frequency if omega_n is None else omega_n,
            damping_ratio=self.damping_ratio if damping_ratio is None else damping_ratio,
            static_gain=self.static_gain)


@dataclass(frozen=True)
class BendingModel:
    """
    Second-order bending model, eq. (2) with ``F/M = b P``.

    Attributes
    ----------
    omega_n : float
        Natural frequency, rad/s.
    damping_ratio : float
        zeta, dimensionless.
    static_gain : float
        theta/P at steady state, rad/Pa.

    """

    omega_n: float
    damping_ratio: float
    static_gain: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.omega_n) or not 0.0 < self.omega_n < 1.0e3:
            raise ModelParameterError(f'omega_n must lie in (0, 1000) rad/s, got {self.omega_n}')
        check_damping_ratio('damping_ratio', self.damping_ratio)
        check_quantity('static_gain', self.static_gain)

    @property
    def pressure_gain(self) -> float:
        """Pressure gain b = static_gain * wn**2, rad/(Pa s^2)."""
        return self.static_gain * self.omega_n ** 2

    def transfer_function(self) -> control.TransferFunction:
        """theta(s)/P(s) = b / (s**2 + 2 zeta wn s + wn**2), rad/Pa."""
        wn, z = self.omega_n, self.damping_ratio
        return python_control().tf([self.pressure_gain], [1.0, 2.0 * z * wn, wn ** 2])

    def poles(self) -> np.ndarray:
        """Poles -zeta wn +- j wn sqrt(1 - zeta**2), rad/s."""
        return np.roots([1.0, 2.0 * self.damping_ratio * self.omega_n, self.omega_n ** 2])

    def state_rows(self) -> np.ndarray:
        """Return the bending rows [[0, 1, 0], [-wn^2, -2 zeta wn, b]] on [theta, theta_dot, P]."""
        return bending_rows(self.omega_n, self.damping_ratio, self.pressure_gain)

    def pressure_for_angle(self, angle: float) -> float:
        """Return the static gauge pressure that holds ``angle`` (rad), Pa."""
        return angle / self.static_gain

    def advance_response(self, value: float, rate: float, target: float, duration: float,
                         max_step: float) -> Tuple[float, float]:
        """
        Advance ``y'' + 2 zeta wn y' + wn^2 y = wn^2 target`` over ``duration``.

        Semi-implicit (symplectic) Euler in equal steps of at most ``max_step`` (stable
        and without energy drift well below ``1 / omega_n``), ``target`` held throughout.
        ``y`` is in any unit (rad for a bending angle driven by ``static_gain P``).

        Parameters
        ----------
        value, rate : float
            ``y`` and ``y'`` at the start (unit, unit/s).
        target : float
            The static equivalent of the input, the unit of ``y``.
        duration, max_step : float
            How long, and the longest Euler step, s.

        Returns
        -------
        (float, float)
            ``y`` and ``y'`` at the end.

        """
        steps = max(1, math.ceil(duration / max_step - 1e-6))
        h = duration / steps
        wn2, damping = self.omega_n ** 2, 2.0 * self.damping_ratio * self.omega_n
        for _ in range(steps):
            rate += (wn2 * (target - value) - damping * rate) * h
            value += rate * h
        return value, rate
