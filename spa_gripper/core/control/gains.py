# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Gain design with python-control: the paper's LQR and the production LQI.

Two designs live here:

* :func:`paper_lqr_gains` -- the paper's formulation (section IV-B): canonical
  state, ``Q = p diag(1, 0.1, 0)``, ``R = 1``, ``K`` from the continuous
  algebraic Riccati equation, the reference pre-gain
  ``Nbar = -1 / (C (A - B K)^-1 B)`` and the Lyapunov check ``V = x^T Y x``.
* :func:`lqi_gains` -- what runs on the hardware: physical state
  ``[theta, theta_dot, P]`` plus the integral of the angle error, discrete
  time at the control rate, input the pressure rate ``dP/dt`` (the node turns
  it into a motor speed with the isothermal pump gain at the current
  pressure), and a steady-state Kalman filter that estimates ``theta_dot``
  from the measured angle and pressure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import TYPE_CHECKING

import numpy as np
from spa_gripper.core.errors import ControllerDesignError
from spa_gripper.core.model.system import FullSystemModel
from spa_gripper.core.model.units import python_control
from spa_gripper.core.parameters import param

if TYPE_CHECKING:
    import control


@dataclass(frozen=True)
class PaperLqr:
    """
    The paper's continuous LQR in controllable canonical coordinates.

    Attributes
    ----------
    K : numpy.ndarray
        State feedback gain, shape (1, 3): ``u = -K x + Nbar r``.
    Y : numpy.ndarray
        Riccati solution (the Lyapunov matrix), shape (3, 3).
    Nbar : float
        Reference pre-gain.
    closed_loop_poles : numpy.ndarray
        Eigenvalues of ``A - B K``, rad/s.
    lyapunov_derivative : numpy.ndarray
        ``(A - B K)^T Y + Y (A - B K)``, negative definite when stable.
    model : FullSystemModel
        The design model.

    """

    K: np.ndarray
    Y: np.ndarray
    Nbar: float
    closed_loop_poles: np.ndarray
    lyapunov_derivative: np.ndarray
    model: FullSystemModel

    def closed_loop(self) -> control.StateSpace:
        """Return the reference-to-angle closed loop ``(A - B K, B Nbar, C)``."""
        ss = self.model.canonical_state_space()
        return python_control().ss(ss.A - ss.B @ self.K, ss.B * self.Nbar, ss.C, 0.0)


def paper_lqr_gains(model: FullSystemModel, p: float = 2000.0) -> PaperLqr:
    """
    Design the paper's LQR (eqs. 13-20).

    Parameters
    ----------
    model : FullSystemModel
        Full-system model (canonical form is built from it).
    p : float
        Weight scale in ``Q = p diag(1, 0.1, 0)``; the authors use 2000.

    Returns
    -------
    PaperLqr
        Gains, Riccati solution, pre-gain and the Lyapunov check.

    Raises
    ------
    ControllerDesignError
        If ``p`` is not positive, the Riccati solution is not positive
        definite or the closed loop is not asymptotically stable.

    """
    if not math.isfinite(p) or p <= 0.0:
        raise ControllerDesignError(f'LQR weight p must be positive, got {p}')
    ss = model.canonical_state_space()
    q = p * np.diag([1.0, 0.1, 0.0])
    r = np.array([[1.0]])
    k, y, poles = python_control().lqr(ss.A, ss.B, q, r)
    k = np.asarray(k, dtype=float)
    y = np.asarray(y, dtype=float)
    a_cl = ss.A - ss.B @ k
    if np.any(np.real(poles) >= 0.0):
        raise ControllerDesignError(f'paper LQR closed loop is not stable: poles {poles}')
    if np.min(np.linalg.eigvalsh((y + y.T) / 2.0)) <= 0.0:
        raise ControllerDesignError('Riccati solution Y is not positive definite')
    v_dot = a_cl.T @ y + y @ a_cl
    nbar = -1.0 / float((ss.C @ np.linalg.solve(a_cl, ss.B)).item())
    return PaperLqr(k, y, nbar, np.asarray(poles), v_dot, model)


