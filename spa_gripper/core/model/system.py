# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The third-order full-system model (pump and bending) as state space."""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Optional, TYPE_CHECKING

import numpy as np
from spa_gripper.core.errors import UnitsError
from spa_gripper.core.model.finger import ActuatorDesign, BendingModel
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.model.units import python_control

if TYPE_CHECKING:  # python-control loads lazily (see python_control)
    import control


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
        a = np.vstack([self.bending.state_rows(), np.zeros((1, 3))])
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
