# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Synchronized two-finger motion and grasping, ROS-free.

:class:`Coordinator` turns arm requests (move to an angle, grasp, release,
stop) into one common, time-parametrised smooth reference for both fingers
and watches the fingers:

* **Synchronization.** The common reference runs on its own clock, which
  slows (and stops) when a free finger lags it by more than
  ``sync_lag_start`` (all of ``sync_lag_stop``), so a slow finger is waited for
  instead of left behind.
* **Contact detection** without tactile sensors: a finger that lags the
  reference by more than ``contact_lag`` while it has stopped moving, or whose
  bending deficit (the angle the bending model predicts from the measured
  pressure, minus the measured angle) exceeds ``contact_deficit`` plus
  ``contact_deficit_fraction`` of the prediction, for ``contact_confirm``
  seconds, has touched.  A touching finger switches to pressure hold at its
  contact pressure (it stops pushing) while the other closes; when both
  touch, each holds its contact pressure plus the pressure of ``squeeze``
  (a bending offset beyond the contact angle), and after ``hold_settle`` the
  state is HOLDING.
* **Outcomes.** NO_OBJECT when the fingers close fully without contact;
  FAULT on stale measurements or a pressure above the safe pressure.

The references it returns per finger are either a position point
(position, velocity, acceleration) or a pressure hold (``pressure``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Dict, Optional, Tuple

from spa_gripper.core.errors import InvalidReferenceError
from spa_gripper.core.model import ActuatorDesign, BendingModel, SyringePump
from spa_gripper.core.trajectory import plan_move, ReferencePoint, SmoothMove

FINGERS = ('left', 'right')

IDLE, MOVING, CLOSING, HOLDING, OPENING = 'IDLE', 'MOVING', 'CLOSING', 'HOLDING', 'OPENING'
NO_OBJECT, FAULT, STOPPED = 'NO_OBJECT', 'FAULT', 'STOPPED'


@dataclass(frozen=True)
class CoordinatorConfig:
    """
    Frozen coordinator configuration (angles in rad, times in s, pressures in Pa).

    Attributes
    ----------
    design : ActuatorDesign
        Finger design (nominal model for planning and contact detection).
    pump : SyringePump
        Pump (its pressure-rate limit bounds the common reference).
    close_angle : float
        Where a grasp closes to when it meets nothing.
    approach_rate_fraction : float
        Fraction of the pump's pressure rate a grasp's approach may use.
    approach_speed : float
        Peak closing speed of a grasp, rad/s: the pressure that accelerates a
        finger turns into contact force when it meets the object, so contact
        must come gently.
    move_rate_fraction : float
        The same for commanded moves and release.
    squeeze : float
        Bending offset beyond the contact angle held in a grasp.
    contact_lag, stall_speed, contact_confirm : float
        Contact by lack of progress: lag over ``contact_lag`` while slower than
        ``stall_speed`` (rad/s) for ``contact_confirm``.
    contact_deficit, contact_deficit_fraction : float
        Contact by bending deficit: deficit over ``contact_deficit`` plus this
        fraction of the predicted angle (the model's gain error).
    sync_lag_start, sync_lag_stop : float
        The common reference slows from the first lag and stops at the second.
    goal_tolerance : float
        A move is done when both fingers are this close to its goal.
    settle_timeout : float
        Longest wait for the fingers after the reference ended.
    hold_settle : float
        Time in pressure hold before HOLDING is reported.
    limit_confirm : float
        A pressure above the safe pressure for this long gives FAULT.
    stale_timeout : float
        Measurements older than this during an operation give FAULT (the
        controllers already stop their pumps after 5 sensor periods; this is
        the gripper-level verdict, tolerant of a busy machine's hiccups).

    """

    design: ActuatorDesign
    pump: SyringePump
    close_angle: float = math.radians(100.0)
    approach_rate_fraction: float = 0.5
    approach_speed: float = 0.6
    move_rate_fraction: float = 0.8
    squeeze: float = math.radians(46.0)
    contact_lag: float = math.radians(4.0)
    stall_speed: float = 0.3
    contact_confirm: float = 0.04
    contact_deficit: float = math.radians(3.0)
    contact_deficit_fraction: float = 0.2
    sync_lag_start: float = math.radians(2.0)
    sync_lag_stop: float = math.radians(6.0)
    goal_tolerance: float = math.radians(2.0)
    settle_timeout: float = 3.0
    hold_settle: float = 0.4
    stale_timeout: float = 0.5
    limit_confirm: float = 0.1

    def __post_init__(self) -> None:
        for name in ('close_angle', 'approach_speed', 'squeeze', 'contact_lag', 'stall_speed',
                     'contact_confirm',
                     'contact_deficit', 'sync_lag_start', 'sync_lag_stop', 'goal_tolerance',
                     'settle_timeout', 'hold_settle', 'stale_timeout', 'limit_confirm'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f'{name} must be positive and finite, got {value}')
        if self.close_angle > self.design.max_angle:
            raise ValueError('close_angle exceeds the design max_angle')
        if not self.sync_lag_start < self.sync_lag_stop:
            raise ValueError('sync_lag_start must be below sync_lag_stop')
        if not self.contact_lag < self.sync_lag_stop:
            raise ValueError('contact_lag must be below sync_lag_stop, or a blocked finger '
                             'would stop the reference before its contact is seen')
        for name in ('approach_rate_fraction', 'move_rate_fraction'):
            if not 0.05 <= getattr(self, name) <= 1.0:
                raise ValueError(f'{name} must lie in [0.05, 1]')
        if not 0.0 <= self.contact_deficit_fraction < 1.0:
            raise ValueError('contact_deficit_fraction must lie in [0, 1)')


@dataclass(frozen=True)
class FingerReference:
    """What one finger's controller is told: a position point, or a pressure hold."""

    point: Optional[ReferencePoint] = None
    pressure: Optional[float] = None


@dataclass
class FingerWatch:
    """Per-finger observation state."""

    theta: float = 0.0
    speed: float = 0.0
    pressure: float = 0.0
    predicted: float = 0.0
    predicted_rate: float = 0.0
    stamp: float = -math.inf
    contact: bool = False
    contact_time: Optional[float] = None
    contact_angle: Optional[float] = None
    contact_pressure: Optional[float] = None
    suspect_since: Optional[float] = None
    over_since: Optional[float] = None


class Coordinator:
    """The synchronized two-finger state machine (see the module docstring)."""

    def __init__(self, config: CoordinatorConfig, dt: float = 0.01) -> None:
        self.config = config
        self.dt = dt
        d = config.design
        self.model = BendingModel(d.true_natural_frequency or d.estimated_natural_frequency,
                                  d.damping_ratio, d.static_gain)
        self.state = IDLE
        self.message = 'ready'
        self.watch = {f: FingerWatch() for f in FINGERS}
        self.move: Optional[SmoothMove] = None
        self.clock = 0.0          # the common reference's own time
        self.last_t: Optional[float] = None
        self.goal = 0.0
        self.done_time: Optional[float] = None
        self.hold_since: Optional[float] = None
        self.peak_sync_error = 0.0
        self.sync_error = 0.0
        self.outcome: Optional[Tuple[bool, str]] = None
        self._held = dict.fromkeys(FINGERS)
        self._rest: Dict[str, FingerReference] = {}

    # -- requests ------------------------------------------------------------------------
    def _plan(self, target: float, rate_fraction: float,
              max_speed: Optional[float] = None, min_pressure: float = 0.0,
              from_lowest: bool = False) -> None:
        cfg = self.config
        thetas = [w.theta for w in self.watch.values()]
        # Opening starts at the less-closed finger: starting at the mean would first
        # drive that finger closed (and, far apart, toward the pressure ceiling).
        begin = min(thetas) if from_lowest else sum(thetas) / len(thetas)
        start = ReferencePoint(min(max(begin, 0.0), cfg.design.max_angle))
        if self.move is not None and self.state in (MOVING, CLOSING, OPENING) and \
                not from_lowest:
            start = self.move.sample(self.clock)
        rate0 = cfg.pump.gain(cfg.design.chamber_volume) * cfg.pump.max_motor_speed

        def rate(gauge: float) -> float:
            # The isothermal pump gain grows as (p / p_atm)^2.
            p = (gauge + cfg.pump.atmospheric_pressure) / cfg.pump.atmospheric_pressure
            return rate_fraction * rate0 * p * p

        self.clock = 0.0
        # A 7th-order rest-to-rest move peaks at 2.1875 x its mean speed.
        shortest = 0.05 if max_speed is None else max(
            0.05, 2.1875 * abs(target - start.position) / max_speed)
        self.move = plan_move(self.model, 0.0, start, target,
                              0.9 * cfg.design.safe_pressure, rate, min_pressure=min_pressure,
                              min_duration=shortest, max_duration=max(20.0, 2.0 * shortest))
        self.goal = target
        self.done_time = None
        self.outcome = None
        self._held = dict.fromkeys(FINGERS)

    def command(self, angle: float, t: float) -> None:
        """
        Move both fingers in sync to ``angle`` (rad).

        Raises
        ------
        InvalidReferenceError
            For a non-finite or out-of-range angle; nothing changes.

        """
        try:
            angle = float(angle)
        except (TypeError, ValueError):
            raise InvalidReferenceError(f'command must be a number, got {angle!r}') from None
        if not math.isfinite(angle) or not 0.0 <= angle <= self.config.design.max_angle:
            raise InvalidReferenceError(
                f'command {angle} rad is outside [0, {self.config.design.max_angle:.4f}] rad')
        self._refuse_when_faulted()
        self._require_fresh(t)
        self._plan(angle, self.config.move_rate_fraction)
        self._enter(MOVING, f'moving to {math.degrees(angle):.1f} deg')

    def grasp(self, t: float) -> None:
        """Close both fingers in sync until contact, then squeeze and hold."""
        self._refuse_when_faulted()
        self._require_fresh(t)
        for w in self.watch.values():
            w.contact = False
            w.contact_time = w.contact_angle = w.contact_pressure = None
            w.suspect_since = None
        self.peak_sync_error = 0.0
        self._plan(self.config.close_angle, self.config.approach_rate_fraction,
                   self.config.approach_speed)
        self.hold_since = None
        self._enter(CLOSING, 'closing')

    def release(self, t: float) -> None:
        """Open both fingers in sync (also the way out of FAULT, if the sensors are back)."""
        self._require_fresh(t)
        for w in self.watch.values():
            w.contact = False
        # Opening is the fingers' own elastic return (the pump cannot pull below ambient):
        # plan as if it could, and let the synchronizing clock wait for the slower finger.
        self._plan(0.0, self.config.move_rate_fraction, min_pressure=-math.inf,
                   from_lowest=True)
        self._enter(OPENING, 'opening')

    def stop(self, t: float) -> None:
        """Stop now: the pumps stop and the syringes hold the air they have."""
        self.move = None
        self._enter(STOPPED, 'stopped by request: pumps stopped, holding')
        self.outcome = (True, 'stopped')

    def _require_fresh(self, t: float) -> None:
        if not self._fresh(t):
            stale = [f for f, w in self.watch.items()
                     if t - w.stamp > self.config.stale_timeout]
            raise InvalidReferenceError(f'no fresh measurements from {stale}: refused')

    def _refuse_when_faulted(self) -> None:
        if self.state == FAULT:
            raise InvalidReferenceError(f'in FAULT ({self.message}); release first')

    def _enter(self, state: str, message: str) -> None:
        self.state = state
        self.message = message
        if state == IDLE and self.move is not None:
            goal = ReferencePoint(self.goal)
            self._rest = {f: FingerReference(point=goal) for f in FINGERS}
        elif state in (NO_OBJECT, FAULT, STOPPED):
            self._rest = {f: self._hold_here(f) for f in FINGERS}

    # -- measurements --------------------------------------------------------------------
    def measure(self, finger: str, theta: float, pressure: float, t: float) -> None:
        """Take a measurement of ``finger``: angle (rad), gauge pressure (Pa), time (s)."""
        w = self.watch[finger]
        if w.stamp > -math.inf and t > w.stamp:
            dt = t - w.stamp
            alpha = min(1.0, dt / 0.05)  # 50 ms low-pass on the speed
            w.speed += alpha * ((theta - w.theta) / dt - w.speed)
            # The bending model driven by the measured pressure: where a free finger would be.
            m = self.model
            acc = m.pressure_gain * pressure - m.omega_n ** 2 * w.predicted - \
                2.0 * m.damping_ratio * m.omega_n * w.predicted_rate
            w.predicted_rate += acc * dt
            w.predicted += w.predicted_rate * dt
        else:
            w.predicted = theta
            w.predicted_rate = 0.0
        w.theta, w.pressure, w.stamp = theta, pressure, t

    def measurements_fresh(self, t: float) -> bool:
        """Whether both fingers were measured within ``stale_timeout`` of ``t``."""
        return self._fresh(t)

    def _fresh(self, t: float) -> bool:
        return all(t - w.stamp <= self.config.stale_timeout for w in self.watch.values())

    # -- the loop ------------------------------------------------------------------------
    def step(self, t: float) -> Dict[str, FingerReference]:
        """Advance to time ``t`` (s); return each finger's reference."""
        cfg = self.config
        dt = self.dt if self.last_t is None else max(0.0, t - self.last_t)
        self.last_t = t
        active = self.state in (MOVING, CLOSING, HOLDING, OPENING)
        if active and not self._fresh(t):
            self._fault('measurements stale')
        for f, w in self.watch.items():
            # A limit violation is sustained (limit_confirm), not one noisy sample.
            if w.pressure > cfg.design.safe_pressure:
                if w.over_since is None:
                    w.over_since = t
                if t - w.over_since >= cfg.limit_confirm and self.state != FAULT:
                    self._fault(f'{f} pressure {w.pressure / 1e3:.1f} kPa above the safe '
                                f'{cfg.design.safe_pressure / 1e3:.1f} kPa for '
                                f'{(t - w.over_since) * 1e3:.0f} ms')
            else:
                w.over_since = None
        left, right = self.watch['left'], self.watch['right']
        self.sync_error = abs(left.theta - right.theta)
        if self.state not in (MOVING, CLOSING, OPENING, HOLDING):
            # At rest: hold where the last operation left the fingers (nothing before any).
            return dict(self._rest)
        if self.state == HOLDING:
            return {f: FingerReference(pressure=self._held[f]) for f in FINGERS}
        if self.state == CLOSING and not (left.contact or right.contact):
            self.peak_sync_error = max(self.peak_sync_error, self.sync_error)
        ref = self.move.sample(self.clock)
        # Synchronization: the slowest free finger sets the pace of the common clock.
        direction = 1.0 if self.goal >= self.move.sample(0.0).position else -1.0
        lags = [direction * (ref.position - w.theta) for w in self.watch.values()
                if not w.contact]
        lag = max(lags) if lags else 0.0
        span = cfg.sync_lag_stop - cfg.sync_lag_start
        pace = min(1.0, max(0.0, (cfg.sync_lag_stop - lag) / span))
        self.clock += pace * dt
        ref = self.move.sample(self.clock)
        point = ReferencePoint(ref.position, ref.velocity * pace, ref.acceleration * pace)
        if self.state == CLOSING:
            return self._closing(t, point, direction)
        return self._moving(t, point)

    def _hold_here(self, finger: str) -> FingerReference:
        w = self.watch[finger]
        return FingerReference(point=ReferencePoint(
            min(max(w.theta, 0.0), self.config.design.max_angle)))

    def _moving(self, t: float, point: ReferencePoint) -> Dict[str, FingerReference]:
        cfg = self.config
        finished = self.clock >= self.move.duration
        if finished:
            if self.done_time is None:
                self.done_time = t
            close = all(abs(w.theta - self.goal) <= cfg.goal_tolerance
                        for w in self.watch.values())
            late = t - self.done_time > cfg.settle_timeout
            if close or late:
                what = 'open' if self.state == OPENING else \
                    f'at {math.degrees(self.goal):.1f} deg'
                self.outcome = (close, what if close else
                                f'goal not reached within {cfg.settle_timeout:g} s '
                                f'(blocked or slow): {self._angles()}')
                self._enter(IDLE, self.outcome[1])
        return {f: FingerReference(point=point) for f in FINGERS}

    def _closing(self, t: float, point: ReferencePoint,
                 direction: float) -> Dict[str, FingerReference]:
        cfg = self.config
        out = {}
        for f, w in self.watch.items():
            if not w.contact:
                lag = direction * (point.position - w.theta)
                deficit = w.predicted - w.theta
                stalled = lag > cfg.contact_lag and abs(w.speed) < cfg.stall_speed
                pressed = deficit > cfg.contact_deficit + \
                    cfg.contact_deficit_fraction * max(w.predicted, 0.0)
                if stalled or pressed:
                    if w.suspect_since is None:
                        w.suspect_since = t
                    if t - w.suspect_since >= cfg.contact_confirm:
                        w.contact = True
                        w.contact_time = w.suspect_since
                        w.contact_angle = w.theta
                        # Hold the static pressure of the contact angle: the finger rests
                        # against the object without pushing (the pressure that moved it
                        # there was mostly accelerating it, and would become force).
                        w.contact_pressure = w.theta / cfg.design.static_gain
                else:
                    w.suspect_since = None
            if w.contact:
                out[f] = FingerReference(pressure=w.contact_pressure)
            else:
                out[f] = FingerReference(point=point)
        both = all(w.contact for w in self.watch.values())
        if both:
            if self.hold_since is None:
                self.hold_since = t
                for f, w in self.watch.items():
                    squeeze = cfg.squeeze / cfg.design.static_gain
                    self._held[f] = min(w.contact_pressure + squeeze,
                                        0.9 * cfg.design.safe_pressure)
            if t - self.hold_since >= cfg.hold_settle:
                left, right = self.watch['left'], self.watch['right']
                difference = abs(left.contact_time - right.contact_time) * 1e3
                self.outcome = (True, f'holding: contact at {math.degrees(left.contact_angle):.1f}'
                                f' / {math.degrees(right.contact_angle):.1f} deg, contact-time '
                                f'difference {difference:.0f} ms, squeeze '
                                f'{math.degrees(cfg.squeeze):.0f} deg')
                self._enter(HOLDING, self.outcome[1])
            return {f: FingerReference(pressure=self._held[f]) for f in FINGERS}
        if self.clock >= self.move.duration:
            if self.done_time is None:
                self.done_time = t
            free = [w for w in self.watch.values() if not w.contact]
            closed = all(abs(w.theta - cfg.close_angle) <= cfg.goal_tolerance for w in free)
            if closed or t - self.done_time > cfg.settle_timeout:
                touched = [f for f, w in self.watch.items() if w.contact]
                msg = 'closed fully without contact' if not touched else \
                    f'only {touched[0]} touched something; the other closed fully'
                self.outcome = (False, msg)
                self._enter(NO_OBJECT, msg)
        return out

    def _fault(self, reason: str) -> None:
        self.move = None
        self.outcome = (False, f'fault: {reason}')
        self._enter(FAULT, reason + ': pumps stopped')

    def _angles(self) -> str:
        return ', '.join(f'{f} {math.degrees(w.theta):.1f} deg' for f, w in self.watch.items())

    @property
    def pumps_stopped(self) -> bool:
        """Whether the controllers must hold their pumps at zero (FAULT, STOPPED)."""
        return self.state in (FAULT, STOPPED)