@dataclass(frozen=True)
class LqiWeights:
    """
    LQI weights, as Bryson-style tolerances (the state or input size that costs 1).

    Attributes
    ----------
    angle : float
        Angle error, rad.
    angular_rate : float
        Angular rate error, rad/s.
    pressure : float
        Pressure error, Pa.
    integral : float
        Integral of the angle error, rad s.
    pressure_rate : float
        Control input, the pressure rate, Pa/s.

    """

    angle: float = field(default=math.radians(1.0), metadata=param(
        'LQI tolerance on the angle error (smaller: tighter).', 'rad', 1.0e-4, 1.0))
    angular_rate: float = field(default=2.0, metadata=param(
        'LQI tolerance on the angular-rate error.', 'rad/s', 1.0e-3, 100.0))
    pressure: float = field(default=40.0e3, metadata=param(
        'LQI tolerance on the pressure error.', 'Pa', 10.0, 1.0e6))
    integral: float = field(default=math.radians(0.5), metadata=param(
        'LQI tolerance on the integral of the angle error.', 'rad s', 1.0e-5, 10.0))
    pressure_rate: float = field(default=60.0e3, metadata=param(
        'LQI tolerance on the input, the pressure rate.', 'Pa/s', 10.0, 1.0e7))


@dataclass(frozen=True)
class NoiseModel:
    """
    Noise levels behind the steady-state Kalman filter.

    Attributes
    ----------
    angle_std : float
        Flex sensor noise incl. quantization, rad.
    pressure_std : float
        Pressure sensor noise incl. quantization, Pa.
    acceleration_std : float
        Unmodelled angular acceleration (model error, contact), rad/s^2.
    pressure_rate_std : float
        Unmodelled pressure rate (leak, pump-gain error), Pa/s.
    model_error_angle : float
        The unmodelled acceleration is at least ``wn**2`` times this, rad: a static gain
        off by x % under an angle theta leaves x % of ``wn**2 theta`` unexplained, so a
        stiff finger's model errs by more rad/s^2 than a soft one's (Design 4, wn 10.4
        rad/s, gets 27 rad/s^2; Designs 1-3 keep ``acceleration_std``).

    """

    angle_std: float = math.radians(0.2)
    pressure_std: float = 450.0
    acceleration_std: float = 3.0
    pressure_rate_std: float = 8.0e3
    model_error_angle: float = 0.25

    def acceleration_for(self, omega_n: float) -> float:
        """Unmodelled acceleration for natural frequency ``omega_n``, rad/s^2."""
        return max(self.acceleration_std, self.model_error_angle * omega_n ** 2)


@dataclass(frozen=True)
class LqiGains:
    """
    Discrete LQI gains and Kalman filter of one finger.

    Attributes
    ----------
    dt : float
        Control period, s.
    Ad, Bd : numpy.ndarray
        Discrete plant, state [theta, theta_dot, P], input dP/dt (Pa/s).
    K : numpy.ndarray
        Gain on the state error, shape (3,).
    Ki : float
        Gain on the integral of the angle error.
    kalman_gain : numpy.ndarray
        Steady-state filter (update) gain, shape (3, 2), measurements [theta, P].
    closed_loop_eigenvalues : numpy.ndarray
        Eigenvalues of the augmented discrete closed loop.
    estimator_eigenvalues : numpy.ndarray
        Eigenvalues of the filter error dynamics.
    model : FullSystemModel
        The design model.

    """

    dt: float
    Ad: np.ndarray
    Bd: np.ndarray
    K: np.ndarray
    Ki: float
    kalman_gain: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    estimator_eigenvalues: np.ndarray
    model: FullSystemModel

    @property
    def stability_margin(self) -> float:
        """Return ``1 - max |eigenvalue|`` over controller and filter."""
        radius = max(np.max(np.abs(self.closed_loop_eigenvalues)),
                     np.max(np.abs(self.estimator_eigenvalues)))
        return 1.0 - float(radius)


