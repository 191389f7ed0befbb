# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Simulated plant: the truth model the controllers never see.

The truth differs from the controller's linear model on purpose:

* per-finger natural frequency drawn from the design's *true* wn and its spread
  (Table II), damping ratio drawn from 0.6 +- 0.1, static gain off by up to
  +-15 % (the model-gain error that integral action must remove);
* isothermal ideal gas in syringe + tube + finger: ``p V = n`` with the volume
  shrinking as the plunger advances, so the pump gain grows with pressure;
* a small laminar leak, the syringe's finite stroke (hard stops), a motor speed
  limit and a first-order motor lag;
* a flex sensor with noise and ADC quantization, and a ratiometric 0-80 psi
  pressure sensor on a 10-bit ADC (clipped to its range);
* a command watchdog: a pump command older than ``command_timeout`` stops the
  motor.

Everything is seeded: the same seed gives the same fingers and the same noise.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np
from scipy.linalg import expm
from spa_gripper.core.errors import ModelParameterError
from spa_gripper.core.model.command_gate import COMMAND_DEADLINE, PumpCommandGate
from spa_gripper.core.model.finger import ActuatorDesign, bending_rows, FINGERS
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.model.units import PRESSURE_SENSOR_FULL_SCALE, STANDARD_GRAVITY
from spa_gripper.core.parameters import ParameterSpec
from spa_gripper.core.sim.objects import (
    FINGER_SPACING, FINGER_TIP_STIFFNESS, GraspObject, OBJECTS, SLIDE_DAMPING, TABLE_FRICTION,
    tip_travel)


PRESSURE_SENSOR_RANGE = PRESSURE_SENSOR_FULL_SCALE
"""Full scale of the simulated pressure sensor, Pa gauge (the rig's: 0-80 psi)."""


@dataclass(frozen=True)
class SensorModel:
    """
    Flex and pressure sensor characteristics (ASSUMPTION: typical parts).

    Attributes
    ----------
    flex_noise_std : float
        White noise on the bending angle, rad.
    flex_resolution : float
        Angle per flex ADC count, rad (a divider spanning ~480 counts over 120 deg).
    pressure_noise_std : float
        White noise on the pressure reading, Pa.
    pressure_range : float
        Sensor full scale, Pa gauge (80 psi).
    adc_counts : int
        ADC full scale (10-bit Arduino ADC).
    sample_period : float
        Sensor sample period, s (100 Hz).

    """

    flex_noise_std: float = math.radians(0.15)
    flex_resolution: float = math.radians(0.25)
    pressure_noise_std: float = 300.0
    pressure_range: float = PRESSURE_SENSOR_RANGE
    adc_counts: int = 1023
    sample_period: float = 0.01

    @property
    def pressure_resolution(self) -> float:
        """Pa per pressure ADC count (0.5-4.5 V ratiometric output on 0-5 V)."""
        return self.pressure_range / (0.8 * self.adc_counts)


@dataclass(frozen=True)
class FingerTruth:
    """
    The true parameters of one simulated finger.

    Attributes
    ----------
    omega_n : float
        True natural frequency, rad/s.
    damping_ratio : float
        True damping ratio.
    static_gain : float
        True theta/P, rad/Pa.
    chamber_volume : float
        Finger air volume, m^3.
    leak_time_constant : float
        Pressure decay time constant of the leak at fixed volume, s.
    motor_time_constant : float
        First-order lag of the motor speed, s.

    """

    omega_n: float
    damping_ratio: float
    static_gain: float
    chamber_volume: float
    leak_time_constant: float = 300.0
    motor_time_constant: float = 0.01

    @classmethod
    def nominal(cls, design: ActuatorDesign) -> 'FingerTruth':
        """Return the truth equal to the design's true wn and nominal zeta and gain."""
        wn = design.identified_natural_frequency
        return cls(wn, design.damping_ratio, design.static_gain, design.chamber_volume)

    @classmethod
    def draw(cls, design: ActuatorDesign, rng: np.random.Generator,
             gain_error: float = 0.15) -> 'FingerTruth':
        """
        Draw one finger from the design's family.

        Parameters
        ----------
        design : ActuatorDesign
            The design whose true wn (and spread) and zeta (and spread) are used.
        rng : numpy.random.Generator
            Seeded generator.
        gain_error : float
            Half-width of the uniform relative static-gain error.

        Returns
        -------
        FingerTruth
            A finger with wn ~ N(true, spread), zeta ~ U(zeta -+ spread) and the
            static gain scaled by U(1 -+ gain_error).

        """
        base = cls.nominal(design)
        wn = rng.normal(base.omega_n, design.true_natural_frequency_spread)
        zeta = rng.uniform(design.damping_ratio - design.damping_ratio_spread,
                           design.damping_ratio + design.damping_ratio_spread)
        gain = design.static_gain * rng.uniform(1.0 - gain_error, 1.0 + gain_error)
        leak = rng.uniform(200.0, 600.0)
        return replace(base, omega_n=max(wn, 0.1), damping_ratio=zeta, static_gain=gain,
                       leak_time_constant=leak)


