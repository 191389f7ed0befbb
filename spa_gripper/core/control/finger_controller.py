# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Per-finger control laws, ROS-free: production LQI, the paper's LQR, open loop.

Every controller has the same interface: ``set_setpoint(angle, t)``,
``set_reference(position, velocity, acceleration, t)`` and
``step(theta, pressure, t) -> motor speed (rad/s)``, called once per control
period with the latest measured angle (rad) and gauge pressure (Pa).

The production law (:class:`FingerController`):

1. a steady-state Kalman filter estimates ``[theta, theta_dot, P]``;
2. a reference -- a planned smooth move move for a setpoint, or the streamed
   position/velocity/acceleration of the coordinator -- gives the desired state
   and, through the bending model, the feedforward pressure and pressure rate;
3. the discrete LQI computes the pressure rate ``w = w_ff - K e - Ki z``;
4. a pressure governor caps ``w`` so that the pressure never heads above the
   ceiling (a fraction of the safe pressure) or below zero gauge;
5. the isothermal pump gain at the current pressure turns ``w`` into a motor
   speed, clipped to the motor limit and to the syringe stroke;
6. the integrator stops when the output is saturated in its direction
   (anti-windup).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
import math
from typing import Any, Mapping, Optional

import numpy as np
from spa_gripper.core.control.estimator import KalmanEstimator
from spa_gripper.core.control.gains import design_production, NoiseModel, ProductionWeights
from spa_gripper.core.control.trajectory import (
    feedforward_pressure, plan_move, ReferencePoint, SmoothMove)
from spa_gripper.core.errors import InvalidReferenceError
from spa_gripper.core.model.finger import ActuatorDesign
from spa_gripper.core.model.pump import PumpGain, SyringePump
from spa_gripper.core.model.system import FullSystemModel


HOLD_TIME_CONSTANT = 0.1
"""Time constant of the pressure servo in force control (pressure hold), s."""


@dataclass(frozen=True)
class ControllerConfig:
    """
    Frozen configuration of one finger controller.

    Attributes
    ----------
    design : ActuatorDesign
        Finger design (the controller uses its nominal zeta and static gain
        and the wn chosen by ``natural_frequency_source``, never the truth).
    pump : SyringePump
        Its pump.
    control_rate : float
        Control rate, Hz.
    pressure_ceiling_fraction : float
        The law never drives above this fraction of the safe pressure.
    plan_rate_fraction : float
        Planned moves use at most this fraction of the pump's pressure rate.
    stroke_margin : float
        Plunger travel kept free before the end of the stroke, m.
    weights : ProductionWeights
        LQI tolerances.
    noise : NoiseModel
        Kalman filter noise levels.
    min_stability_margin : float
        Required ``1 - max |eigenvalue|`` of the discrete design.
    natural_frequency_source : str
        ``'estimated'``: the Euler-beam wn of eq. (6) (the paper's model);
        ``'identified'``: the design's measured wn (Table II "True", or what
        the identification tools fitted), falling back to the estimate.

    """

    design: ActuatorDesign
    pump: SyringePump
    control_rate: float = 100.0
    pressure_ceiling_fraction: float = 0.95
    plan_rate_fraction: float = 0.9
    stroke_margin: float = 0.002
    weights: ProductionWeights = field(default_factory=ProductionWeights)
    noise: NoiseModel = field(default_factory=NoiseModel)
    min_stability_margin: float = 1.0e-3
    natural_frequency_source: str = 'identified'

    def __post_init__(self) -> None:
        if self.natural_frequency_source not in ('estimated', 'identified'):
            raise ValueError("natural_frequency_source must be 'estimated' or 'identified', "
                             f'got {self.natural_frequency_source!r}')
        if not math.isfinite(self.control_rate) or not 10.0 <= self.control_rate <= 2000.0:
            raise ValueError(f'control_rate must lie in [10, 2000] Hz, got {self.control_rate}')
        if not 0.1 <= self.pressure_ceiling_fraction <= 1.0:
            raise ValueError('pressure_ceiling_fraction must lie in [0.1, 1]')
        if not 0.05 <= self.plan_rate_fraction <= 1.0:
            raise ValueError('plan_rate_fraction must lie in [0.05, 1]')
        if not 0.0 <= self.stroke_margin < self.pump.stroke / 4.0:
            raise ValueError('stroke_margin must lie in [0, stroke / 4)')

    @property
    def dt(self) -> float:
        """Control period, s."""
        return 1.0 / self.control_rate

    @property
    def model(self) -> FullSystemModel:
        """Build the design model: nominal zeta and static gain, the chosen wn."""
        wn = None
        if self.natural_frequency_source == 'identified':
            wn = self.design.true_natural_frequency
        return FullSystemModel.from_design(self.design, self.pump, omega_n=wn)

    @property
    def pressure_ceiling(self) -> float:
        """Highest gauge pressure the law drives toward, Pa."""
        return self.pressure_ceiling_fraction * self.design.safe_pressure


