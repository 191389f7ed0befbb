# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The syringe pump: eqs. (7)-(9) and the isothermal pressure gain."""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Union

import numpy as np

from spa_gripper.core.model.units import (
    _RANGES, check_quantity, STANDARD_ATMOSPHERE, unit_hint)
from spa_gripper.core.parameters import param

ArrayOrFloat = Union[float, np.ndarray]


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

    screw_lead: float = field(default=0.008, metadata=param(
        'Lead l of the pump screw: slider travel per motor revolution.', 'm',
        *_RANGES['screw_lead'][:2],
        hint=unit_hint('screw_lead')))
    bore_diameter: float = field(default=0.0267, metadata=param(
        'Inside diameter of the syringe.', 'm', *_RANGES['bore_diameter'][:2],
        hint=unit_hint('bore_diameter')))
    stroke: float = field(default=0.105, metadata=param(
        'Usable plunger travel.', 'm', *_RANGES['stroke'][:2],
        hint=unit_hint('stroke')))
    max_motor_speed: float = field(default=100.0, metadata=param(
        'Motor speed limit, both directions (the driver clips commands to it).', 'rad/s',
        *_RANGES['max_motor_speed'][:2],
        hint=unit_hint('max_motor_speed')))
    tube_volume: float = field(default=2.0e-6, metadata=param(
        'Air volume of the tubing between syringe and finger.', 'm^3',
        *_RANGES['tube_volume'][:2],
        hint=unit_hint('tube_volume')))
    atmospheric_pressure: float = field(default=STANDARD_ATMOSPHERE, metadata=param(
        'Ambient pressure (absolute); gauge = absolute - this.', 'Pa',
        *_RANGES['atmospheric_pressure'][:2],
        hint=unit_hint('atmospheric_pressure')))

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


class PumpGain:
    """
    Isothermal pump gain at the current pressure, and plunger bookkeeping.

    With ``p V = p_atm V0`` (no leak), ``dP/dt = p A l omega / (2 pi V)`` =
    ``p**2 A l omega / (2 pi p_atm V0)``: the gain grows with pressure.
    """

    def __init__(self, pump: SyringePump, chamber_volume: float) -> None:
        self.pump = pump
        self.total_volume = pump.syringe_volume + pump.tube_volume + chamber_volume
        self._k = pump.bore_area * pump.screw_lead / (
            2.0 * math.pi * pump.atmospheric_pressure * self.total_volume)

    @property
    def rate_coefficient(self) -> float:
        """K in ``dP/dt = K p_abs**2 omega``, 1/(Pa rad)."""
        return self._k

    def gain(self, gauge: ArrayOrFloat) -> ArrayOrFloat:
        """Return dP/dt per motor speed at gauge pressure ``gauge`` (Pa; or an array), Pa/rad."""
        p_atm = self.pump.atmospheric_pressure
        if isinstance(gauge, np.ndarray):
            # Element by element the same operations as for one pressure (a planner's grid).
            p_abs = np.maximum(gauge, -0.5 * p_atm) + p_atm
        else:
            p_abs = max(gauge, -0.5 * p_atm) + p_atm
        return self._k * p_abs * p_abs

    def plunger_for_pressure(self, gauge: float) -> float:
        """Plunger position that gives ``gauge`` isothermally from ambient, m."""
        p_abs = max(gauge, 0.0) + self.pump.atmospheric_pressure
        volume = self.total_volume * self.pump.atmospheric_pressure / p_abs
        x = (self.total_volume - volume) / self.pump.bore_area
        return min(max(x, 0.0), self.pump.stroke)
