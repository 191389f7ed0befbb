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
from typing import Optional, TYPE_CHECKING

import numpy as np
from spa_gripper.core.errors import ModelParameterError, UnitsError

if TYPE_CHECKING:  # python-control loads lazily (see python_control)
    import control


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

    name: str
    youngs_modulus: float
    weight: float
    length: float
    second_moment_of_area: float
    damping_ratio: float = 0.6
    damping_ratio_spread: float = 0.1
    static_gain: float = 3.0e-5
    safe_pressure: float = 100.0e3
    chamber_volume: float = 15.0e-6
    max_angle: float = math.radians(120.0)
    true_natural_frequency: Optional[float] = None
    true_natural_frequency_spread: float = 0.0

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

    def pressure_for_angle(self, angle: float) -> float:
        """Return the static gauge pressure that holds ``angle`` (rad), Pa."""
        return angle / self.static_gain


@dataclass(frozen=True)
class SyringePump:
    """
    A lead-screw linear actuator pushing a syringe (paper Fig. 4).

    Attributes
    ----------
    screw_lead : float
        l, slider travel per motor revolution, m.
    bore_diameter : float
        Inside diameter of the syringe, m.
    stroke : float
        Usable plunger travel, m.
    max_motor_speed : float
        Motor speed limit, rad/s (both directions).
    tube_volume : float
        Air volume of the tubing between syringe and finger, m^3.
    atmospheric_pressure : float
        Ambient pressure, Pa absolute; the syringe is filled at it.

    """

    screw_lead: float = 0.008
    bore_diameter: float = 0.0267
    stroke: float = 0.105
    max_motor_speed: float = 100.0
    tube_volume: float = 2.0e-6
    atmospheric_pressure: float = STANDARD_ATMOSPHERE

    def __post_init__(self) -> None:
        for key in ('screw_lead', 'bore_diameter', 'stroke', 'max_motor_speed',
                    'tube_volume', 'atmospheric_pressure'):
            check_quantity(key, getattr(self, key))

    @property
    def bore_area(self) -> float:
        """A_s, inside cross-section of the syringe, m^2."""
        return math.pi * self.bore_diameter ** 2 / 4.0

    @property
    def syringe_volume(self) -> float:
        """Air volume of the full stroke, m^3."""
        return self.bore_area * self.stroke

    @property
    def max_slider_speed(self) -> float:
        """Slider speed at the motor speed limit, m/s."""
        return self.slider_speed(self.max_motor_speed)

    def slider_speed(self, motor_speed: float) -> float:
        """Eq. (7): v_s = l omega_m / (2 pi), m/s, for ``motor_speed`` in rad/s."""
        return self.screw_lead * motor_speed / (2.0 * math.pi)

    def flow_rate(self, motor_speed: float) -> float:
        """Eq. (8): Q_s = A_s v_s, m^3/s, for ``motor_speed`` in rad/s."""
        return self.bore_area * self.slider_speed(motor_speed)

    def capacitance(self, chamber_volume: float) -> float:
        """
        C_s of the air in syringe, tube and finger, m^3/Pa.

        Isothermal ideal gas linearised at rest: ``C_s = V0 / p_atm`` with
        ``V0`` the full syringe plus tube plus finger chamber volume.  The
        paper treats C_s as a constant; the simulated plant does not.
        """
        check_quantity('chamber_volume', chamber_volume)
        total = self.syringe_volume + self.tube_volume + chamber_volume
        return total / self.atmospheric_pressure

    def pressure_rate(self, motor_speed: float, chamber_volume: float) -> float:
        """Eq. (9): dP/dt = Q_s / C_s, Pa/s, for ``motor_speed`` in rad/s."""
        return self.flow_rate(motor_speed) / self.capacitance(chamber_volume)

    def gain(self, chamber_volume: float) -> float:
        """Return the pump gain g = l A_s / (2 pi C_s), Pa/rad: dP/dt per motor speed."""
        return self.pressure_rate(1.0, chamber_volume)

    def max_pressure_by_stroke(self, chamber_volume: float) -> float:
        """Gauge pressure reached isothermally by the full stroke, Pa."""
        total = self.syringe_volume + self.tube_volume + chamber_volume
        remaining = total - self.syringe_volume
        return self.atmospheric_pressure * (total / remaining - 1.0)