CONTROLLER_PARAMETER_DEFAULTS = {
    'control_rate': 100.0, 'natural_frequency_source': 'identified',
    'pressure_ceiling_fraction': 0.95, 'plan_rate_fraction': 0.9,
    **{f'weights.{f.name}': getattr(ProductionWeights(), f.name)
       for f in fields(ProductionWeights)},
}
"""The controller's tunable parameters (node parameters and params-file keys) and defaults."""


def controller_config_from_values(design: ActuatorDesign, pump: SyringePump,
                                  values: Mapping[str, Any]) -> ControllerConfig:
    """
    Build a :class:`ControllerConfig` from flat parameter values (``weights.angle`` ...).

    Keys missing from ``values`` take :data:`CONTROLLER_PARAMETER_DEFAULTS`; keys
    it does not know are ignored (a params file carries other nodes' keys too).

    Raises
    ------
    ValueError
        For a value of the wrong type or out of range.

    """
    merged = dict(CONTROLLER_PARAMETER_DEFAULTS)
    merged.update({k: v for k, v in values.items() if k in CONTROLLER_PARAMETER_DEFAULTS})
    try:
        weights = ProductionWeights(**{k.split('.', 1)[1]: float(v) for k, v in merged.items()
                                       if k.startswith('weights.')})
        return ControllerConfig(
            design, pump, control_rate=float(merged['control_rate']),
            pressure_ceiling_fraction=float(merged['pressure_ceiling_fraction']),
            plan_rate_fraction=float(merged['plan_rate_fraction']),
            natural_frequency_source=merged['natural_frequency_source'],
            weights=weights)
    except (TypeError, ValueError) as err:
        raise ValueError(f'invalid controller parameters: {err}') from err