@dataclass
class FingerState:
    """Mutable state of one simulated finger (SI units)."""

    theta: float = 0.0          # rad
    theta_dot: float = 0.0      # rad/s
    plunger: float = 0.0        # m, 0 = retracted (full of air)
    motor_speed: float = 0.0    # rad/s, actual
    gas: float = 0.0            # p V, Pa m^3 (isothermal: proportional to moles)


def whole_substeps(time: float, substep: float) -> Tuple[int, float]:
    """
    Split ``time`` into the whole sub-steps due now and the remainder to carry.

    Parameters
    ----------
    time : float
        Time not yet integrated, s (>= 0).
    substep : float
        Integration sub-step, s.

    Returns
    -------
    tuple
        (sub-steps, remainder in s, under one sub-step).

    """
    # A nanosecond's tolerance: 0.01 s is 10 sub-steps of 1 ms, not 9 and a remainder.
    steps = int(time / substep + 1e-6)
    return steps, max(time - steps * substep, 0.0)


class FingerPlant:
    """
    One finger with its syringe pump, integrated with fixed sub-steps.

    Per sub-step of ``substep`` seconds: the motor lag and the plunger travel
    exactly (the commanded speed is held), the leak exactly for the mid-step
    volume, and the bending exactly for a pressure linear over the sub-step
    (matrix exponential, first-order hold).  The only approximation is the
    pressure's curvature within a sub-step: second order, under 1e-6 rad over
    a 5 s run at 1 ms (``benchmarks/sim_speed.py`` measures it).
    """

    def __init__(self, truth: FingerTruth, pump: SyringePump, substep: float = 0.001) -> None:
        if not 0.0 < substep <= 0.01:
            raise ModelParameterError(f'substep must lie in (0, 0.01] s, got {substep}')
        self.truth = truth
        self.pump = pump
        self.substep = substep
        self.total_volume = pump.syringe_volume + pump.tube_volume + truth.chamber_volume
        self.min_volume = self.total_volume - pump.syringe_volume
        wn, z = truth.omega_n, truth.damping_ratio
        b = truth.static_gain * wn ** 2
        # Exact discretisation of [theta, theta_dot] for a gauge pressure that varies
        # linearly over the sub-step (first-order hold): the augmented state
        # [theta, theta_dot, P, dP/dt] has a constant pressure rate over one sub-step.
        big = np.zeros((4, 4))
        big[:2, :3] = bending_rows(wn, z, b)
        big[2, 3] = 1.0
        phi = expm(big * substep)
        tau = truth.motor_time_constant
        motor_decay = math.exp(-substep / tau)
        lead = pump.screw_lead / (2.0 * math.pi)   # plunger travel per motor radian, m
        p_atm = pump.atmospheric_pressure
        # Every constant of the sub-step in one tuple: one unpack per advance(), not 19
        # attribute lookups.  Plunger travel of an exponentially settling motor over one
        # sub-step is exact: lead (cmd h + (speed - cmd) tau (1 - e^(-h / tau))).
        self._constants = (
            *map(float, phi[:2, :2].ravel()),                      # bending transition
            float(phi[0, 2]), float(phi[1, 2]),                    # on P at the start
            float(phi[0, 3]) / substep, float(phi[1, 3]) / substep,  # on the change of P
            pump.bore_area, pump.stroke, p_atm, self.total_volume, motor_decay,
            lead * substep, lead * tau * (1.0 - motor_decay),
            math.exp(-substep / truth.leak_time_constant),         # leak over one sub-step
            p_atm * self.total_volume, 0.5 * p_atm * pump.bore_area, pump.max_motor_speed)
        # Time given to advance() and not yet integrated, s (under one sub-step).  Rounding
        # each call to whole sub-steps instead let the finger's clock and its physics part:
        # a real-time wrapper calling with every elapsed time lost or gained up to half a
        # sub-step per call (about 5 % of the time at three calls per 10 ms period).
        self._unintegrated = 0.0
        self.state = FingerState()
        self.interlock_trips = 0   # sub-steps the pressure interlock held the motor
        self.reset()

    def reset(self, theta: float = 0.0) -> None:
        """Return to rest: syringe retracted, ambient pressure, finger at ``theta``."""
        self._unintegrated = 0.0
        self.state = FingerState(theta=theta, gas=self.pump.atmospheric_pressure
                                 * self.total_volume)

    @property
    def volume(self) -> float:
        """Air volume now, m^3."""
        return self.total_volume - self.pump.bore_area * self.state.plunger

    @property
    def pressure(self) -> float:
        """Return the true gauge pressure, Pa."""
        return self.state.gas / self.volume - self.pump.atmospheric_pressure

    def advance(self, duration: float, motor_command: float,
                contact_pressure: float = 0.0, pressure_limit: float = math.inf) -> None:
        """
        Integrate ``duration`` seconds with the motor commanded at ``motor_command``.

        Parameters
        ----------
        duration : float
            Time to advance, s.  Whole sub-steps are integrated; the remainder (under one
            sub-step) is carried to the next call, so the finger lives exactly the time
            it is given, whatever the durations.
        motor_command : float
            Commanded motor speed, rad/s; clipped to the motor's speed limit.
        contact_pressure : float
            An object's reaction on the finger, as the gauge pressure it cancels, Pa.
        pressure_limit : float
            The firmware's pressure interlock, Pa gauge: while the pressure is at or
            above it the motor may only retract (inf: no interlock).

        """
        (p00, p01, p10, p11, g0, g1, r0, r1, area, stroke, p_atm, total, decay,
         lead_settled, lead_transient, leak, ambient_full, ambient_half_area,
         limit) = self._constants
        cmd = float(motor_command)
        if not -limit <= cmd <= limit:   # also false for NaN
            cmd = 0.0 if cmd != cmd else math.copysign(limit, cmd)
        if not duration >= 0.0 or duration == math.inf:   # also false for NaN
            raise ValueError(f'duration must be finite and >= 0, got {duration}')
        steps, self._unintegrated = whole_substeps(self._unintegrated + duration, self.substep)
        if steps == 0:
            return
        s = self.state
        # Locals in the loop: attribute stores on the state object cost more than the maths.
        th, om, x, w, gas = s.theta, s.theta_dot, s.plunger, s.motor_speed, s.gas
        offset = p_atm + contact_pressure
        limit_gauge = pressure_limit - contact_pressure
        gauge = gas / (total - area * x) - offset
        trips = 0
        for _ in range(steps):
            target = cmd
            if cmd > 0.0 and gauge >= limit_gauge:
                # Interlock: checked every sub-step like a firmware loop, whatever the host
                # says; the driver is cut (a stepper stops within a step).
                target = 0.0
                if w > 0.0:
                    w = 0.0
                trips += 1
            # Motor: first-order lag, exact; the plunger integrates it exactly.
            x0 = x
            x += lead_settled * target + lead_transient * (w - target)
            w = target + (w - target) * decay
            if x >= stroke:
                x = stroke
                if w > 0.0:
                    w = 0.0
            elif x <= 0.0:
                x = 0.0
                if w < 0.0:
                    w = 0.0
            # Laminar leak to ambient, d(pV)/dt = -(pV - p_atm V) / tau, exact for the
            # mid-step volume.
            ambient = ambient_full - ambient_half_area * (x0 + x)
            gas = ambient + (gas - ambient) * leak
            new_gauge = gas / (total - area * x) - offset
            rate = new_gauge - gauge
            th, om = (p00 * th + p01 * om + g0 * gauge + r0 * rate,
                      p10 * th + p11 * om + g1 * gauge + r1 * rate)
            gauge = new_gauge
        s.theta, s.theta_dot, s.plunger, s.motor_speed, s.gas = th, om, x, w, gas
        self.interlock_trips += trips


