# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The pump's limits in the finger's loop, ROS-free: pressure governor, motor, stroke.

:class:`PressureGovernor` turns a pressure-rate demand into a motor speed the pump can
give safely: the pressure approaches the ceiling (and zero gauge) no faster than a
first-order lag of a few periods, allowing for what the lagging motor still adds; the
speed is clipped to the motor's limit and to the syringe's stroke, which it tracks by
dead reckoning (the plunger position and the motor's actual speed).  It keeps only that
state; the limits come from the controller's config at each call, so a retune applies
at once.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from spa_gripper.core.model.pump import PumpGain

__all__ = ['GovernedRate', 'PressureGovernor', 'GOVERNOR_HORIZON_PERIODS',
           'CEILING_NOISE_SHARE']

GOVERNOR_HORIZON_PERIODS = 3.0
"""Periods over which the governor lets the pressure close the gap to a limit."""
CEILING_NOISE_SHARE = 0.005
"""The governor aims one sensor noise below the ceiling, at most this share of it."""


@dataclass(frozen=True)
class GovernedRate:
    """
    A demand after the governor.

    Attributes
    ----------
    rate : float
        The pressure rate the governor lets through, Pa/s (the demand inside the pressure
        limits, before the motor and stroke clips).
    omega : float
        Motor speed to command, rad/s.
    applied : float
        The pressure rate it gives at the present pressure, Pa/s.
    gain : float
        The pump's gain there, Pa/s per rad/s.
    at_floor : bool
        Whether the demand asked for less than zero gauge (the syringe cannot vent below
        ambient).

    """

    rate: float
    omega: float
    applied: float
    gain: float
    at_floor: bool


class PressureGovernor:
    """
    The pressure governor with motor and stroke limits (see the module docstring).

    Attributes
    ----------
    plunger : float
        Dead-reckoned plunger travel from the filled (ambient) end, m.
    motor_estimate : float
        The motor's actual speed, lagging its command, rad/s.

    """

    def __init__(self) -> None:
        self.plunger = 0.0
        self.motor_estimate = 0.0

    def reset_plunger(self, pump_gain: PumpGain, pressure: float) -> None:
        """Place the plunger where the gauge ``pressure`` (Pa) says it is (isothermal)."""
        self.plunger = pump_gain.plunger_for_pressure(pressure)

    def limit(self, config, pump_gain: PumpGain, demand: float, estimated: float,
              measured: float) -> GovernedRate:
        """
        Limit a pressure-rate ``demand`` (Pa/s) and turn it into a motor speed.

        ``config`` is the controller's (its ceiling, noise, period, pump, stroke margin
        and motor-lag allowance); ``estimated`` and ``measured`` are the filter's and the
        sensor's gauge pressures, Pa: the governor acts on the higher, so a filter that
        lags (after a reset, a reference jump or a late sample) cannot let the pump push
        past the ceiling the sensor already reports.
        """
        dt = config.dt
        # Approach the ceiling (and zero gauge) no faster than a first-order lag of a few
        # periods, so the law never aims past them.  Aim one sensor noise (the filter's; at
        # most CEILING_NOISE_SHARE of the ceiling) below the ceiling: held there, the
        # filter's error would otherwise carry the true pressure over it now and then (by
        # up to 0.06 % on the robustness sweep's noisier sensors).
        ceiling = config.pressure_ceiling - min(config.noise.pressure_std,
                                                CEILING_NOISE_SHARE * config.pressure_ceiling)
        horizon = GOVERNOR_HORIZON_PERIODS * dt
        gain = pump_gain.gain(estimated)
        # The motor lags its command: what it adds while it spins down (at most its speed
        # times the lag allowed for) is pressure the governor treats as already there.
        in_flight = gain * max(self.motor_estimate, 0.0) * config.motor_lag_allowance
        w = min(demand, (ceiling - max(estimated, measured) - in_flight) / horizon)
        floor = (0.0 - estimated) / horizon
        at_floor = w < floor
        w = max(w, floor)
        omega = w / gain
        pump = config.pump
        omega = min(max(omega, -pump.max_motor_speed), pump.max_motor_speed)
        travel = pump.screw_lead / (2.0 * math.pi) * dt
        # Dead reckoning drifts (motor lag, reversals); the isothermal plunger position of
        # the measured pressure is a lower bound on the true one (a leak only adds travel),
        # so never let the estimate fall below it: the syringe can always vent to ambient.
        self.plunger = max(self.plunger, pump_gain.plunger_for_pressure(estimated))
        end = pump.stroke - config.stroke_margin
        if omega > 0.0 and self.plunger + omega * travel > end:
            omega = max(0.0, (end - self.plunger) / travel)
        # The retracted end is the syringe's rest position (filled at ambient): keeping
        # a margin there would ratchet the plunger forward on noise, so clip at zero.
        if omega < 0.0 and self.plunger + omega * travel < 0.0:
            omega = min(0.0, -self.plunger / travel)
        return GovernedRate(w, omega, omega * gain, gain, at_floor)

    def advance(self, config, omega: float) -> None:
        """Move the plunger and the motor estimate one period on at the command ``omega``."""
        pump = config.pump
        travel = pump.screw_lead / (2.0 * math.pi) * config.dt
        self.plunger = min(max(self.plunger + omega * travel, 0.0), pump.stroke)
        lag = config.motor_lag_allowance
        self.motor_estimate += (omega - self.motor_estimate) * (
            min(1.0, config.dt / lag) if lag > 0.0 else 1.0)
