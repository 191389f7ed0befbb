# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The steady-state Kalman filter on [theta, theta_dot, P], and the static-gain estimate."""

from __future__ import annotations

import math
from typing import List

import numpy as np
from spa_gripper.core.control.gains import ProductionGains
from spa_gripper.core.control.shaped_move import small_matrix_exponential
from spa_gripper.core.model.finger import BendingModel


class KalmanEstimator:
    """
    Steady-state Kalman filter on [theta, theta_dot, P] with input dP/dt.

    The per-sample update is unrolled on Python floats: at three states numpy's
    per-call overhead and temporary arrays cost more than the arithmetic.
    """

    def __init__(self, design: ProductionGains) -> None:
        self._a = tuple(float(v) for v in np.asarray(design.Ad).ravel())
        self._b = tuple(float(v) for v in np.asarray(design.Bd).ravel())
        self._m = tuple(float(v) for v in np.asarray(design.kalman_gain).ravel())
        self.x = [0.0, 0.0, 0.0]
        self.initialised = False

    def reset(self, theta: float, pressure: float) -> None:
        """Start from a measurement at rest."""
        self.x = [float(theta), 0.0, float(pressure)]
        self.initialised = True

    def update(self, theta: float, pressure: float, last_input: float) -> List[float]:
        """
        Predict with the last applied pressure rate, correct with y = [theta, P].

        Parameters
        ----------
        theta : float
            Measured angle, rad.
        pressure : float
            Measured gauge pressure, Pa.
        last_input : float
            Pressure rate applied over the last period, Pa/s.

        Returns
        -------
        list of float
            The estimate [theta (rad), theta_dot (rad/s), P (Pa)] (the filter's own list).

        """
        if not self.initialised:
            self.reset(theta, pressure)
            return self.x
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = self._a
        b0, b1, b2 = self._b
        m00, m01, m10, m11, m20, m21 = self._m
        x0, x1, x2 = self.x
        p0 = a00 * x0 + a01 * x1 + a02 * x2 + b0 * last_input
        p1 = a10 * x0 + a11 * x1 + a12 * x2 + b1 * last_input
        p2 = a20 * x0 + a21 * x1 + a22 * x2 + b2 * last_input
        e0 = theta - p0
        e1 = pressure - p2
        self.x = [p0 + m00 * e0 + m01 * e1, p1 + m10 * e0 + m11 * e1, p2 + m20 * e0 + m21 * e1]
        return self.x


GAIN_RATIO_LIMITS = (0.6, 1.6)
"""Range the static-gain estimate is kept in (true / model); the presets' spread is 15 %."""


class StaticGainEstimator:
    """
    How much more (or less) the finger bends than its model: true / model static gain.

    The model is driven by the *measured* pressure, so its angle ``theta_m`` is what a
    finger exactly on the model would do under the pressure the real one got, whatever
    the loop did.  With the true gain ``g`` times the model's (and wn, zeta near the
    model's) the finger bends ``theta = g theta_m``; ``g`` is the least-squares ratio of
    the two with exponential forgetting (time constant ``memory``), over samples where
    ``|theta_m|`` is at least ``min_angle`` (near zero the ratio is all noise and
    sensor offset).  It needs numpy only (the controller node runs it).

    Parameters
    ----------
    model : BendingModel
        The controller's bending model.
    dt : float
        Sample period, s.
    memory : float
        Forgetting time constant, s.
    min_angle : float
        Smallest model angle that counts, rad.

    """

    def __init__(self, model: BendingModel, dt: float, memory: float = 0.5,
                 min_angle: float = math.radians(3.0)) -> None:
        big = np.zeros((3, 3))
        big[:2, :] = model.state_rows() * dt
        phi = small_matrix_exponential(big)
        self._a = (float(phi[0, 0]), float(phi[0, 1]), float(phi[1, 0]), float(phi[1, 1]))
        self._g = (float(phi[0, 2]), float(phi[1, 2]))
        self._static_gain = model.static_gain
        self._forget = math.exp(-dt / memory)
        self._min_angle = min_angle
        self._cross = 0.0
        self._square = 0.0
        self.model_angle = 0.0
        self._model_rate = 0.0
        self.ratio = 1.0
        self.initialised = False

    def restart(self) -> None:
        """Restart the model after a measurement outage (the ratio learnt is kept)."""
        self.initialised = False

    def update(self, theta: float, pressure: float, learn: bool = True) -> float:
        """
        Advance the model with the measured pressure and, if ``learn``, refine the ratio.

        Parameters
        ----------
        theta : float
            Measured angle, rad.
        pressure : float
            Measured gauge pressure, Pa.
        learn : bool
            False while the finger may be stopped by an object (its angle then says
            nothing about its gain): the model runs on, the ratio stays.

        Returns
        -------
        float
            The ratio, true / model static gain, within :data:`GAIN_RATIO_LIMITS`.

        """
        if not self.initialised:
            # At rest on the measured pressure.
            self.model_angle, self._model_rate = self._static_gain * pressure, 0.0
            self.initialised = True
        else:
            a00, a01, a10, a11 = self._a
            g0, g1 = self._g
            x0, x1 = self.model_angle, self._model_rate
            self.model_angle = a00 * x0 + a01 * x1 + g0 * pressure
            self._model_rate = a10 * x0 + a11 * x1 + g1 * pressure
        m = self.model_angle
        if learn and abs(m) >= self._min_angle and math.isfinite(theta):
            self._cross = self._forget * self._cross + m * theta
            self._square = self._forget * self._square + m * m
            low, high = GAIN_RATIO_LIMITS
            self.ratio = min(max(self._cross / self._square, low), high)
        return self.ratio