def lqi_gains(model: FullSystemModel, dt: float,
              weights: LqiWeights = LqiWeights(),
              noise: NoiseModel = NoiseModel(),
              min_margin: float = 1.0e-3) -> LqiGains:
    """
    Design the production discrete LQI and its steady-state Kalman filter.

    Parameters
    ----------
    model : FullSystemModel
        Design model (nominal wn, zeta and static gain).
    dt : float
        Control period, s.
    weights : LqiWeights
        LQI tolerances.
    noise : NoiseModel
        Filter noise levels.
    min_margin : float
        Required ``1 - max |eigenvalue|`` of the discrete closed loop and filter.

    Returns
    -------
    LqiGains
        Gains, filter and the eigenvalues they give.

    Raises
    ------
    ControllerDesignError
        If the period or a weight is invalid, or the closed loop or filter
        eigenvalues are not inside the unit circle by ``min_margin``.

    """
    if not math.isfinite(dt) or not 1.0e-4 <= dt <= 0.1:
        raise ControllerDesignError(f'control period must lie in [1e-4, 0.1] s, got {dt}')
    for name in ('angle', 'angular_rate', 'pressure', 'integral', 'pressure_rate'):
        value = getattr(weights, name)
        if not math.isfinite(value) or value <= 0.0:
            raise ControllerDesignError(f'weight {name} must be positive, got {value}')
    # The physical state space with the pressure rate (not the motor speed) as input.
    physical = model.physical_state_space()
    c = physical.C
    bm = np.array([[0.0], [0.0], [1.0]])
    control = python_control()
    plant_d = control.c2d(control.ss(physical.A, bm, c, np.zeros((2, 1))), dt,
                          method='zoh')
    ad, bd = np.asarray(plant_d.A), np.asarray(plant_d.B)
    # Augment with z[k+1] = z[k] + dt (theta[k] - r[k]).
    aa = np.zeros((4, 4))
    aa[:3, :3] = ad
    aa[3, 0] = dt
    aa[3, 3] = 1.0
    ba = np.vstack([bd, [[0.0]]])
    q = np.diag([1.0 / weights.angle ** 2, 1.0 / weights.angular_rate ** 2,
                 1.0 / weights.pressure ** 2, 1.0 / weights.integral ** 2])
    r = np.array([[1.0 / weights.pressure_rate ** 2]])
    try:
        k_aug, _, cl_eig = control.dlqr(aa, ba, q, r)
    except Exception as err:  # noqa: B902 - python-control raises several types
        raise ControllerDesignError(f'discrete Riccati solve failed: {err}') from err
    k_aug = np.asarray(k_aug, dtype=float).ravel()
    # Steady-state Kalman filter: process noise enters theta_ddot and P_dot.
    g = np.array([[0.0, 0.0], [dt, 0.0], [0.0, dt]])
    qn = np.diag([noise.acceleration_for(model.bending.omega_n) ** 2,
                  noise.pressure_rate_std ** 2])
    rn = np.diag([noise.angle_std ** 2, noise.pressure_std ** 2])
    try:
        _, p_prior, _ = control.dlqe(ad, g, c, qn, rn)
    except Exception as err:  # noqa: B902
        raise ControllerDesignError(f'Kalman filter design failed: {err}') from err
    p_prior = np.asarray(p_prior, dtype=float)
    m = p_prior @ c.T @ np.linalg.inv(c @ p_prior @ c.T + rn)
    est_eig = np.linalg.eigvals(ad - ad @ m @ c)
    design = LqiGains(dt, ad, bd, k_aug[:3], float(k_aug[3]), m,
                      np.asarray(cl_eig), est_eig, model)
    if design.stability_margin < min_margin:
        raise ControllerDesignError(
            f'discrete design refused: max |eigenvalue| = {1.0 - design.stability_margin:.6f} '
            f'leaves less than the required margin {min_margin} inside the unit circle')
    return design