@dataclass(frozen=True)
class Measurement:
    """One sensor sample of one finger: what the Arduino would report."""

    theta: float       # rad, flex sensor after calibration
    pressure: float    # Pa gauge, pressure sensor after calibration
    flex_raw: int      # flex ADC counts
    pressure_raw: int  # pressure ADC counts


class Sensors:
    """Flex and pressure sensors with noise, quantization and range limits."""

    BATCH = 512
    """Standard-normal draws taken from the generator at a time (one call, not one per sample)."""

    def __init__(self, model: SensorModel, rng: np.random.Generator) -> None:
        self.model = model
        self.rng = rng
        self._normals: List[float] = []

    def _normal(self) -> float:
        """Return the next standard-normal draw (batched: numpy's per-call cost dominates)."""
        if not self._normals:
            self._normals = self.rng.standard_normal(self.BATCH).tolist()
            self._normals.reverse()
        return self._normals.pop()

    def flex_counts(self, theta: float) -> int:
        """Return flex ADC counts for ``theta`` (rad), with noise, clipped to the ADC."""
        m = self.model
        noisy = theta + m.flex_noise_std * self._normal()
        # Zero angle sits at count 100 so that small negative bends stay readable.
        counts = int(round(noisy / m.flex_resolution)) + 100
        return min(max(counts, 0), m.adc_counts)

    def flex_angle(self, counts: int) -> float:
        """Linear calibration of the simulated flex sensor, counts to rad."""
        return (counts - 100) * self.model.flex_resolution

    def pressure_counts(self, gauge: float) -> int:
        """Return pressure ADC counts for ``gauge`` (Pa), ratiometric 0.5-4.5 V."""
        m = self.model
        noisy = gauge + m.pressure_noise_std * self._normal()
        fraction = 0.1 + 0.8 * noisy / m.pressure_range
        counts = int(round(fraction * m.adc_counts))
        return min(max(counts, 0), m.adc_counts)

    def pressure_gauge(self, counts: int) -> float:
        """Calibration of the pressure sensor, counts to Pa gauge (clipped to 0-80 psi)."""
        m = self.model
        fraction = counts / m.adc_counts
        gauge = (fraction - 0.1) / 0.8 * m.pressure_range
        return min(max(gauge, 0.0), m.pressure_range)

    def sample(self, plant: FingerPlant) -> Measurement:
        """Sample both sensors of ``plant`` now."""
        flex = self.flex_counts(plant.state.theta)
        pressure = self.pressure_counts(plant.pressure)
        return Measurement(self.flex_angle(flex), self.pressure_gauge(pressure), flex, pressure)