@dataclass(frozen=True)
class StateSpace:
    """
    Continuous state-space matrices with their state names.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        ``x' = A x + B u``, ``y = C x + D u``.
    states : tuple of str
        Names (and units) of the states.

    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple = field(default=())

    def to_control(self) -> control.StateSpace:
        """Return the python-control StateSpace."""
        return python_control().ss(self.A, self.B, self.C, self.D)


@dataclass(frozen=True)
class FullSystemModel:
    """
    Finger plus pump, eq. (12): motor speed (rad/s) in, bending (rad) out.

    Attributes
    ----------
    bending : BendingModel
        The finger's second-order model.
    pump_gain : float
        g = l A_s / (2 pi C_s), Pa/rad.

    """

    bending: BendingModel
    pump_gain: float

    def __post_init__(self) -> None:
        g = self.pump_gain
        if not math.isfinite(g) or not 1.0 <= g <= 1.0e8:
            raise UnitsError(f'pump_gain must lie in [1, 1e8] Pa/rad, got {g}')

    @classmethod
    def from_design(cls, design: ActuatorDesign, pump: SyringePump,
                    omega_n: Optional[float] = None,
                    damping_ratio: Optional[float] = None) -> 'FullSystemModel':
        """
        Build the full system of ``design`` driven by ``pump``.

        Parameters
        ----------
        design : ActuatorDesign
            The finger.
        pump : SyringePump
            Its syringe pump.
        omega_n : float, optional
            Natural frequency, rad/s (Euler-beam estimate by default).
        damping_ratio : float, optional
            zeta (nominal by default).

        """
        return cls(design.bending(omega_n, damping_ratio), pump.gain(design.chamber_volume))

    @property
    def omega_n(self) -> float:
        """Natural frequency, rad/s."""
        return self.bending.omega_n

    @property
    def damping_ratio(self) -> float:
        """Damping ratio."""
        return self.bending.damping_ratio

    @property
    def lumped_gain(self) -> float:
        """Lumped gain g b, rad/(s^3) per rad/s of motor speed: the numerator of eq. (12)."""
        return self.pump_gain * self.bending.pressure_gain

    def transfer_function(self) -> control.TransferFunction:
        """theta(s)/omega_m(s) = g b / (s (s**2 + 2 zeta wn s + wn**2))."""
        wn, z = self.omega_n, self.damping_ratio
        return python_control().tf([self.lumped_gain], [1.0, 2.0 * z * wn, wn ** 2, 0.0])

    def poles(self) -> np.ndarray:
        """Open-loop poles: 0 and -zeta wn +- j wn sqrt(1 - zeta**2), rad/s."""
        return np.concatenate([[0.0], self.bending.poles()])

    def physical_state_space(self) -> StateSpace:
        """
        State space in x = [theta (rad), theta_dot (rad/s), P (Pa gauge)].

        Outputs are the two measured quantities, theta and P.
        """
        wn, z, b = self.omega_n, self.damping_ratio, self.bending.pressure_gain
        a = np.array([[0.0, 1.0, 0.0],
                      [-wn ** 2, -2.0 * z * wn, b],
                      [0.0, 0.0, 0.0]])
        bm = np.array([[0.0], [0.0], [self.pump_gain]])
        c = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        return StateSpace(a, bm, c, np.zeros((2, 1)),
                          ('theta [rad]', 'theta_dot [rad/s]', 'P [Pa]'))

    def canonical_state_space(self) -> StateSpace:
        """
        Return the controllable canonical form, eqs. (13)-(15).

        x = [x1, x1', x1''] with theta = g b x1, B = [0, 0, 1]^T and
        C = [g b, 0, 0].
        """
        wn, z = self.omega_n, self.damping_ratio
        a = np.array([[0.0, 1.0, 0.0],
                      [0.0, 0.0, 1.0],
                      [0.0, -wn ** 2, -2.0 * z * wn]])
        bm = np.array([[0.0], [0.0], [1.0]])
        c = np.array([[self.lumped_gain, 0.0, 0.0]])
        return StateSpace(a, bm, c, np.zeros((1, 1)), ('x1', 'x1_dot', 'x1_ddot'))

    def canonical_to_physical(self) -> np.ndarray:
        """
        Matrix T with x_physical = T x_canonical.

        theta = g b x1, theta' = g b x2 and, from the bending equation,
        P = g (x3 + 2 zeta wn x2 + wn**2 x1).
        """
        wn, z, g = self.omega_n, self.damping_ratio, self.pump_gain
        gb = self.lumped_gain
        return np.array([[gb, 0.0, 0.0],
                         [0.0, gb, 0.0],
                         [g * wn ** 2, g * 2.0 * z * wn, g]])
