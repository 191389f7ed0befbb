# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The comparison laws: the paper's LQR and open loop."""

from __future__ import annotations

import numpy as np
from spa_gripper.core.control.estimator import KalmanEstimator
from spa_gripper.core.control.finger_controller import check_angle, ControllerConfig
from spa_gripper.core.control.gains import lqi_gains, paper_lqr_gains
from spa_gripper.core.model.pump import PumpGain


class PaperLqrController:
    """
    The paper's LQR (canonical state, continuous design) run at the control rate.

    The canonical state comes from the same Kalman filter as the production
    law (the paper does not say how theta_dot was obtained); the input is
    clipped to the motor limit and nothing else is added: no integral action,
    no pressure or stroke limit, the step applied as is.
    """

    def __init__(self, config: ControllerConfig, p: float = 2000.0) -> None:
        self.config = config
        model = config.model
        self.lqr = paper_lqr_gains(model, p)
        self.production = lqi_gains(model, config.dt, config.weights, config.noise)
        self.estimator = KalmanEstimator(self.production)
        self.to_canonical = np.linalg.inv(model.canonical_to_physical())
        self.pump_gain = model.pump_gain
        self.setpoint = 0.0
        self.last_rate = 0.0

    def set_setpoint(self, angle: float, t: float) -> None:
        """Step the reference to ``angle`` (rad)."""
        self.setpoint = check_angle(self.config.design, angle, 'setpoint')

    def set_reference(self, position: float, velocity: float, acceleration: float,
                      t: float) -> None:
        """Use only the position of a streamed reference (the paper has no feedforward)."""
        self.set_setpoint(position, t)

    def step(self, theta: float, pressure: float, t: float) -> float:
        """Return the motor speed (rad/s) for the measured angle and pressure."""
        x = self.estimator.update(theta, pressure, self.last_rate)
        x_can = self.to_canonical @ np.asarray(x)
        u = float(-(self.lqr.K @ x_can).item() + self.lqr.Nbar * self.setpoint)
        limit = self.config.pump.max_motor_speed
        u = min(max(u, -limit), limit)
        self.last_rate = u * self.pump_gain
        return u


class OpenLoopController:
    """
    Open loop in angle: a pressure step to the static pressure of the setpoint.

    The pump runs a proportional pressure servo on the pressure sensor (the
    paper's "open-loop control" uses the pressure sensor the same way).
    """

    def __init__(self, config: ControllerConfig, pressure_bandwidth: float = 8.0) -> None:
        self.config = config
        self.gain = PumpGain(config.pump, config.design.chamber_volume)
        self.bandwidth = pressure_bandwidth
        self.target_pressure = 0.0

    def set_setpoint(self, angle: float, t: float) -> None:
        """Command the static pressure of ``angle`` (rad)."""
        angle = check_angle(self.config.design, angle, 'setpoint')
        self.target_pressure = min(angle / self.config.design.static_gain,
                                   self.config.pressure_ceiling)

    def set_reference(self, position: float, velocity: float, acceleration: float,
                      t: float) -> None:
        """Use only the position of a streamed reference."""
        self.set_setpoint(position, t)

    def step(self, theta: float, pressure: float, t: float) -> float:
        """Return the motor speed (rad/s) of the pressure servo."""
        w = self.bandwidth * (self.target_pressure - pressure)
        limit = self.config.pump.max_motor_speed
        return min(max(w / self.gain.gain(pressure), -limit), limit)