def check_angle(design: ActuatorDesign, value: float, what: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InvalidReferenceError(f'{what} must be a number, got {value!r}') from None
    if not math.isfinite(value):
        raise InvalidReferenceError(f'{what} must be finite, got {value}')
    if not 0.0 <= value <= design.max_angle:
        raise InvalidReferenceError(
            f'{what} {value:.4f} rad is outside [0, {design.max_angle:.4f}] rad')
    return value


def check_finite(value: float, what: str, bound: float) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InvalidReferenceError(f'{what} must be a number, got {value!r}') from None
    if not math.isfinite(value) or abs(value) > bound:
        raise InvalidReferenceError(
            f'{what} must be finite with |value| <= {bound:g}, got {value}')
    return value


class FingerController:
    """
    Production controller of one finger (discrete LQI + Kalman + limits).

    Parameters
    ----------
    config : ControllerConfig
        Frozen configuration; the design is checked at construction.

    Raises
    ------
    ControllerDesignError
        If the discrete design misses its stability margin.

    """

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        model = config.model
        self.design = design_production(model, config.dt, config.weights,
                                        config.noise, config.min_stability_margin)
        self.bending = model.bending
        self.pump_gain = PumpGain(config.pump, config.design.chamber_volume)
        self.estimator = KalmanEstimator(self.design)
        self._k = tuple(float(v) for v in self.design.K)
        self._ki = self.design.Ki
        self.integral = 0.0
        self.plunger = 0.0
        self.last_rate = 0.0        # applied pressure rate, Pa/s
        self.last_command = 0.0     # motor speed, rad/s
        self.saturated = False
        self.move: Optional[SmoothMove] = None
        self.streamed: Optional[ReferencePoint] = None
        self._last_stream_pressure: Optional[float] = None
        self._pending_setpoint: Optional[float] = None
        self.hold_pressure: Optional[float] = None
        self.reference = ReferencePoint(0.0)

    # -- references --------------------------------------------------------------------
    def set_setpoint(self, angle: float, t: float) -> None:
        """
        Move to ``angle`` (rad) along a planned smooth move that respects the limits.

        Raises
        ------
        InvalidReferenceError
            For a non-finite or out-of-range angle; nothing changes.

        """
        angle = check_angle(self.config.design, angle, 'setpoint')
        if not self.estimator.initialised:
            self._pending_setpoint = angle
            return
        self._plan(angle, t)

    def _plan(self, angle: float, t: float) -> None:
        cfg = self.config
        start = self.reference
        full_speed = cfg.plan_rate_fraction * cfg.pump.max_motor_speed

        def rate(gauge: float) -> float:
            return full_speed * self.pump_gain.gain(gauge)

        self.move = plan_move(self.bending, t, start, angle, cfg.pressure_ceiling * 0.95,
                              rate, min_pressure=0.0)
        self.streamed = None
        self.hold_pressure = None

    def set_reference(self, position: float, velocity: float, acceleration: float,
                      t: float) -> None:
        """
        Follow a streamed reference (the coordinator's), with feedforward.

        Raises
        ------
        InvalidReferenceError
            For non-finite or out-of-range values; nothing changes.

        """
        position = check_angle(self.config.design, position, 'reference position')
        velocity = check_finite(velocity, 'reference velocity', 50.0)
        acceleration = check_finite(acceleration, 'reference acceleration', 1000.0)
        self.streamed = ReferencePoint(position, velocity, acceleration)
        self.move = None
        self._pending_setpoint = None
        self.hold_pressure = None

    def set_pressure_hold(self, pressure: float, t: float) -> None:
        """
        Hold the gauge pressure at ``pressure`` (Pa): force control, e.g. a squeeze.

        Raises
        ------
        InvalidReferenceError
            For a non-finite pressure or one outside [0, pressure ceiling]; nothing changes.

        """
        pressure = check_finite(pressure, 'hold pressure', self.config.pressure_ceiling)
        if pressure < 0.0:
            raise InvalidReferenceError(f'hold pressure must be >= 0 Pa, got {pressure}')
        self.hold_pressure = pressure
        self.move = None
        self.streamed = None
        self._pending_setpoint = None

    def current_reference(self, t: float) -> ReferencePoint:
        """Return the reference in force at time ``t``."""
        if self.move is not None:
            return self.move.sample(t)
        if self.streamed is not None:
            return self.streamed
        return self.reference

    # -- the loop ----------------------------------------------------------------------
    def reset(self) -> None:
        """Restart estimation after a measurement outage (the integrator is kept)."""
        self.estimator.initialised = False
        self.last_rate = 0.0
        self.last_command = 0.0
        self._last_stream_pressure = None

    def step(self, theta: float, pressure: float, t: float) -> float:
        """
        Run one control period.

        Parameters
        ----------
        theta : float
            Measured bending angle, rad.
        pressure : float
            Measured gauge pressure, Pa.
        t : float
            Time, s.

        Returns
        -------
        float
            Motor speed command, rad/s.

        """
        cfg = self.config
        dt = cfg.dt
        first = not self.estimator.initialised
        x = self.estimator.update(theta, pressure, self.last_rate)
        if first:
            # Bumpless start: hold where the finger is, know where the plunger is.
            self.plunger = self.pump_gain.plunger_for_pressure(pressure)
            if self.move is None and self.streamed is None:
                self.reference = ReferencePoint(min(max(theta, 0.0), cfg.design.max_angle))
            if self._pending_setpoint is not None:
                self._plan(self._pending_setpoint, t)
                self._pending_setpoint = None
        if self.hold_pressure is not None:
            # Force control: a first-order pressure servo (time constant HOLD_TIME_CONSTANT);
            # the reference follows the finger so that leaving the hold is bumpless.
            self.reference = ReferencePoint(min(max(theta, 0.0), cfg.design.max_angle))
            w = (self.hold_pressure - x[2]) / HOLD_TIME_CONSTANT
            return self._apply(w, x, None, pressure)
        ref = self.current_reference(t)
        self.reference = ref
        p_ref, w_ff = feedforward_pressure(self.bending, ref)
        if self.streamed is not None:
            # A streamed reference has no jerk: differentiate the feedforward pressure.
            prev = self._last_stream_pressure
            w_ff = 0.0 if prev is None else (p_ref - prev) / dt
            self._last_stream_pressure = p_ref
        p_ref = min(max(p_ref, 0.0), cfg.pressure_ceiling)
        k0, k1, k2 = self._k
        w = w_ff - (k0 * (x[0] - ref.position) + k1 * (x[1] - ref.velocity) +
                    k2 * (x[2] - p_ref)) - self._ki * self.integral
        # Integrate the *measured* error: under model error the filter's angle is
        # biased in steady state, the sensor is not.
        angle_error = theta - ref.position
        return self._apply(w, x, angle_error, pressure)

    def _apply(self, w: float, x: np.ndarray, angle_error: Optional[float],
               measured_pressure: float) -> float:
        """
        Limit a pressure-rate demand ``w`` (Pa/s) and turn it into a motor speed (rad/s).

        ``angle_error`` (rad) is integrated unless the output is saturated in its
        direction; None (force control) leaves the integrator alone.  The governor
        acts on the higher of the estimated and the measured pressure: a filter that
        lags (after a reset, a reference jump or a late sample) must not let the pump
        push past the ceiling the sensor already reports.
        """
        cfg = self.config
        dt = cfg.dt
        ceiling = cfg.pressure_ceiling
        # Pressure governor: approach the ceiling (and zero gauge) no faster than
        # a first-order lag of a few periods, so the law never aims past them.
        horizon = 3.0 * dt
        w = min(w, (ceiling - max(x[2], measured_pressure)) / horizon)
        w = max(w, (0.0 - x[2]) / horizon)
        gain = self.pump_gain.gain(x[2])
        omega = w / gain
        limit = cfg.pump.max_motor_speed
        omega = min(max(omega, -limit), limit)
        travel = cfg.pump.screw_lead / (2.0 * math.pi) * dt
        # Dead reckoning drifts (motor lag, reversals); the isothermal plunger position of
        # the measured pressure is a lower bound on the true one (a leak only adds travel),
        # so never let the estimate fall below it: the syringe can always vent to ambient.
        self.plunger = max(self.plunger, self.pump_gain.plunger_for_pressure(x[2]))
        if omega > 0.0 and self.plunger + omega * travel > cfg.pump.stroke - cfg.stroke_margin:
            omega = max(0.0, (cfg.pump.stroke - cfg.stroke_margin - self.plunger) / travel)
        # The retracted end is the syringe's rest position (filled at ambient): keeping
        # a margin there would ratchet the plunger forward on noise, so clip at zero.
        if omega < 0.0 and self.plunger + omega * travel < 0.0:
            omega = min(0.0, -self.plunger / travel)
        applied = omega * gain
        self.saturated = abs(applied - w) > 1e-9 * max(1.0, abs(w))
        if angle_error is not None:
            pushes_further = (-self._ki * angle_error) * (w - applied) > 0.0
            if not (self.saturated and pushes_further):
                self.integral += dt * angle_error
        self.plunger = min(max(self.plunger + omega * travel, 0.0), cfg.pump.stroke)
        self.last_rate = applied
        self.last_command = omega
        return omega

    @property
    def estimate(self) -> np.ndarray:
        """Return the state estimate [theta (rad), theta_dot (rad/s), P (Pa)]."""
        return np.array(self.estimator.x, dtype=float)
