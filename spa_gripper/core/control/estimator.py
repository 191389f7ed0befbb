# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The steady-state Kalman filter on [theta, theta_dot, P]."""

from __future__ import annotations

from typing import List

import numpy as np
from spa_gripper.core.control.gains import ProductionGains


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