class GripperPlant:
    """
    N fingers, their pumps and sensors, with a per-finger command watchdog.

    Parameters
    ----------
    design : ActuatorDesign
        The finger design (the family the truths are drawn from).
    pump : SyringePump
        The syringe pump of every finger.
    finger_names : sequence of str
        Names, e.g. ``('left', 'right')``.
    seed : int
        Seed of every random draw (truths and sensor noise).
    truths : sequence of FingerTruth, optional
        Explicit truths instead of drawing them.
    sensor_model : SensorModel, optional
        Sensor characteristics.
    command_timeout : float
        A command older than this stops the motor, s.
    command_deadline : float
        A non-zero command applies only while the measurement it answers (its
        ``measured_at``) is younger than this, s (inf: no deadline, as in-process
        callers that measure and command in one step).
    substep : float
        Integration sub-step, s.
    pressure_limit : float, optional
        The device's pressure interlock, Pa gauge (default: the design's safe
        pressure): at or above it a motor may only retract, whatever is commanded.
        This is the lowest layer that can enforce the limit (the firmware).
    static_gain_scales : sequence of float, optional
        Per finger, the truth's static gain times this (a finger weaker or stronger
        than its design); the draw and the noise stream stay the seed's.
    motor_time_constant : float, optional
        Every motor's lag behind its command, s (default: the truths'); the draw and
        the noise stream stay the seed's.
    gain_error : float
        Drawn truths' static gain is the design's times U(1 -+ gain_error) (see
        :meth:`FingerTruth.draw`); the rest of the draw is the seed's whatever it is.

    """

    def __init__(self, design: ActuatorDesign, pump: SyringePump,
                 finger_names: Sequence[str] = ('left', 'right'), seed: int = 0,
                 truths: Optional[Sequence[FingerTruth]] = None,
                 sensor_model: Optional[SensorModel] = None,
                 command_timeout: float = 0.2, substep: float = 0.001,
                 command_deadline: float = math.inf,
                 pressure_limit: Optional[float] = None,
                 static_gain_scales: Optional[Sequence[float]] = None,
                 motor_time_constant: Optional[float] = None,
                 gain_error: float = 0.15) -> None:
        if not finger_names or len(set(finger_names)) != len(finger_names):
            raise ModelParameterError(f'finger names must be unique, got {finger_names}')
        if not math.isfinite(command_timeout) or command_timeout <= 0.0:
            raise ModelParameterError(f'command_timeout must be > 0 s, got {command_timeout}')
        if pressure_limit is None:
            pressure_limit = design.safe_pressure
        if not (pressure_limit > 0.0):
            raise ModelParameterError(f'pressure_limit must be > 0 Pa, got {pressure_limit}')
        self.pressure_limit = float(pressure_limit)
        rng = np.random.default_rng(seed)
        if truths is None:
            truths = [FingerTruth.draw(design, rng, gain_error) for _ in finger_names]
        if len(truths) != len(finger_names):
            raise ModelParameterError('one truth per finger is required')
        if static_gain_scales is not None:
            # Scaled after the draw: the seed's noise stream is the unscaled run's.
            scales = [float(k) for k in static_gain_scales]
            if len(scales) != len(truths) or not all(k > 0.0 for k in scales):
                raise ModelParameterError(f'static_gain_scales needs one positive value per '
                                          f'finger {tuple(finger_names)}, got {scales}')
            truths = [replace(t, static_gain=t.static_gain * k) for t, k in zip(truths, scales)]
        if motor_time_constant is not None:
            if not motor_time_constant > 0.0:
                raise ModelParameterError(f'motor_time_constant must be > 0 s, got '
                                          f'{motor_time_constant}')
            truths = [replace(t, motor_time_constant=float(motor_time_constant)) for t in truths]
        self.design = design
        self.pump = pump
        self.names: Tuple[str, ...] = tuple(finger_names)
        self.fingers = [FingerPlant(t, pump, substep) for t in truths]
        self.sensors = Sensors(sensor_model or SensorModel(), rng)
        self.gate = PumpCommandGate(len(self.names), command_deadline, pump.max_motor_speed,
                                    command_timeout)
        self.time = 0.0
        self._unintegrated = 0.0   # with an object: time not yet sub-stepped, s
        self.obj: Optional[GraspObject] = None
        self.object_offset = 0.0        # m, toward the right finger
        self.object_start_offset = 0.0
        self.lifting = False
        self.contact_forces = [0.0] * len(self.names)
        self.contact_times: List[Optional[float]] = [None] * len(self.names)

    def place_object(self, obj: Optional[GraspObject], offset: float = 0.0) -> None:
        """
        Put ``obj`` between the fingers, ``offset`` m toward the right one (None removes it).

        Raises
        ------
        ModelParameterError
            Unless the gripper has exactly a left and a right finger, or if the
            object does not fit between the open fingers.

        """
        if obj is not None:
            if self.names != ('left', 'right'):
                raise ModelParameterError('objects need a left and a right finger')
            if obj.width / 2.0 + abs(offset) >= FINGER_SPACING / 2.0:
                raise ModelParameterError(f'{obj.name} does not fit between the fingers')
        self.obj = obj
        self.object_offset = offset
        self.object_start_offset = offset   # m: where reset_world puts it back
        self.lifting = False
        self.contact_forces = [0.0] * len(self.names)
        self.contact_times = [None] * len(self.names)

    def reset_world(self, offset: Optional[float] = None) -> None:
        """
        Put every finger back at rest and the object back on the table.

        The fingers straight with their syringes retracted at ambient pressure, the motors
        stopped and the pumps' commands cleared; the object (if any) where it started, or
        ``offset`` m toward the right finger.  The truths, the clock and the sensor noise
        stream go on.

        Raises
        ------
        ModelParameterError
            If the object does not fit at ``offset``; nothing changes then.

        """
        if self.obj is not None:
            where = self.object_start_offset if offset is None else float(offset)
            self.place_object(self.obj, where)   # raises before anything changes
        elif offset is not None:
            raise ModelParameterError('no object to place')
        for finger in self.fingers:
            finger.reset()
        self.gate.zero()
        self._unintegrated = 0.0

    def index(self, name: str) -> int:
        """Return the index of finger ``name``; raise KeyError for an unknown finger."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f'unknown finger {name!r}; fingers are {list(self.names)}') from None

    @property
    def command_timeout(self) -> float:
        """Return the watchdog: a command received longer ago stops the motor, s."""
        return math.inf if self.gate.timeout is None else self.gate.timeout

    @command_timeout.setter
    def command_timeout(self, value: float) -> None:
        self.gate.timeout = None if value == math.inf else value

    def set_command(self, name: str, motor_speed: float,
                    measured_at: Optional[float] = None) -> float:
        """
        Take a pump command for finger ``name``; return the speed now in force.

        Parameters
        ----------
        name : str
            Finger name.
        motor_speed : float
            Motor speed, rad/s (positive pressurizes); clipped to the motor limit.
        measured_at : float, optional
            Plant time of the measurement the command answers, s (now by default).
            Past ``command_deadline`` a non-zero command holds the motor at zero.

        Raises
        ------
        KeyError
            For an unknown finger.
        ValueError
            For a non-finite command; the previous command stays in force.

        """
        i = self.index(name)
        value = float(motor_speed)
        if not math.isfinite(value):
            raise ValueError(f'pump command for {name} must be finite, got {value}')
        return self.gate.take(i, value, self.time if measured_at is None else measured_at,
                              self.time)

    def command(self, name: str) -> float:
        """Return the command in force for ``name`` (0 when stale or expired), rad/s."""
        return self.gate.speed(self.index(name), self.time)

    def command_is_stale(self, name: str) -> bool:
        """Whether finger ``name``'s last command is older than the timeout."""
        return self.gate.received_age(self.index(name), self.time) > self.command_timeout

    def advance(self, duration: float) -> None:
        """Advance every finger by ``duration`` seconds under the commands in force."""
        if not math.isfinite(duration) or duration < 0.0:
            raise ValueError(f'duration must be finite and >= 0, got {duration}')
        if duration == 0.0:
            return
        if self.obj is not None:
            self._advance_with_object(duration)
            return
        for name, finger in zip(self.names, self.fingers):
            finger.advance(duration, self.command(name), pressure_limit=self.pressure_limit)
        self.time += duration

    def _advance_with_object(self, duration: float) -> None:
        """Sub-step both fingers together: contact forces couple them through the object."""
        obj = self.obj
        length = self.design.length
        commands = [self.command(n) for n in self.names]
        dt = self.fingers[0].substep
        steps, self._unintegrated = whole_substeps(self._unintegrated + duration, dt)
        half_gap = (FINGER_SPACING - obj.width) / 2.0
        static = TABLE_FRICTION * obj.mass * STANDARD_GRAVITY
        ratio = obj.stiffness / FINGER_TIP_STIFFNESS
        for k in range(steps):
            forces = []
            for i, finger in enumerate(self.fingers):
                truth, st = finger.truth, finger.state
                side = -1.0 if i == 0 else 1.0
                gap = half_gap + side * -self.object_offset
                penetration = tip_travel(st.theta, length) - gap
                pressure = 0.0
                force = 0.0
                if penetration > 0.0:
                    wn2 = truth.omega_n ** 2
                    spring = obj.stiffness * penetration
                    # Contact damping at half critical for the stiffened finger.
                    accel = wn2 * spring / (FINGER_TIP_STIFFNESS * length) + \
                        math.sqrt(wn2 * (1.0 + ratio)) * st.theta_dot
                    # The reported force is the object's spring: the damping term only
                    # keeps the stiffened contact from ringing (the 2nd-order finger model
                    # has no physical tip mass to make an impact force with).
                    force = spring
                    pressure = accel / (truth.static_gain * wn2)
                    if self.contact_times[i] is None:
                        self.contact_times[i] = self.time + k * dt
                finger.advance(dt, commands[i], pressure, self.pressure_limit)
                forces.append(force)
            net = forces[0] - forces[1]   # positive pushes the object toward the right finger
            friction = 0.0 if self.lifting else static
            if abs(net) > friction:
                self.object_offset += math.copysign(abs(net) - friction, net) / SLIDE_DAMPING * dt
            self.contact_forces = forces
        self.time += duration

    def measure(self) -> List[Measurement]:
        """Sample every finger's sensors now."""
        return [self.sensors.sample(f) for f in self.fingers]


