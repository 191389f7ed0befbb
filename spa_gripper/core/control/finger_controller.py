# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The production per-finger controller, ROS-free (the paper's LQR and open loop: baselines.py).

:class:`FingerController` is called once per sample: ``step(theta, pressure, t)`` returns
the motor speed (rad/s) for the measured angle (rad) and gauge pressure (Pa).  It follows
one :class:`ControlMode` at a time: a setpoint (``set_setpoint``: a move planned to it), the
coordinator's streamed reference (``follow``), or a held pressure (force control).

1. A steady-state Kalman filter estimates ``[theta, theta_dot, P]``.
2. A setpoint is planned as a shaped move (the model's response to a feasible pressure) or,
   where none fits, a smooth one, inside the ceiling share and the pump's rate; the move's
   clock is paced to the finger (it slows while the finger lags), and a move under way is
   replanned once for a motor found slow or a finger found weak (the policy, the clock and
   the replans: :mod:`~spa_gripper.core.control.planning`).
3. The reference gives the desired state and, through the bending model, the feedforward
   pressure and pressure rate (led by the learnt motor lag).
4. The discrete LQI computes the pressure rate ``w = w_ff - K e - Ki z`` (anti-windup: the
   integrator stops when the output saturates in its direction or asks for less than zero
   gauge, and leaks during a move).
5. A governor caps ``w`` so that the pressure stays between zero gauge and the ceiling; the
   isothermal pump gain at the present pressure turns it into a motor speed, clipped to the
   motor limit and to the syringe stroke (plunger dead reckoning:
   :mod:`~spa_gripper.core.control.governor`).
6. Online estimates: the finger's static-gain ratio and the motor lag; the reach monitor
   reports a target beyond what the ceiling bends the finger to
   (:mod:`~spa_gripper.core.control.reach`).
"""

from __future__ import annotations

from concurrent.futures import Executor, Future
import dataclasses
from dataclasses import dataclass, field
import enum
import math
from typing import Any, List, Mapping, Optional, Tuple, Union

import numpy as np
from spa_gripper.core.control.estimator import (
    KalmanEstimator, MotorLagEstimator, StaticGainEstimator)
from spa_gripper.core.control.gain_cache import lqi_gains_cached
from spa_gripper.core.control.gains import LqiWeights, NoiseModel
from spa_gripper.core.control.governor import PressureGovernor
from spa_gripper.core.control.planning import (
    MoveProfile, PacedClock, plan_reference_move, ReplanReason, ReplanSupervision, swings_past)
from spa_gripper.core.control.reach import ReachMonitor
from spa_gripper.core.control.shaped_move import GRID_STEP, ShapedMove
from spa_gripper.core.control.trajectory import (
    feedforward_pressure, FingerReference, ReferencePoint, SmoothMove)
from spa_gripper.core.errors import InvalidReferenceError
from spa_gripper.core.model.command_gate import COMMAND_DEADLINE
from spa_gripper.core.model.finger import ActuatorDesign, BendingModel, FINGERS
from spa_gripper.core.model.pump import PumpGain, SyringePump
from spa_gripper.core.model.system import FullSystemModel
from spa_gripper.core.parameters import (
    check_fields, field_specs, param, ParameterSpec, values_for)


HOLD_TIME_CONSTANT = 0.1
"""Time constant of the pressure servo in force control (pressure hold), s."""

SMOOTH_GRID_POINTS = 81
"""Points a smooth move is sampled at for the replan checks (80 intervals)."""

REFERENCE_SPEED_LIMIT = 50.0
"""rad/s: the largest streamed reference velocity taken (beyond any finger's reach)."""

REFERENCE_ACCELERATION_LIMIT = 1000.0
"""rad/s^2: the largest streamed reference acceleration taken."""


class ControlMode(enum.StrEnum):
    """What a :class:`FingerController` follows (one at a time)."""

    IDLE = 'idle'
    """Holds its reference (where the finger was when control started)."""
    PENDING_SETPOINT = 'pending_setpoint'
    """A setpoint came before the first measurement: planned from there."""
    PLANNED_MOVE = 'planned_move'
    """A smooth move planned for a setpoint (its end is then held)."""
    STREAMED = 'streamed'
    """The coordinator's streamed reference point."""
    PRESSURE_HOLD = 'pressure_hold'
    """A gauge pressure held (force control)."""


MAX_CATCH_UP = 5
"""
Most control periods a step makes up for, when samples went missing before it.

A sample lost on the link (or merged by a late read) leaves the last command applied for
two periods; a step that took it for one would let the filter, the gain model and the
plunger fall a period behind the finger.  Beyond this many the node's stale-data handling
restarts estimation anyway, and a step that comes more than the command deadline after the
last restarts it itself (the node's own stall is hidden from its stale check).
"""
LATE_COMMAND = 0.5
"""Share of the period after its sample beyond which a command counts as late (the motor-lag
estimate then does not read its delay as lag; tuning: benchmarks/README.md)."""
LAG_DEADBAND = 0.0075
"""How far the motor-lag estimate may stray from ``motor_lag`` before the lead follows, s."""
SLOW_MOTOR_MARGIN = 0.02
"""How far the motor-lag estimate must exceed ``motor_lag`` for the motor to count as slow, s
(wider than :data:`LAG_DEADBAND`: a first ramp's estimate strays; tuning: benchmarks/README.md)."""
MOVE_INTEGRAL_LEAK = 0.5
"""Time constant with which the integrator forgets while a planned move runs, s (a finger
damped less than the model charges it on the way and sags short after the landing;
tuning: benchmarks/README.md)."""


class NaturalFrequencySource(enum.StrEnum):
    """Where the controller's natural frequency comes from (``natural_frequency_source``)."""

    IDENTIFIED = 'identified'
    """The design's measured wn (``design.true_natural_frequency``, else the estimate)."""
    ESTIMATED = 'estimated'
    """The Euler-beam wn of the paper's eq. (6)."""


NATURAL_FREQUENCY_SOURCES = tuple(s.value for s in NaturalFrequencySource)
"""The values ``natural_frequency_source`` takes."""
REFERENCE_PROFILES = tuple(p.value for p in (MoveProfile.SMOOTH, MoveProfile.SHAPED,
                                             MoveProfile.SHAPED_FALLS))
"""How setpoint moves are planned (see ``reference_profile``)."""
PACE_LAG_START = math.radians(0.75)
"""A finger this far behind its planned move (rad) starts to slow the move's clock."""
PACE_LAG_STOP = math.radians(2.5)
"""This far behind (rad), the move's clock stops until the finger catches up."""
MIN_MODEL_DAMPING_RATIO = 0.1
"""The lowest ``model_damping_ratio`` taken (0 aside: the design's); below, a fit went wrong."""
FEEDFORWARD_LEAD = 0.01
"""
How far ahead along a planned move, beyond the motor's lag, the feedforward is taken, s.

The pressure follows the motor speed a period late (zero-order hold) and the motor its
command by its lag: a feedforward on time arrives late at every turn of the profile, so
it is taken this much plus the lag (``motor_lag``, or its online estimate) ahead
(tuning: benchmarks/README.md).
"""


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
        Planned moves use at most this fraction of the pump's pressure rate while the
        motor is as quick as ``motor_lag`` says.
    slow_motor_rate_fraction : float
        The fraction once the motor is found slower than ``motor_lag`` (its online
        estimate beyond :data:`SLOW_MOTOR_MARGIN`); a move under way is replanned at it
        once.
    stroke_margin : float
        Plunger travel kept free before the end of the stroke, m.
    motor_lag_allowance : float
        Motor lag the pressure governor allows for, s: it counts the pressure the
        motor will still add while it spins down as already there.
    weights : LqiWeights
        LQI tolerances.
    noise : NoiseModel
        Kalman filter noise levels.
    min_stability_margin : float
        Required ``1 - max |eigenvalue|`` of the discrete design.
    natural_frequency_source : str
        ``'estimated'``: the Euler-beam wn of eq. (6) (the paper's model);
        ``'identified'``: the design's measured wn (Table II "True", or what
        the identification tools fitted), falling back to the estimate.
    reference_profile : str
        How setpoint moves are planned: ``'shaped'`` (the default; near-time-optimal:
        the model under a bang-bang pressure profile,
        :mod:`~spa_gripper.core.control.shaped_move`; a smooth move where no profile
        fits), ``'smooth'`` (a 7th-order polynomial sized by the limits) or
        ``'shaped_falls'`` (shaped when the angle falls, smooth when it rises).
    gain_adaptation : bool
        Learn the finger's static gain relative to the model from its own moves
        (:class:`~spa_gripper.core.control.estimator.StaticGainEstimator`) and run the
        filter, the feedforward and the LQI on the finger as it is.
    motor_lag : float
        The motor's lag behind its command, s (first order): how far the feedforward
        leads, and the prior of the online estimate.
    motor_lag_adaptation : bool
        Estimate the motor's lag from the pressure it delivers
        (:class:`~spa_gripper.core.control.estimator.MotorLagEstimator`) and lead by it.

    """

    design: ActuatorDesign
    pump: SyringePump
    control_rate: float = field(default=100.0, metadata=param(
        'Control (and design) rate; should match the sensor rate.', 'Hz', 10.0, 2000.0))
    pressure_ceiling_fraction: float = field(default=0.95, metadata=param(
        'The law never drives above this fraction of the safe pressure (the coordinator '
        'holds and plans at most its own ceiling_fraction, which must not exceed it).', '',
        0.1, 1.0))
    plan_rate_fraction: float = field(default=0.9, metadata=param(
        "Planned moves use at most this fraction of the pump's pressure rate while the motor "
        'is as quick as motor_lag says (the rest is the headroom of the loop).', '', 0.05, 1.0))
    slow_motor_rate_fraction: float = field(default=0.75, metadata=param(
        'The plan rate once the motor is found slower than motor_lag (by more than 20 ms): '
        'a slow motor needs more headroom; a move under way is replanned at it once (at most '
        'plan_rate_fraction).', '', 0.05, 1.0))
    stroke_margin: float = 0.002
    motor_lag_allowance: float = field(default=0.05, metadata=param(
        'Motor lag the pressure governor allows for: the pressure the pump adds while the '
        'motor spins down counts as already there (covers the lag of a rig not yet '
        'identified).', 's', 0.0, 0.5))
    weights: LqiWeights = field(default_factory=LqiWeights)
    noise: NoiseModel = field(default_factory=NoiseModel)
    min_stability_margin: float = 1.0e-3
    natural_frequency_source: str = field(default='identified', metadata=param(
        "identified: the design's measured wn (design.true_natural_frequency, else the "
        'estimate); estimated: the Euler-beam wn of eq. (6).', '',
        choices=NATURAL_FREQUENCY_SOURCES))
    reference_profile: str = field(default='shaped', metadata=param(
        'Setpoint moves: shaped (near-time-optimal: a bang-bang pressure profile with '
        'rounded corners and a gentle brake), smooth (7th-order polynomial sized by the '
        'limits: slower, least overshoot), shaped_falls (shaped only when the angle falls).',
        '', choices=REFERENCE_PROFILES))
    gain_adaptation: bool = field(default=True, metadata=param(
        "Learn the finger's static gain (true / model) from its free moves and plan, feed "
        'forward and filter with it; frozen while the coordinator streams (an object may '
        'stop the finger) and in a pressure hold.'))
    motor_lag: float = field(default=0.01, metadata=param(
        "The motor's lag behind its command (first order): the planned moves' feedforward "
        'leads by it (plus 10 ms), and the online estimate starts from it.', 's', 0.0, 0.12))
    motor_lag_adaptation: bool = field(default=True, metadata=param(
        "Estimate the motor's lag from the pressure it delivers against the rate commanded, "
        'and lead the feedforward by the estimate (a rig slower than identified is caught '
        'on its first move).'))
    model_damping_ratio: float = field(default=0.0, metadata=param(
        "The bending model's damping ratio the law and its plans are designed on; 0: the "
        "design's nominal zeta. The coordinator's calibration sets each finger's measured "
        'one (it publishes it on <finger>/calibrated_damping_ratio).', '', 0.0, 1.5))

    def __post_init__(self) -> None:
        check_fields(self)
        check_fields(self.weights)
        if 0.0 < self.model_damping_ratio < MIN_MODEL_DAMPING_RATIO:
            raise ValueError(f"model_damping_ratio must be 0 (the design's) or at least "
                             f'{MIN_MODEL_DAMPING_RATIO}, got {self.model_damping_ratio}')
        if not 0.0 <= self.stroke_margin < self.pump.stroke / 4.0:
            raise ValueError('stroke_margin must lie in [0, stroke / 4)')

    @property
    def dt(self) -> float:
        """Control period, s."""
        return 1.0 / self.control_rate

    @property
    def model(self) -> FullSystemModel:
        """Build the design model: the chosen wn and zeta, the nominal static gain."""
        wn = None
        if self.natural_frequency_source == NaturalFrequencySource.IDENTIFIED:
            wn = self.design.true_natural_frequency
        return FullSystemModel.from_design(self.design, self.pump, omega_n=wn,
                                           damping_ratio=self.model_damping_ratio or None)

    @property
    def pressure_ceiling(self) -> float:
        """Highest gauge pressure the law drives toward, Pa."""
        return self.pressure_ceiling_fraction * self.design.safe_pressure


CONTROLLER_PARAMETERS = tuple(field_specs(ControllerConfig))
"""The controller's tunable parameters (node parameters and params-file keys)."""


def controller_config_from_values(design: ActuatorDesign, pump: SyringePump,
                                  values: Mapping[str, Any]) -> ControllerConfig:
    """
    Build a :class:`ControllerConfig` from flat parameter values (``weights.angle`` ...).

    Keys missing from ``values`` keep the defaults of :data:`CONTROLLER_PARAMETERS`;
    keys it does not know are ignored (a params file carries other nodes' keys too).

    Raises
    ------
    ConfigError
        For a value of the wrong type or out of range.

    """
    checked = {s.name: s.check(values[s.name]) for s in CONTROLLER_PARAMETERS
               if s.name in values}
    return ControllerConfig(design, pump, **values_for(ControllerConfig, checked))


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


def _move_profile(model: BendingModel, move: Union[ShapedMove, SmoothMove]
                  ) -> Tuple[np.ndarray, np.ndarray, float]:
    """
    Return a move's reference angle and feedforward pressure on a grid, and the grid's step.

    (rad, Pa, s): a shaped move's own grid; a smooth move sampled at :data:`SMOOTH_GRID_POINTS`.
    """
    if isinstance(move, ShapedMove):
        return move.angle, move.pressure, GRID_STEP
    pos, vel, acc, jerk = move.sample_grid(np.linspace(0.0, 1.0, SMOOTH_GRID_POINTS))
    pressure = feedforward_pressure(model, ReferencePoint(pos, vel, acc, jerk))[0]
    return pos, pressure, move.duration / (SMOOTH_GRID_POINTS - 1)


BUILT_FROM_CONFIG = frozenset({'config', 'planner', 'gains', 'bending', 'pump_gain', 'estimator',
                               'lag_estimate', '_move_leak', '_k', '_ki'})
"""FingerController attributes a retune builds anew from its config; it carries all the others."""


@dataclass(frozen=True)
class PlanRequest:
    """
    What a move is planned from: everything :func:`plan_request` reads of the controller.

    Attributes
    ----------
    angle : float
        Target, rad.
    t : float
        When it was asked for (the move's start), s.
    start : ReferencePoint
        The reference in force then.
    replan : ReplanReason or None
        Why a move under way is planned again (None: a new setpoint).
    fraction : float
        Share of the motor's top speed the plan may use.
    ratio : float
        The finger's static-gain ratio then (the plan runs in effective pressure).
    shaped : bool
        Whether a shaped move is tried first.

    """

    angle: float
    t: float
    start: ReferencePoint
    replan: Optional[ReplanReason]
    fraction: float
    ratio: float
    shaped: bool


PlannedProfile = Tuple[Union[ShapedMove, SmoothMove], np.ndarray, np.ndarray, float]
"""A planned move with its reference angle (rad) and feedforward pressure (Pa) on a grid, and
the grid's step (s)."""


def plan_request(bending: BendingModel, pump_gain: PumpGain, config: ControllerConfig,
                 request: PlanRequest) -> Optional[PlannedProfile]:
    """
    Plan the move ``request`` asks for: shaped where one fits, else smooth.

    Pure (reads nothing but its arguments), so a planner thread may run it while the loop
    goes on.  Returns None for a replan whose target the learnt gain reads out of reach
    (the move under way then stands).
    """
    move = plan_reference_move(
        bending, request.t, request.start, request.angle, ceiling=config.pressure_ceiling,
        full_speed=request.fraction * config.pump.max_motor_speed, pump_gain=pump_gain,
        shaped=request.shaped, ratio=request.ratio,
        # The learnt gain, early in a first move, may read the target out of reach (it
        # is biased low then): the move under way stands, and a later step, on a gain
        # learnt further, may try again (a smooth move instead crept toward a 90 deg
        # target for 20 s, unreported).
        refuse_out_of_reach=request.replan is not None)
    if move is None:
        return None
    return (move, *_move_profile(bending, move))


class FingerController:
    """
    Production controller of one finger (discrete LQI + Kalman + limits).

    Parameters
    ----------
    config : ControllerConfig
        Frozen configuration; the design is checked at construction.
    planner : concurrent.futures.Executor, optional
        Where moves are planned (a node passes a one-thread pool, so a plan of 10-20 ms
        never holds its loop); None plans inside the call that asks (the simulations).

    Raises
    ------
    ControllerDesignError
        If the discrete design misses its stability margin.

    """

    def __init__(self, config: ControllerConfig, planner: Optional[Executor] = None) -> None:
        self.config = config
        self.planner = planner
        # A move being planned off the loop: its request and the planner's future.
        self._pending_plan: Optional[Tuple[PlanRequest, Future]] = None
        self.plans_off_loop = 0   # moves planned by the planner and adopted
        self.plan_wait = 0.0      # the longest a move waited for its plan, s
        self.plan_failures = 0    # plans that raised in the planner (the move in force stood)
        self.last_plan_failure = ''
        model = config.model
        self.gains = lqi_gains_cached(model, config.dt, config.weights, config.noise,
                                      config.min_stability_margin)
        self.bending = model.bending
        self.pump_gain = PumpGain(config.pump, config.design.chamber_volume)
        self.estimator = KalmanEstimator(self.gains)
        # The loop runs in effective pressure, ratio x gauge pressure (Pa): the pressure
        # a finger on the model would need for what this one does, so the filter, the
        # feedforward and the LQI all see a finger on the model.
        self.gain_estimate = StaticGainEstimator(self.bending, config.dt)
        self.lag_estimate = MotorLagEstimator(config.dt, config.motor_lag,
                                              config.noise.pressure_std)
        self._ratio = 1.0
        self._move_leak = math.exp(-config.dt / MOVE_INTEGRAL_LEAK)
        self._k = tuple(float(v) for v in self.gains.K)
        self._ki = self.gains.Ki
        self.integral = 0.0
        # The pump's limits and their dead reckoning (plunger, the motor's actual speed).
        self.governor = PressureGovernor()
        self.last_rate = 0.0        # applied pressure rate, Pa/s
        self.last_command = 0.0     # motor speed, rad/s
        # The filter's input: the applied rate through the lag learnt beyond motor_lag
        # (see _apply), Pa/s, and that lag's motor speed, rad/s.
        self.filter_rate = 0.0
        self._filter_motor = 0.0
        # What the planned move was planned with and the replans it has had.
        self.replans = ReplanSupervision()
        self._last_step_time: Optional[float] = None   # the time of the last step, s
        self.missed_periods = 0                         # periods made up for so far
        self.estimation_restarts = 0                    # gaps too long to make up for
        self.late_commands = 0    # steps that ran later than LATE_COMMAND after their sample
        self._command_was_late = False
        self.saturated = False
        # A target the finger cannot reach under the ceiling, reported instead of a silent miss.
        self.reach = ReachMonitor()
        # Time along the planned move, s, paced to the finger (see _paced_reference).
        self.pace_clock = PacedClock(PACE_LAG_START, PACE_LAG_STOP)
        self._clock_time: Optional[float] = None
        # The mode and its one payload (the others are None): see ControlMode.
        self.mode = ControlMode.IDLE
        self.move: Optional[SmoothMove] = None
        self.streamed: Optional[ReferencePoint] = None
        self.hold_pressure: Optional[float] = None
        self._pending_setpoint: Optional[float] = None
        self._last_stream_pressure: Optional[float] = None
        self.reference = ReferencePoint(0.0)

    def _enter(self, mode: ControlMode, move: Optional[SmoothMove] = None,
               streamed: Optional[ReferencePoint] = None, hold_pressure: Optional[float] = None,
               pending: Optional[float] = None) -> None:
        """Switch to ``mode`` with its payload; every other mode's payload is cleared."""
        target = move.target if move is not None else (
            streamed.position if streamed is not None else None)
        self.reach.aim(target)
        self.mode = mode
        self.move, self.streamed, self.hold_pressure = move, streamed, hold_pressure
        self._pending_setpoint = pending
        # The planned move's own clock: it runs at the pace the finger keeps up with.
        self.pace_clock = PacedClock(PACE_LAG_START, PACE_LAG_STOP)
        self._clock_time = move.t0 if move is not None else None
        self._move_direction = 1.0 if move is None or \
            move.target >= move.sample(move.t0).position else -1.0

    def retuned(self, config: ControllerConfig,
                built: Optional['FingerController'] = None) -> 'FingerController':
        """
        Return a controller built on ``config`` that carries over all of this one's state.

        ``built``, a fresh controller already built on ``config`` (elsewhere: its gain
        design may take seconds), saves building one here.

        The mode and its payload (planned move, streamed reference, hold pressure,
        pending setpoint), the reference, the integrator, the plunger estimate, the
        last applied input, the state estimate and the gain and lag estimates go over
        unchanged, so a weights or
        rate change is bumpless in every mode (a held grasp stays held).

        Raises
        ------
        ControllerDesignError
            If the new design misses its stability margin; this one is unchanged.
        ValueError
            If ``config`` is for another finger design or pump.

        """
        if config.design != self.config.design or config.pump != self.config.pump:
            raise ValueError('a retuned controller must keep the design and the pump')
        if built is not None and built.config != config:
            raise ValueError('the controller built beforehand is for another config')
        new = built if built is not None else FingerController(config, self.planner)
        # Everything not built from the config goes over as it is: a field added later is
        # carried without being listed here.
        vars(new).update({name: value for name, value in vars(self).items()
                          if name not in BUILT_FROM_CONFIG})
        # The reach verdict is judged afresh under the new config (its ceiling may differ).
        new.reach.forget()
        new.estimator.x = list(self.estimator.x)
        new.estimator.initialised = self.estimator.initialised
        # The gain estimate's model runs on the new dynamics (damping, period), learnt kept.
        new.gain_estimate = self.gain_estimate.rebased(new.bending, config.dt)
        if config.motor_lag == self.config.motor_lag and config.dt == self.config.dt:
            # A new motor_lag is a new prior (a re-identified motor), a new period new
            # windows: the estimate restarts.
            new.lag_estimate = self.lag_estimate
        if not config.gain_adaptation:
            # Back on the model: the filter's pressure (effective) becomes gauge again.
            new._ratio = 1.0
            new.estimator.x[2] /= self._ratio
        return new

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
        self._pending_plan = None   # a plan still under way is for an older setpoint
        if not self.estimator.initialised:
            self._enter(ControlMode.PENDING_SETPOINT, pending=angle)
            return
        self._plan(angle, t)

    @property
    def move_clock(self) -> float:
        """Time along the planned move, s (its clock, paced to the finger)."""
        return self.pace_clock.time

    @property
    def plan_rate_fraction(self) -> float:
        """Return the plan rate fraction in use: the slow motor's once the lag says so."""
        cfg = self.config
        if cfg.motor_lag_adaptation and \
                self.lag_estimate.lag > cfg.motor_lag + SLOW_MOTOR_MARGIN:
            return min(cfg.slow_motor_rate_fraction, cfg.plan_rate_fraction)
        return cfg.plan_rate_fraction

    def _plan(self, angle: float, t: float, replan: Optional[ReplanReason] = None) -> None:
        """
        Plan a move from the reference in force to ``angle`` (rad) at ``t`` (s).

        Without a planner the move is adopted at once; with one (a thread, see
        ``__init__``) it is planned there and adopted by the first :meth:`step` after it
        is ready, while the loop runs on the reference in force.
        """
        cfg = self.config
        fraction = self.plan_rate_fraction
        shaped = cfg.reference_profile == MoveProfile.SHAPED or (
            cfg.reference_profile == MoveProfile.SHAPED_FALLS and
            angle < self.reference.position)
        request = PlanRequest(angle, t, self.reference, replan, fraction, self._ratio, shaped)
        if self.planner is None:
            self._adopt(request, plan_request(self.bending, self.pump_gain, cfg, request), t)
            return
        self._pending_plan = (request, self.planner.submit(
            plan_request, self.bending, self.pump_gain, cfg, request))

    def wait_for_plan(self, timeout: float) -> bool:
        """
        Wait up to ``timeout`` s for a plan under way; return whether none is left pending.

        The plan is still adopted by the next :meth:`step` (for simulations that run
        faster than the planner thread and want its plan on a known step).
        """
        if self._pending_plan is None:
            return True
        try:
            self._pending_plan[1].exception(timeout=timeout)
        except TimeoutError:
            return False
        return True

    def _take_plan(self, t: float) -> None:
        """Adopt a plan the planner has finished (its request still the latest)."""
        request, future = self._pending_plan
        if not future.done():
            return
        self._pending_plan = None
        self.plans_off_loop += 1
        self.plan_wait = max(self.plan_wait, t - request.t)
        try:
            plan = future.result()
        except Exception as err:   # noqa: B902 (any planner failure keeps the move in force)
            self.plan_failures += 1
            self.last_plan_failure = f'{type(err).__name__}: {err}'
            return
        self._adopt(request, plan, t)

    def _adopt(self, request: PlanRequest, plan: Optional[PlannedProfile], t: float) -> None:
        """Enter the planned move of ``request`` at ``t`` (s), or keep the one under way."""
        replan = request.replan
        if plan is None:
            return   # a replan that found no move: the one under way stands
        move, angles, pressures, step = plan
        if replan is not None and swings_past(angles, request.start.position, request.angle):
            # From a reference moving fast, a slower move may find no shaped profile, and
            # the smooth one that fits swings past the target: the move under way, which
            # arrives, stands, and the next periods try again from where it has got to, up
            # to MAX_REPLAN_ATTEMPTS plans in all (benchmarks/README.md, robustness_sweep).
            self.replans.refused(replan)
            return
        if t > request.t and request.start.at_rest:
            # Planned from rest while the loop held it: the move starts when adopted.
            move = dataclasses.replace(move, t0=t)
        self._enter(ControlMode.PLANNED_MOVE, move=move)
        self.replans.adopted(replan, request.fraction, pressures, step)

    def _replan_if_needed(self, t: float) -> None:
        """
        Replan a move under way for a motor found slow or a finger found weak, once each.

        From the reference in force (the move's own, so nothing jumps) to the same target;
        when is :class:`~spa_gripper.core.control.planning.ReplanSupervision`'s call.
        """
        if self._pending_plan is not None:
            return
        move = self.move
        reason = self.replans.due(self.move_clock, move.duration, self.plan_rate_fraction,
                                  self._ratio, self.config.pressure_ceiling,
                                  self.config.gain_adaptation)
        if reason is not None:
            self._plan(move.target, t, replan=reason)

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
        velocity = check_finite(velocity, 'reference velocity', REFERENCE_SPEED_LIMIT)
        acceleration = check_finite(acceleration, 'reference acceleration',
                                    REFERENCE_ACCELERATION_LIMIT)
        self._pending_plan = None
        self._enter(ControlMode.STREAMED,
                    streamed=ReferencePoint(position, velocity, acceleration))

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
        self._pending_plan = None
        self._enter(ControlMode.PRESSURE_HOLD, hold_pressure=pressure)

    def follow(self, reference: FingerReference, t: float) -> None:
        """
        Follow a coordinator's reference: a streamed point, or a pressure hold.

        Raises
        ------
        InvalidReferenceError
            For an empty or invalid reference; nothing changes.

        """
        if reference.pressure is not None:
            self.set_pressure_hold(reference.pressure, t)
        elif reference.point is not None:
            p = reference.point
            self.set_reference(p.position, p.velocity, p.acceleration, t)
        else:
            raise InvalidReferenceError('a reference needs a point or a hold pressure')

    def current_reference(self, t: float) -> ReferencePoint:
        """Return the reference in force at time ``t`` (a planned move: at its own clock)."""
        if self.mode == ControlMode.PLANNED_MOVE:
            return self.move.sample(self.move.t0 + self.move_clock)
        if self.mode == ControlMode.STREAMED:
            return self.streamed
        return self.reference

    # -- the loop ----------------------------------------------------------------------
    def reset(self) -> None:
        """Restart estimation after a measurement outage (the integrator is kept)."""
        if self._pending_plan is not None:
            # Planned from before the outage: a setpoint is planned again, from where the
            # finger is, at the first step; a replan is dropped (the move under way stands).
            request, _ = self._pending_plan
            self._pending_plan = None
            if request.replan is None:
                self._enter(ControlMode.PENDING_SETPOINT, pending=request.angle)
        self.estimator.initialised = False
        self.gain_estimate.restart()
        self.lag_estimate.restart()
        self.last_rate = 0.0
        self.last_command = 0.0
        self.filter_rate = 0.0
        self._filter_motor = 0.0
        self._last_step_time = None
        self._last_stream_pressure = None

    def step(self, theta: float, pressure: float, t: float, late: float = 0.0) -> float:
        """
        Run one control period.

        Parameters
        ----------
        theta : float
            Measured bending angle, rad.
        pressure : float
            Measured gauge pressure, Pa.
        t : float
            When the sample was taken, s.
        late : float
            How long after the sample this step runs, s (a node's delivery and queueing;
            0 in the simulation).  A command later than :data:`LATE_COMMAND` leaves the
            last one applied through much of the period: the motor-lag estimate skips
            that period (it would read the delay as a slow motor).

        Returns
        -------
        float
            Motor speed command, rad/s.

        """
        cfg = self.config
        dt = cfg.dt
        first = not self.estimator.initialised
        if self._command_was_late:
            self.lag_estimate.restart()
        self._command_was_late = late > LATE_COMMAND * dt
        if self._command_was_late:
            self.late_commands += 1
        if not first and self._last_step_time is not None and \
                t - self._last_step_time > COMMAND_DEADLINE:
            # Past the command deadline the pump stopped for part of the gap, which the
            # catch-up (the last command on) does not model: estimation starts again from
            # the measurement, as after an outage (a stopped controller process resumes
            # here, its own stall hidden from its watchdog).
            self.reset()
            self.estimation_restarts += 1
            first = True
        if not first and self._last_step_time is not None:
            missed = min(int(round((t - self._last_step_time) / dt)), MAX_CATCH_UP) - 1
            if missed > 0:
                self._catch_up(missed, pressure)
        self._last_step_time = t
        x = self._estimate(theta, pressure)
        if first:
            # Bumpless start: hold where the finger is, know where the plunger is.
            self.governor.reset_plunger(self.pump_gain, pressure)
            if self.mode not in (ControlMode.PLANNED_MOVE, ControlMode.STREAMED):
                self.reference = ReferencePoint(min(max(theta, 0.0), cfg.design.max_angle))
            if self.mode == ControlMode.PENDING_SETPOINT:
                self._plan(self._pending_setpoint, t)
        if self._pending_plan is not None:
            self._take_plan(t)
        if self.mode == ControlMode.PRESSURE_HOLD:
            # Force control: a first-order pressure servo (time constant HOLD_TIME_CONSTANT);
            # the reference follows the finger so that leaving the hold is bumpless.
            self.reference = ReferencePoint(min(max(theta, 0.0), cfg.design.max_angle))
            w = (self.hold_pressure - x[2] / self._ratio) / HOLD_TIME_CONSTANT
            return self._apply(w, x, None, pressure)
        if self.mode == ControlMode.PLANNED_MOVE:
            self._replan_if_needed(t)
            ref = self._paced_reference(float(x[0]), t)
        else:
            ref = self.current_reference(t)
        self.reference = ref
        if self.mode == ControlMode.PLANNED_MOVE:
            ahead = self.move.sample(self.move.t0 + self.move_clock + self.feedforward_lead)
            p_ref, w_ff = feedforward_pressure(self.bending, ahead)
        else:
            p_ref, w_ff = feedforward_pressure(self.bending, ref)
        if self.mode == ControlMode.STREAMED:
            # A streamed reference has no jerk: differentiate the feedforward pressure.
            prev = self._last_stream_pressure
            w_ff = 0.0 if prev is None else (p_ref - prev) / dt
            self._last_stream_pressure = p_ref
        g = self._ratio
        p_ref = min(max(p_ref, 0.0), g * cfg.pressure_ceiling)
        k0, k1, k2 = self._k
        w = w_ff - (k0 * (x[0] - ref.position) + k1 * (x[1] - ref.velocity) +
                    k2 * (x[2] - p_ref)) - self._ki * self.integral
        # Integrate the *measured* error: under model error the filter's angle is
        # biased in steady state, the sensor is not.
        angle_error = theta - ref.position
        omega = self._apply(w / g, x, angle_error, pressure)
        self.reach.judge(ref.position, ref.velocity, float(x[0]), max(float(x[2]) / g, pressure),
                         cfg.pressure_ceiling, t)
        return omega

    def _catch_up(self, missed: int, pressure: float) -> None:
        """
        Make up for ``missed`` control periods whose samples never came.

        The last command stayed applied through them: the filter predicts on it, the
        gain model runs on (on the pressure now measured, without learning), the motor and
        the plunger move on, and the lag estimate restarts its window (its increments
        assume one period per sample).  The integrator waits for the measurement.
        """
        g = self._ratio
        omega = self.last_command
        gain = self.pump_gain.gain(max(self.estimator.x[2] / g, 0.0))
        for _ in range(missed):
            self.estimator.predict(g * self.filter_rate)
            self.gain_estimate.advance(pressure)
            self._advance_filter_input(omega, gain)
            self.governor.advance(self.config, omega)
        self.lag_estimate.restart()
        self.missed_periods += missed

    def _estimate(self, theta: float, pressure: float) -> List[float]:
        """
        Update the gain ratio and the filter; return the filter's state (effective P).

        The filter runs on the effective pressure ``g P`` (input ``g dP/dt``); when the
        ratio moves, its pressure state is rescaled with it so nothing jumps.
        """
        if self.config.motor_lag_adaptation:
            self.lag_estimate.update(pressure, self.last_rate)
        if self.config.gain_adaptation:
            learn = self.mode in (ControlMode.IDLE, ControlMode.PLANNED_MOVE)
            ratio = self.gain_estimate.update(theta, pressure, learn)
            if ratio != self._ratio:
                self.estimator.x[2] *= ratio / self._ratio
                self._ratio = ratio
        g = self._ratio
        return self.estimator.update(theta, g * pressure, g * self.filter_rate)

    def _paced_reference(self, theta: float, t: float) -> ReferencePoint:
        """
        Advance the planned move's clock at the pace the finger keeps up with; sample it.

        A finger more than ``PACE_LAG_START`` behind the move slows the clock, and at
        ``PACE_LAG_STOP`` stops it (the coordinator's synchronisation, for one finger):
        a finger held back by the pressure ceiling or a slow motor is waited for instead
        of being left behind by a reference that runs on, to be caught up with an
        overshoot.  The feedforward rates scale with the pace.
        """
        move = self.move
        elapsed = 0.0 if self._clock_time is None else max(t - self._clock_time, 0.0)
        self._clock_time = t
        # Where the move's clock stands: the reference of the last period.
        lag = self._move_direction * (self.reference.position - theta)
        pace = self.pace_clock.advance(lag, elapsed, move.duration)
        ref = move.sample(move.t0 + self.move_clock)
        if pace >= 1.0 or self.move_clock >= move.duration:
            return ref
        return ReferencePoint(ref.position, ref.velocity * pace, ref.acceleration * pace,
                              ref.jerk * pace)

    @property
    def unreachable(self) -> Optional[float]:
        """Return the angle reached (rad) while the target is out of reach, else None."""
        return self.reach.unreachable

    def unreachable_text(self) -> str:
        """Return the report of an unreachable target ('' while there is none)."""
        if self.unreachable is None:
            return ''
        # A planned move held back by the finger (its clock stopped) is judged on the way:
        # its target is out of reach a fortiori.
        target = self.move.target if self.mode == ControlMode.PLANNED_MOVE else \
            self.reference.position
        return (f'target {math.degrees(target):.1f} deg unreachable under the '
                f'pressure ceiling ({self.config.pressure_ceiling / 1e3:.1f} kPa): the finger '
                f'reaches {math.degrees(self.unreachable):.1f} deg')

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
        estimated = x[2] / self._ratio     # the filter's pressure (effective) as gauge, Pa
        governed = self.governor.limit(cfg, self.pump_gain, w, estimated, measured_pressure)
        # The integrator's anti-windup below compares with the governed rate: saturated
        # means the motor or the stroke could not give what the governor let through.
        w, omega, applied, gain, at_floor = (governed.rate, governed.omega, governed.applied,
                                             governed.gain, governed.at_floor)
        self._advance_filter_input(omega, gain)
        self.saturated = abs(applied - w) > 1e-9 * max(1.0, abs(w))
        if angle_error is not None:
            pushes_further = (-self._ki * angle_error) * (w - applied) > 0.0
            # Only charging further toward less pressure is held; a charge toward more
            # pressure (from a finger held below its reference) still drains.
            below_floor = at_floor and -self._ki * angle_error < 0.0 and \
                -self._ki * self.integral <= 0.0
            if not (self.saturated and pushes_further) and not below_floor:
                self.integral += dt * angle_error
            if self.mode == ControlMode.PLANNED_MOVE and self.move_clock < self.move.duration:
                # Forget, while the move runs, what its tracking error charged (see
                # MOVE_INTEGRAL_LEAK): that error is the finger's dynamics, not an offset.
                self.integral *= self._move_leak
        self.governor.advance(cfg, omega)
        self.last_rate = applied
        self.last_command = omega
        return omega

    def _advance_filter_input(self, omega: float, gain: float) -> None:
        """
        Set the filter's input for the coming period: the command through the excess lag.

        The loop (filter, gains and :data:`FEEDFORWARD_LEAD`) was designed and tuned on a
        motor as quick as ``motor_lag``; a motor found slower delivers the command late by
        the difference, so the filter is given the command through a first-order lag of
        that excess (its mean over the hold, exact), and its pressure stops running ahead
        of the pump.  On a motor as identified the input is the command itself.  (The
        whole learnt lag instead took Design 4's steps from 1.29 to 1.32 x the bound:
        the tuning already holds the identified one.)
        """
        excess = max(self.motor_lag - self.config.motor_lag, 0.0)
        if excess <= 0.0:
            self._filter_motor = omega
            self.filter_rate = omega * gain
            return
        dt = self.config.dt
        decay = math.exp(-dt / excess)
        start = self._filter_motor
        mean = omega + (start - omega) * excess / dt * (1.0 - decay)
        self._filter_motor = omega + (start - omega) * decay
        self.filter_rate = mean * gain

    @property
    def motor_lag(self) -> float:
        """
        Return the motor lag in use, s: ``motor_lag``, moved toward the online estimate.

        The estimate counts only beyond ``LAG_DEADBAND`` of ``motor_lag``: during a first
        ramp it scatters by a few ms, and Design 4's landing is that sensitive to its lead.
        """
        prior = self.config.motor_lag
        if not self.config.motor_lag_adaptation:
            return prior
        excess = self.lag_estimate.lag - prior
        return prior + math.copysign(max(abs(excess) - LAG_DEADBAND, 0.0), excess)

    @property
    def feedforward_lead(self) -> float:
        """How far ahead a planned move's feedforward is taken, s (see FEEDFORWARD_LEAD)."""
        return FEEDFORWARD_LEAD + self.motor_lag

    @property
    def estimate(self) -> np.ndarray:
        """Return the state estimate [theta (rad), theta_dot (rad/s), P (Pa, gauge)]."""
        x = np.array(self.estimator.x, dtype=float)
        x[2] /= self._ratio
        return x

    @property
    def gain_ratio(self) -> float:
        """Return the static gain learnt, true / model (1 until the finger has moved)."""
        return self._ratio


CONTROLLER_NODE_PARAMETERS = (
    ParameterSpec('finger', 'string', 'left', description='Which finger this controller runs.',
                  choices=FINGERS, read_only=True),
    ParameterSpec('stale_periods', 'int', 5, 'periods', 'Measurements older than this many '
                  'control periods stop the pump (STALE).', 1, 100),
    ParameterSpec('plan_off_loop', 'bool', True, '', 'Plan setpoint moves in a thread of '
                  'their own: the loop runs on the reference in force until the plan is '
                  'ready (false: planned inside the callback, which holds the loop 10-20 ms).',
                  read_only=True),
)
"""The controller node's own parameters (besides the config's and the robustness check's)."""