SIM_PLANT_PARAMETERS = (
    ParameterSpec('seed', 'int', 0, '', 'Seed of the truth draw and the sensor noise.', 0,
                  2 ** 31 - 1, read_only=True),
    ParameterSpec('sensor_rate', 'double', 100.0, 'Hz', 'Publishing rate of the sensors.', 1.0,
                  1000.0, read_only=True),
    ParameterSpec('command_timeout', 'double', 0.2, 's', 'A pump command older than this '
                  'stops the motor (the firmware watchdog).', 0.01, 5.0, read_only=True),
    ParameterSpec('command_deadline', 'double', COMMAND_DEADLINE, 's', 'A non-zero pump '
                  'command applies only while the sample it answers (its stamp) is younger '
                  'than this; otherwise the motor is held at zero and the command counted.',
                  0.005, 1.0, read_only=True),
    ParameterSpec('fingers', 'string_array', FINGERS, '', 'The simulated fingers.',
                  choices=FINGERS, read_only=True),
    ParameterSpec('object', 'string', '', '', 'Object placed between the fingers (empty: none).',
                  choices=('',) + tuple(sorted(OBJECTS)), read_only=True),
    ParameterSpec('object_offset', 'double', 0.0, 'm', 'Where the object sits, toward the '
                  'right finger (a change takes effect at the next sim/reset).', -0.04, 0.04),
    ParameterSpec('static_gain_scale', 'double_array', [1.0, 1.0], '', 'Per finger (in the '
                  'order of fingers), the drawn true static gain times this: a finger weaker '
                  'or stronger than its design (0.6: a target near the ceiling is out of '
                  'reach).', 0.2, 3.0, read_only=True),
    ParameterSpec('motor_time_constant', 'double', FingerTruth.motor_time_constant, 's',
                  "Every motor's lag behind its "
                  'command (first order; 0.04: a motor four times slower than the preset).',
                  0.001, 0.2, read_only=True),
    ParameterSpec('timing_log', 'string', '', '', 'File to write, at shutdown, the plant time '
                  'of every sample and every pump command received (empty: none; see '
                  'spa_gripper.core.sim.timing_replay).', read_only=True),
)
"""The sim_plant node's own parameters (besides ``design_preset``, ``design.*``, ``pump.*``)."""
