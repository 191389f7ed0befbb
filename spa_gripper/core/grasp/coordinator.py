# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Synchronized two-finger motion and grasping, ROS-free.

:class:`Coordinator` turns arm requests (move to an angle, grasp, release,
stop) into one common, time-parametrised smooth reference for both fingers
and watches the fingers and their controllers:

* **Readiness.** It starts in STARTING and reports IDLE only when both
  controllers say RUNNING, both are seen commanding their pumps, and both
  fingers are measured; until then ``command``, ``grasp`` and ``release`` are
  refused with what it waits for.  Afterwards a controller that stops running
  (its state is not RUNNING for ``controller_grace``, or no pump command for
  ``controller_timeout``; both for ``rest_grace`` at rest) is a FAULT.
* **Synchronization.** The common reference runs on its own clock, which
  slows (and stops) when a free finger lags it by more than
  ``sync_lag_start`` (all of ``sync_lag_stop``), so a slow finger is waited for
  instead of left behind.
* **Contact** is what the physics proves, not a lack of progress: the bending
  deficit of :mod:`spa_gripper.core.grasp.contact` (the finger is actuated and
  blocked), for ``contact_confirm``.  A finger that lags with no progress is a
  FAULT (its controller does not act); a free finger at the pressure ceiling
  short of ``close_angle`` ends the grasp as NO_OBJECT, saying which finger
  could not close.  A touching finger switches to pressure hold at the
  static pressure of its contact angle (it rests against the object without
  pushing) while the other closes; when both touch, each holds that pressure
  plus the pressure of ``squeeze`` (a bending offset beyond contact), and after
  ``hold_settle`` HOLDING is reported only if both fingers' estimated contact
  forces reach ``min_hold_force``.  A hold that loses its force for
  ``hold_settle`` becomes NO_OBJECT.
* **Outcomes** (:class:`~spa_gripper.core.grasp.states.Outcome`) carry the evidence
  of each finger: contact angle, deficit, estimated force.

The references it returns per finger are either a position point
(position, velocity, acceleration) or a pressure hold (``pressure``).

The coordinator is the state machine of the requests; its parts live in their own modules:
readiness and health in :mod:`~spa_gripper.core.grasp.health`, the common move and its
clock in :mod:`~spa_gripper.core.grasp.motion`, the grasp's closing, squeeze and hold in
:mod:`~spa_gripper.core.grasp.sequence`, the calibration move's verdicts in
:mod:`~spa_gripper.core.grasp.calibration`.
"""

from __future__ import annotations

import collections
from concurrent.futures import Executor
from dataclasses import dataclass, field, fields
import math
from typing import Deque, Dict, Optional, Tuple

from spa_gripper.core.control.finger_controller import check_angle, ControllerConfig
from spa_gripper.core.control.planning import MoveProfile
from spa_gripper.core.control.trajectory import FingerReference, ReferencePoint
from spa_gripper.core.errors import ConfigError, InvalidReferenceError, NotReadyYet
from spa_gripper.core.grasp.calibration import (
    CalibrationConfig, CalibrationResult, CalibrationStep, GainCalibration)
from spa_gripper.core.grasp.contact import ContactConfig, ContactDetector
from spa_gripper.core.grasp.health import GripperHealth
from spa_gripper.core.grasp.motion import SynchronizedMotion
from spa_gripper.core.grasp.sequence import (
    describe_angles, Ending, FingerWatch, GraspSequence, GraspSequenceConfig,
    unreachable_fingers)
from spa_gripper.core.grasp.states import ControllerState, FingerEvidence, GripperState, Outcome
from spa_gripper.core.grasp.supervision import StallDeferral
from spa_gripper.core.model.finger import ActuatorDesign, BendingModel, FINGERS
from spa_gripper.core.model.pump import PumpGain, SyringePump
from spa_gripper.core.parameters import check_fields, param, ParameterSpec


S = GripperState

MAX_GRASP_FORCE = 50.0
"""Largest contact force a grasp may ask for, N (far above what a soft finger gives)."""

DEFAULT_CLOSE_ANGLE = math.radians(100.0)
"""rad: the default ``close_angle``, where a grasp closes to when it meets nothing."""

SPEED_FILTER_TIME = 0.05
"""s: time constant of the low-pass on each finger's measured speed."""
SLOW_SPEED_FILTER_TIME = 0.25
"""s: the second low-pass, on that speed, for the damping share of the force reported
(through the first alone the sensor noise reads 0.06 rad/s, 0.09 N on Design 1)."""

_CONTROLLER_FIELDS = {f.name: f for f in fields(ControllerConfig)}
_CALIBRATION_FIELDS = {f.name: f for f in fields(CalibrationConfig)}


def _calibration_field(name: str):
    """Return a CoordinatorConfig field that is CalibrationConfig's ``name`` (one source)."""
    spec = _CALIBRATION_FIELDS[name]
    return field(default=spec.default, metadata=spec.metadata)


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
    release_smooth_rate_fraction : float
        The fraction an opening's smooth move may use where no shaped fall exists
        (Design 4's falls to 0 deg): the polynomial asks its peak rate for an instant only.
    move_profile : str
        How commanded moves and release are planned: ``'shaped'`` (the controllers'
        near-time-optimal profile, :mod:`~spa_gripper.core.control.shaped_move`, a smooth
        move where none fits) or ``'smooth'`` (the 7th-order polynomial).  A grasp's
        approach is always smooth and speed-limited (contact must come gently).
    squeeze : float
        Bending offset beyond the contact angle held in a grasp.
    contact_deficit, contact_deficit_fraction : float
        Contact by bending deficit: deficit over ``contact_deficit`` plus this
        fraction of the free bending (the static-gain error).
    contact_calibrated_deficit_fraction : float
        The fraction for a calibrated finger.
    calibrated_approach_speed, calibrated_grasp_force : float
        Once both fingers are calibrated: the approach speed (rad/s) and the default
        grasp's force per finger (N; 0: the squeeze rule).
    contact_lead : float
        Share of the finger's damping time ``2 zeta / wn`` over which the contact rule
        leads the deficit by its rate (:attr:`ContactConfig.lead`).
    contact_confirm : float
        A deficit must last this long.
    stall_speed : float
        Slower than this (rad/s) at the ceiling is stopped there.
    ceiling_fraction : float
        Fraction of the safe pressure held pressures are capped at, and near which
        a free finger counts as at the ceiling (at most the controllers'
        ``pressure_ceiling_fraction``).
    ceiling_confirm : float
        At the ceiling and stopped this long: that finger cannot close.
    response_timeout : float
        A finger lagging by more than ``sync_lag_start`` with no pressure or angle
        progress for this long: its controller does not respond (FAULT).
    tip_stiffness : float
        Finger tip stiffness for the contact-force estimate, N/m (ASSUMPTION,
        calibrate with a force gauge).
    min_hold_force : float
        Estimated contact force each finger must show before HOLDING, N.
    hold_balance_gain : float
        Force moved between the fingers per rad of the object's sideways drift from where
        it was touched, while holding, N/rad (see
        :meth:`~spa_gripper.core.grasp.sequence.GraspSequence.balance_force`).
    hold_balance_squeeze : bool
        Whether the squeeze rule's pressures are balanced too.
    hold_balance_squeeze_gain : float
        The squeeze rule's balance gain, N/rad.
    hold_force_lead : float
        Share of the finger's damping time by which a held force target leads the finger's
        speed (calibrated default grasps).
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
        Measurements older than this give FAULT (the controllers already stop
        their pumps after 5 sensor periods; this is the gripper-level verdict,
        tolerant of a busy machine's hiccups).
    controller_timeout : float
        No pump command from a controller for this long: it is not running (its
        device stops the pump on its own after 0.2 s; a host hiccup shorter than
        this is ridden through, a crash is a FAULT within 0.5 s).
    controller_grace : float
        A controller state other than RUNNING is tolerated this long (a state
        change travelling to the controller and back, a short STALE spell on a
        busy machine).
    rest_grace : float
        The same at rest, when no operation runs (nothing moves, the pumps hold): a
        longer spell harms nothing there, and under
        ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` a participant joining can hold a
        publisher up to about 1 s (Fast DDS's shared-memory port check,
        docs/arm_integration.md).  A request during such a spell waits for it.
    stall_gap, stall_recovery : float
        A step this long after the previous one means the coordinator itself was
        held up (a busy machine): the messages that arrived meanwhile are still
        queued, so stale-measurement and controller-timeout verdicts wait
        ``stall_recovery`` for them to be read (the stall is counted in
        ``stalls`` / ``longest_stall``).
    calibration_low_angle, calibration_high_angle, calibration_settle : float
    calibration_window, calibration_linearity, calibration_gain_range : float
    calibration_blocked_fraction, calibration_fit_damping : float, bool
    calibration_damping_range : float
        The calibration move (:meth:`Coordinator.calibrate`): see
        :class:`~spa_gripper.core.grasp.calibration.CalibrationConfig`.

    """

    design: ActuatorDesign
    pump: SyringePump
    close_angle: float = field(default=DEFAULT_CLOSE_ANGLE, metadata=param(
        'Where a grasp closes to when it meets nothing (at most design.max_angle).', 'rad',
        0.01, math.pi))
    approach_rate_fraction: float = field(default=0.6, metadata=param(
        "Fraction of the pump's pressure rate a grasp's approach may use.", '', 0.05, 1.0))
    approach_speed: float = field(default=0.7, metadata=param(
        'Peak closing speed of a grasp (contact must come gently).', 'rad/s', 0.01, 10.0))
    move_rate_fraction: float = field(default=0.8, metadata=param(
        "Fraction of the pump's pressure rate commanded moves and release may use.", '',
        0.05, 1.0))
    release_smooth_rate_fraction: float = field(default=1.0, metadata=param(
        "Fraction of the pump's pressure rate an opening may use where it falls back on a "
        'smooth move (no shaped fall fits: Design 4).', '', 0.05, 1.0))
    move_profile: str = field(default='shaped', metadata=param(
        'Commanded moves and release: shaped (near-time-optimal, as the controllers plan) or '
        'smooth (7th-order polynomial); a grasp approach is always smooth and speed-limited.',
        '', choices=(MoveProfile.SHAPED.value, MoveProfile.SMOOTH.value)))
    squeeze: float = field(default=math.radians(46.0), metadata=param(
        'Bending held beyond the contact angle in a grasp (sets the grip force).', 'rad',
        1.0e-3, math.pi))
    # The contact rules' defaults are ContactConfig's: one source for each threshold.
    contact_deficit: float = field(default=ContactConfig.deficit, metadata=param(
        'Contact: a bending deficit above this (plus contact_deficit_fraction of the free '
        'bending).', 'rad', 1.0e-3, 1.0))
    contact_deficit_fraction: float = field(
        default=ContactConfig.deficit_fraction, metadata=param(
            'Share of the predicted free bending added to the contact threshold (the '
            'static-gain error).', '', 0.0, 0.99))
    contact_calibrated_deficit_fraction: float = field(
        default=ContactConfig.calibrated_deficit_fraction, metadata=param(
            'contact_deficit_fraction of a calibrated finger (no gain error to cover: '
            'contact is seen sooner).', '', 0.0, 0.99))
    calibrated_approach_speed: float = field(default=0.65, metadata=param(
        'approach_speed once both fingers are calibrated (contact is seen sooner, so a '
        'gentler approach reaches HOLDING as soon).', 'rad/s', 0.01, 10.0))
    calibrated_grasp_force: float = field(default=1.3, metadata=param(
        'grasp_force once both fingers are calibrated, when grasp_force is 0 (the default '
        'grasp); 0: the squeeze rule then too.', 'N', 0.0, MAX_GRASP_FORCE))
    contact_lead: float = field(default=ContactConfig.lead, metadata=param(
        "Contact: the deficit is judged led by its rate over this share of the finger's "
        'damping time 2 zeta / wn (0.32 s on Design 1): a blocked finger is seen sooner.',
        '', 0.0, 2.0))
    contact_confirm: float = field(default=ContactConfig.confirm, metadata=param(
        'A deficit must last this long to be contact.', 's', 1.0e-3, 5.0))
    stall_speed: float = field(default=ContactConfig.stall_speed, metadata=param(
        'Slower than this at the ceiling is stopped there.', 'rad/s', 1.0e-4, 10.0))
    ceiling_fraction: float = field(default=0.9, metadata=param(
        'Fraction of the safe pressure that holds are capped at and near which a free '
        'finger is at the ceiling (at most pressure_ceiling_fraction).', '', 0.1, 1.0))
    pressure_ceiling_fraction: float = field(
        default=_CONTROLLER_FIELDS['pressure_ceiling_fraction'].default,
        metadata=_CONTROLLER_FIELDS['pressure_ceiling_fraction'].metadata)
    ceiling_confirm: float = field(default=ContactConfig.ceiling_confirm, metadata=param(
        'At the ceiling and stopped this long: that finger cannot close.', 's', 0.01, 10.0))
    response_timeout: float = field(default=ContactConfig.response_timeout, metadata=param(
        'A lagging finger with no pressure or angle progress this long: its controller does '
        'not respond (FAULT).', 's', 0.05, 30.0))
    tip_stiffness: float = field(default=ContactConfig.tip_stiffness, metadata=param(
        'Finger tip stiffness of the contact-force estimate (ASSUMPTION: calibrate with a '
        'force gauge).', 'N/m', 0.1, 1.0e4))
    min_hold_force: float = field(default=0.2, metadata=param(
        'Estimated contact force each finger must show before HOLDING.', 'N', 1.0e-3, 100.0))
    grasp_force: float = field(default=0.0, metadata=param(
        'Contact force per finger a grasp regulates to (from the deficit-based estimate); 0: '
        'the squeeze rule (hold contact pressure plus the pressure of squeeze).', 'N', 0.0,
        MAX_GRASP_FORCE))
    hold_balance_squeeze: bool = field(default=True, metadata=param(
        'Balance the squeeze rule (no force target) too: the object slides far less (1.6 mm '
        'at most against 5.0 on design gains, fast simulation), but each uncalibrated '
        "finger's force estimate then shows its whole gain error (calibrate for force)."))
    hold_balance_squeeze_gain: float = field(default=30.0, metadata=param(
        "hold_balance_gain of the squeeze rule (design gains): the object's drift led by its "
        'rate over 0.1 s (1.39 mm at most on the sponge, <= 0.63 mm on the others, against '
        '1.62 / 1.07 mm at 15 N/rad and 0.3 s; fast simulation).', 'N/rad', 0.0, 200.0))
    hold_force_lead: float = field(default=0.3, metadata=param(
        "Share of the finger's damping time 2 zeta / wn by which a balanced force target's "
        "pressure (calibrated default grasps) leads the finger's slow speed in HOLDING: a "
        'yielding object reaches the force sooner (calibrated sponge force error p95 at the '
        'end of the lift 11.4 -> 4.5 %, fast simulation; 0.4 overshoots 8 %).', '', 0.0, 2.0))
    hold_balance_gain: float = field(default=15.0, metadata=param(
        "Force moved between the fingers per rad of the object's sideways drift from where "
        'it was touched, while holding (0: each finger held alone).',
        'N/rad', 0.0, 200.0))
    sync_lag_start: float = field(default=math.radians(2.0), metadata=param(
        'The common reference slows from this lag between the fingers.', 'rad', 1.0e-3, 1.0))
    sync_lag_stop: float = field(default=math.radians(6.0), metadata=param(
        'The common reference stops at this lag (above sync_lag_start).', 'rad', 1.0e-3, 1.0))
    goal_tolerance: float = field(default=math.radians(2.0), metadata=param(
        'A move is done when both fingers are this close to its goal.', 'rad', 1.0e-4, 0.5))
    settle_timeout: float = field(default=3.0, metadata=param(
        'Longest wait for the fingers after the reference ended.', 's', 0.1, 60.0))
    hold_settle: float = field(default=0.4, metadata=param(
        'Time in pressure hold before HOLDING is reported.', 's', 0.01, 10.0))
    stale_timeout: float = field(default=0.5, metadata=param(
        'Measurements older than this give FAULT.', 's', 0.01, 10.0))
    limit_confirm: float = field(default=0.1, metadata=param(
        'A pressure above the safe pressure this long gives FAULT.', 's', 0.01, 10.0))
    controller_timeout: float = field(default=0.4, metadata=param(
        'No pump command from a controller this long while an operation runs: it is not '
        'running (FAULT); at rest the longer of this and rest_grace.', 's', 0.05, 10.0))
    controller_grace: float = field(default=0.4, metadata=param(
        'A controller state other than RUNNING is tolerated this long.', 's', 0.01, 10.0))
    rest_grace: float = field(default=1.5, metadata=param(
        'At rest (no operation running) a controller state other than RUNNING, a '
        "controller's silence or a measurement gap is tolerated this long.", 's', 0.01, 10.0))
    stall_gap: float = field(default=0.1, metadata=param(
        'A loop step this late means the coordinator itself was held up.', 's', 0.01, 10.0))
    stall_recovery: float = field(default=0.1, metadata=param(
        'After such a stall, age-based verdicts wait this long for the queued messages.', 's',
        0.01, 10.0))
    # The calibration move's settings are CalibrationConfig's (documented there).
    calibration_low_angle: float = _calibration_field('calibration_low_angle')
    calibration_high_angle: float = _calibration_field('calibration_high_angle')
    calibration_settle: float = _calibration_field('calibration_settle')
    calibration_window: float = _calibration_field('calibration_window')
    calibration_linearity: float = _calibration_field('calibration_linearity')
    calibration_gain_range: float = _calibration_field('calibration_gain_range')
    calibration_blocked_fraction: float = _calibration_field('calibration_blocked_fraction')
    calibration_fit_damping: bool = _calibration_field('calibration_fit_damping')
    calibration_damping_range: float = _calibration_field('calibration_damping_range')

    def __post_init__(self) -> None:
        check_fields(self)
        if self.close_angle > self.design.max_angle:
            raise ConfigError(f'close_angle {self.close_angle:.4f} rad exceeds design.max_angle '
                              f'{self.design.max_angle:.4f} rad')
        if not self.sync_lag_start < self.sync_lag_stop:
            raise ConfigError('sync_lag_start must be below sync_lag_stop')
        if self.calibration_high_angle > self.design.max_angle:
            raise ConfigError(f'calibration_high_angle {self.calibration_high_angle:.4f} rad '
                              f'exceeds design.max_angle {self.design.max_angle:.4f} rad')
        try:
            self.calibration_config()
        except ValueError as err:
            raise ConfigError(str(err)) from None
        if self.ceiling_fraction > self.pressure_ceiling_fraction:
            raise ConfigError(
                f"ceiling_fraction {self.ceiling_fraction:g} exceeds the controllers' "
                f'pressure_ceiling_fraction {self.pressure_ceiling_fraction:g}: they would '
                'reject the holds; lower ceiling_fraction or raise pressure_ceiling_fraction')

    @property
    def ceiling_pressure(self) -> float:
        """Highest pressure held or planned, Pa."""
        return self.ceiling_fraction * self.design.safe_pressure

    def calibration_config(self) -> CalibrationConfig:
        """Return the calibration move's settings."""
        return CalibrationConfig(**{name: getattr(self, name) for name in _CALIBRATION_FIELDS})

    def sequence_config(self) -> GraspSequenceConfig:
        """Return the settings a grasp's closing, squeeze and hold run on."""
        return GraspSequenceConfig(
            ceiling_pressure=self.ceiling_pressure, squeeze=self.squeeze,
            hold_settle=self.hold_settle, settle_timeout=self.settle_timeout,
            min_hold_force=self.min_hold_force, tip_stiffness=self.tip_stiffness,
            length=self.design.length, goal_tolerance=self.goal_tolerance,
            response_timeout=self.response_timeout, balance_gain=self.hold_balance_gain,
            balance_squeeze=self.hold_balance_squeeze,
            balance_squeeze_gain=self.hold_balance_squeeze_gain,
            hold_force_lead=self.hold_force_lead)

    def contact_config(self) -> ContactConfig:
        """Return the per-finger contact rules these settings give."""
        return ContactConfig(
            length=self.design.length, ceiling_pressure=self.ceiling_pressure,
            deficit=self.contact_deficit, deficit_fraction=self.contact_deficit_fraction,
            calibrated_deficit_fraction=self.contact_calibrated_deficit_fraction,
            lead=self.contact_lead,
            confirm=self.contact_confirm, tip_stiffness=self.tip_stiffness,
            stall_speed=self.stall_speed, ceiling_confirm=self.ceiling_confirm,
            response_lag=self.sync_lag_start, response_timeout=self.response_timeout)


class Coordinator:
    """The synchronized two-finger state machine (see the module docstring)."""

    def __init__(self, config: CoordinatorConfig, dt: float = 0.01,
                 fitter: Optional[Executor] = None) -> None:
        self.config = config
        self.fitter = fitter
        """Where a calibration's damping fit runs (None: inline, see GainCalibration)."""
        self._pump_gain = PumpGain(config.pump, config.design.chamber_volume)
        self.dt = dt
        d = config.design
        self.model = BendingModel(d.identified_natural_frequency,
                                  d.damping_ratio, d.static_gain)
        self.state = S.STARTING
        self.message = 'waiting for both controllers and measurements'
        self.watch = {f: FingerWatch() for f in FINGERS}
        self.health = GripperHealth(FINGERS, config.stale_timeout, config.controller_grace,
                                    config.controller_timeout, config.rest_grace)
        contact = config.contact_config()
        self.detectors = {f: ContactDetector(contact, self.model) for f in FINGERS}
        self.motion = SynchronizedMotion(self.model, self._pump_gain, config.ceiling_pressure,
                                         d.max_angle, config.sync_lag_start,
                                         config.sync_lag_stop,
                                         config.move_profile == MoveProfile.SHAPED)
        """The common move of both fingers and its paced clock."""
        self.last_t: Optional[float] = None
        self.sequence = GraspSequence(config.sequence_config(), self.watch, self.detectors,
                                      self.health, self.motion, config.close_angle)
        """The grasp's closing, squeeze and hold (its force target, holds, reached goal)."""
        self.peak_sync_error = 0.0
        self.sync_error = 0.0
        self.outcome: Optional[Outcome] = None
        self._rest: Dict[str, FingerReference] = {}
        # Age-based verdicts wait stall_recovery after the loop itself was held up.
        self._loop_stalls = StallDeferral(config.stall_gap, config.stall_recovery)
        # A command that came during a short spell (NotReadyYet): (angle, wait until).
        self.pending_command: Optional[Tuple[float, float]] = None
        # Refused commands (angle rad, reason), for the node to publish (a topic command
        # has no reply).
        self.refusals: Deque[Tuple[float, str]] = collections.deque(maxlen=20)
        self.calibration: Optional[GainCalibration] = None
        """The calibration under way (None outside CALIBRATING)."""
        self.calibration_result: Optional[CalibrationResult] = None
        """The last calibration's verdict (None before any)."""
        self.damping_ratios: Dict[str, float] = {}
        """Each finger's measured damping ratio (calibrated or loaded), for its controller;
        a finger without one runs on the design's."""

    # -- requests ------------------------------------------------------------------------
    def _plan(self, target: float, rate_fraction: float,
              max_speed: Optional[float] = None, min_pressure: float = 0.0,
              from_lowest: bool = False, shaped: bool = False,
              smooth_rate_fraction: Optional[float] = None) -> None:
        cfg = self.config
        thetas = [w.theta for w in self.watch.values()]
        # Opening starts at the less-closed finger: starting at the mean would first
        # drive that finger closed (and, far apart, toward the pressure ceiling).
        begin = min(thetas) if from_lowest else sum(thetas) / len(thetas)
        start = ReferencePoint(min(max(begin, 0.0), cfg.design.max_angle))
        if self.motion.move is not None and \
                self.state in (S.MOVING, S.CLOSING, S.OPENING, S.CALIBRATING) and \
                not from_lowest:
            start = self.motion.sample()
        top = cfg.pump.max_motor_speed
        self.motion.plan(start, target, rate_fraction * top, max_speed, min_pressure, shaped,
                         None if smooth_rate_fraction is None else smooth_rate_fraction * top)
        self.outcome = None
        self.sequence.clear_holds()

    def command(self, angle: float, t: float, wait: bool = False) -> bool:
        """
        Move both fingers in sync to ``angle`` (rad); return whether the move started.

        With ``wait``, a command that comes during a spell shorter than the grace (a
        controller STALE, a sample gap) is kept and started by :meth:`step` once the
        spell passes; if it outlasts the grace the command is refused then, and the
        refusal goes to :attr:`refusals`.

        Raises
        ------
        InvalidReferenceError
            For a non-finite or out-of-range angle, or when the gripper is not
            ready (STARTING, FAULT, a controller not running); nothing changes.

        """
        angle = check_angle(self.config.design, angle, 'command')
        try:
            self._require_ready(t, allow_fault=False)
        except NotReadyYet as err:
            if not wait:
                raise
            self.pending_command = (angle, err.until)
            return False
        self.pending_command = None
        self.sequence.force_target, self.sequence.reached_goal = None, False
        self._plan(angle, self.config.move_rate_fraction, shaped=True)
        self._enter(S.MOVING, f'moving to {math.degrees(angle):.1f} deg')
        return True

    def _run_pending(self, t: float) -> None:
        """Start the command kept through a short spell, or refuse it once the grace is out."""
        angle, until = self.pending_command
        try:
            self.command(angle, t)
        except NotReadyYet as err:
            if t < until:
                return
            self.pending_command = None
            self.refusals.append((angle, str(err).replace(
                'waiting for them to pass',
                f'still after {self.health.grace(self.at_rest):g} s')))
        except InvalidReferenceError as err:
            self.pending_command = None
            self.refusals.append((angle, str(err)))

    def grasp(self, t: float, force: Optional[float] = None,
              close_angle: Optional[float] = None) -> None:
        """
        Close both fingers in sync until contact, then squeeze and hold.

        Parameters
        ----------
        t : float
            Time, s.
        force : float, optional
            Contact force per finger to regulate to once both touch, N (from the
            deficit-based estimate); None or 0: ``grasp_force``, and with that 0
            ``calibrated_grasp_force`` once both fingers are calibrated, else the
            squeeze rule.
        close_angle : float, optional
            Where the fingers close to when they meet nothing, rad (default
            ``close_angle``); reaching it without contact sets ``sequence.reached_goal``.

        Raises
        ------
        InvalidReferenceError
            For a non-finite or out-of-range force or angle, a force below
            ``min_hold_force``, or when the gripper is not ready (see
            :meth:`command`); nothing changes.

        """
        cfg = self.config
        target = cfg.close_angle if close_angle is None else \
            check_angle(cfg.design, close_angle, 'close angle')
        calibrated = all(d.calibrated for d in self.detectors.values())
        # An explicit force (max_effort) is the largest per finger: it is not balanced.
        asked = not (force is None or force == 0.0)
        if not asked:
            force = cfg.calibrated_grasp_force if calibrated and cfg.grasp_force == 0.0 \
                else cfg.grasp_force
        try:
            force = float(force)
        except (TypeError, ValueError):
            raise InvalidReferenceError(f'grasp force must be a number, got {force!r}') from None
        if not math.isfinite(force) or not 0.0 <= force <= MAX_GRASP_FORCE:
            raise InvalidReferenceError(f'grasp force {force} N is outside [0, '
                                        f'{MAX_GRASP_FORCE:g}] N')
        if 0.0 < force < cfg.min_hold_force:
            raise InvalidReferenceError(
                f'grasp force {force:g} N is below min_hold_force {cfg.min_hold_force:g} N: '
                'such a hold could not be told from no contact')
        self._require_ready(t, allow_fault=False)
        if self.state == S.HOLDING:
            # Already holding: closing again would add a second squeeze to the first (and a
            # third to that), so the hold stays, regulated to the force now asked for.
            if force > 0.0:
                self.sequence.force_target = force
                self.sequence.balance = not asked
            self.outcome = Outcome(True, f'already holding ({self.message})', self.evidence())
            return
        self.sequence.start(target, force if force > 0.0 else None, balance=not asked)
        self.peak_sync_error = 0.0
        speed = cfg.calibrated_approach_speed if calibrated else cfg.approach_speed
        self._plan(target, cfg.approach_rate_fraction, speed)
        self._enter(S.CLOSING, 'closing')

    def calibrate(self, t: float) -> None:
        """
        Measure each finger's static gain on a free two-level move, then open.

        Both fingers bend in sync to ``calibration_low_angle``, then
        ``calibration_high_angle``, settling and averaging at each (see
        :mod:`~spa_gripper.core.grasp.calibration`); the gripper is CALIBRATING until
        they are open again, then IDLE.  Accepted gains go to the contact detectors
        (prediction, force estimate, holds); a refusal (a finger held back, gains
        that disagree between levels or too far off the design) keeps the gains in use
        and says why in the outcome.

        Raises
        ------
        InvalidReferenceError
            When not ready (see :meth:`command`) or while something is held; nothing
            changes.

        """
        self._require_ready(t, allow_fault=False)
        if self.state == S.HOLDING or any(w.contact for w in self.watch.values()):
            raise InvalidReferenceError('holding something: release it before calibrating '
                                        '(the move must be free)')
        self.sequence.force_target, self.sequence.reached_goal = None, False
        self.pending_command = None
        for f, w in self.watch.items():
            w.contact = w.releasing_contact = False
            self.detectors[f].reset_rules()
        self.calibration = GainCalibration(self.config.calibration_config(), self.model,
                                           FINGERS, self.fitter)
        self._plan(self.calibration.target, self.config.move_rate_fraction, shaped=True)
        self._enter(S.CALIBRATING, f'calibrating: bending to '
                    f'{math.degrees(self.calibration.target):.0f} deg')

    def _calibrating(self, t: float, point: ReferencePoint) -> Dict[str, FingerReference]:
        """One calibration period: move to a level, hold it, judge; then open."""
        cfg = self.config
        cal = self.calibration
        motion = self.motion
        finished = motion.finished
        if finished:
            motion.mark_done(t)
        close = all(abs(w.theta - motion.goal) <= cfg.goal_tolerance
                    for w in self.watch.values())
        if cal.result is not None:
            # Opening after the verdict: IDLE once open (or given up on) and the damping
            # fit, which runs meanwhile, is in.
            if finished and (close or t - motion.done_time > cfg.settle_timeout):
                if cal.fit_pending and t - motion.done_time > cfg.settle_timeout:
                    self.calibration_result = cal.abandon_fit(
                        f'not done {cfg.settle_timeout:g} s after the fingers opened')
                result = cal.take_fit()
                if result is not None:
                    self.calibration_result = result
                    self._end_calibration()
            return {f: FingerReference(point=point) for f in FINGERS}
        step = CalibrationStep.WAIT
        for f, det in self.detectors.items():
            blocked = cal.check_free(f, det.deficit, det.free_bending)
            if blocked:
                step = cal.refuse(blocked)
                break
        if step != CalibrationStep.DONE:
            short = self._out_of_reach()
            if short or (finished and not close and t - motion.done_time > cfg.settle_timeout):
                step = cal.refuse(
                    f'{math.degrees(cal.target):.0f} deg not reached '
                    f'({short or self._angles()}): something is between the fingers')
            else:
                step = cal.step(finished and close)
        if step == CalibrationStep.NEXT_LEVEL:
            motion.stop()   # from where the fingers are, not from the last plan's end
            self._plan(cal.target, cfg.move_rate_fraction, shaped=True)
            self.message = f'calibrating: bending to {math.degrees(cal.target):.0f} deg'
            return {f: FingerReference(point=motion.first_point()) for f in FINGERS}
        if step == CalibrationStep.DONE:
            result = cal.result
            if result.accepted:
                for f, gain in result.gains.items():
                    self.detectors[f].calibrate(gain)
            self.calibration_result = result
            self._plan(0.0, cfg.move_rate_fraction, min_pressure=-math.inf,
                       from_lowest=True, shaped=True,
                       smooth_rate_fraction=cfg.release_smooth_rate_fraction)
            self.message = 'calibrating: opening'
            return {f: FingerReference(point=motion.first_point()) for f in FINGERS}
        return {f: FingerReference(point=point) for f in FINGERS}

    def _end_calibration(self) -> None:
        result = self.calibration_result
        nominal = self.config.design.static_gain
        if result.accepted:
            # A finger whose damping was not fitted this time goes back to the design's.
            self.damping_ratios = dict(result.damping_ratios)
            message = 'calibrated: ' + result.describe(nominal)
        else:
            kept = ', '.join(f'{f} {d.static_gain * 1e6:.2f} urad/Pa'
                             for f, d in self.detectors.items())
            message = f'calibration refused: {result.refusal}; gains kept ({kept})'
        self.outcome = Outcome(result.accepted, message, self.evidence())
        self._enter(S.IDLE, message)

    @property
    def static_gains(self) -> Dict[str, float]:
        """Each finger's static gain in use, rad/Pa (calibrated, or the design's)."""
        return {f: d.static_gain for f, d in self.detectors.items()}

    def use_static_gains(self, gains: Dict[str, float]) -> None:
        """
        Use each finger's static gain from ``gains`` (rad/Pa: a calibration's, kept).

        Raises
        ------
        ValueError
            Unless every finger has a finite positive gain within
            ``calibration_gain_range`` of the design's; nothing changes then.

        """
        nominal = self.config.design.static_gain
        limit = self.config.calibration_gain_range
        if set(gains) != set(self.detectors):
            raise ValueError(f'static gains needed for {sorted(self.detectors)}, got '
                             f'{sorted(gains)}')
        for f, gain in gains.items():
            if not (math.isfinite(gain) and gain > 0.0) or abs(gain / nominal - 1.0) > limit:
                raise ValueError(f'{f} static gain {gain!r} rad/Pa is not within '
                                 f"{100 * limit:.0f} % of the design's {nominal:.4g} rad/Pa")
        for f, gain in gains.items():
            self.detectors[f].calibrate(gain)

    def use_damping_ratios(self, ratios: Dict[str, float]) -> None:
        """
        Take each finger's measured damping ratio from ``ratios`` (a calibration's, kept).

        A finger ``ratios`` does not name keeps the design's.

        Raises
        ------
        ValueError
            For a finger not of this gripper, or a ratio not within
            ``calibration_damping_range`` of the design's; nothing changes then.

        """
        zeta0 = self.model.damping_ratio
        limit = self.config.calibration_damping_range
        for f, zeta in ratios.items():
            if f not in self.detectors:
                raise ValueError(f'damping ratio for an unknown finger {f!r}')
            if not (math.isfinite(zeta) and abs(zeta / zeta0 - 1.0) <= limit):
                raise ValueError(f'{f} damping ratio {zeta!r} is not within '
                                 f"{100 * limit:.0f} % of the design's {zeta0:g}")
        self.damping_ratios = dict(ratios)

    def release(self, t: float) -> None:
        """
        Open both fingers in sync (also the way out of FAULT, with sensors and controllers back).

        Raises
        ------
        InvalidReferenceError
            While STARTING, without fresh measurements or with a controller gone.

        """
        self._require_ready(t, allow_fault=True)
        for w in self.watch.values():
            w.releasing_contact = w.contact
            w.contact = False
        # Opening is the fingers' own elastic return (the pump cannot pull below ambient):
        # plan as if it could, and let the synchronizing clock wait for the slower finger.
        self._plan(0.0, self.config.move_rate_fraction, min_pressure=-math.inf,
                   from_lowest=True, shaped=True,
                   smooth_rate_fraction=self.config.release_smooth_rate_fraction)
        self._enter(S.OPENING, 'opening')

    def hold_here(self, t: float) -> None:
        """
        End the current operation and hold each finger where it is (a canceled goal).

        The gripper goes IDLE with each controller holding its finger's present angle.
        """
        if not self.state.active:
            return
        self.motion.stop()
        self._rest = {f: self._hold_here(f) for f in FINGERS}
        self.outcome = Outcome(False, 'canceled: holding where the fingers are', self.evidence())
        self._enter(S.IDLE, 'canceled: holding where the fingers are')

    def stop(self, t: float) -> None:
        """Stop now: the pumps stop and the syringes hold the air they have."""
        self.motion.stop()
        self._enter(S.STOPPED, 'stopped by request: pumps stopped, holding')
        self.outcome = Outcome(True, 'stopped', self.evidence())

    def _require_ready(self, t: float, allow_fault: bool) -> None:
        """
        Raise unless a request may start now.

        A spell shorter than ``controller_grace`` (a controller not running, measurements
        missing) raises :class:`NotReadyYet`: the caller may wait for it to pass, up to
        its ``until``, and try again; anything longer is a plain refusal.
        """
        if self.state == S.STARTING:
            # What it waits for now (a call may come before the loop's first step).
            waiting = ', '.join(self.health.waiting_for(t)) or 'its first loop step'
            raise InvalidReferenceError(f'not ready (STARTING: waiting for {waiting}): refused')
        if self.state == S.FAULT and not allow_fault:
            raise InvalidReferenceError(f'in FAULT ({self.message}); release or recover first')
        at_rest = self.at_rest
        lasting, transient = self.health.readiness_problems(t, at_rest)
        if lasting:
            raise InvalidReferenceError('; '.join(lasting) + ': refused')
        if transient:
            raise NotReadyYet('; '.join(transient) + ': waiting for them to pass',
                              t + self.health.grace_left(t, at_rest))
        if self.state.pumps_stopped:
            # The controllers learn of the new state from now on: their grace starts here.
            self.health.pumps_released_at = t

    def readiness(self, t: float) -> str:
        """
        Return why a new operation would be refused at ``t`` ('' when it would start).

        A spell within the grace is no refusal: the operation waits for it to pass.
        """
        try:
            self._require_ready_check(t)
        except NotReadyYet:
            return ''
        except InvalidReferenceError as err:
            return str(err)
        return ''

    def _require_ready_check(self, t: float) -> None:
        """:meth:`_require_ready` without its side effect (for the goal callbacks)."""
        released = self.health.pumps_released_at
        try:
            self._require_ready(t, allow_fault=False)
        finally:
            self.health.pumps_released_at = released

    def recover(self, t: float) -> None:
        """
        Leave FAULT for IDLE, holding where the fingers are, once its causes are gone.

        Raises
        ------
        InvalidReferenceError
            Unless in FAULT, or naming the causes that remain; nothing changes.

        """
        if self.state != S.FAULT:
            raise InvalidReferenceError(f'not in FAULT (state {self.state.value}): nothing to '
                                        'recover from')
        lasting, transient = self.health.readiness_problems(t)
        pressures = [f'{f} pressure {w.pressure / 1e3:.1f} kPa above the safe '
                     f'{self.config.design.safe_pressure / 1e3:.1f} kPa'
                     for f, w in self.watch.items()
                     if w.pressure > self.config.design.safe_pressure]
        remaining = lasting + transient + pressures
        if remaining:
            raise InvalidReferenceError('still in FAULT: ' + '; '.join(remaining))
        cause = self.message
        self.health.pumps_released_at = t
        self.motion.stop()
        self._rest = {f: self._hold_here(f) for f in FINGERS}
        self.outcome = Outcome(True, f'recovered from: {cause}', self.evidence())
        self._enter(S.IDLE, f'recovered from FAULT ({cause}); holding where the fingers are')

    def _enter(self, state: GripperState, message: str) -> None:
        if state != S.CALIBRATING:
            self.calibration = None   # whatever ends it (a request, a fault) ends the run
        self.state = state
        self.message = message
        if state == S.IDLE and self.motion.move is not None:
            goal = ReferencePoint(self.motion.goal)
            self._rest = {f: FingerReference(point=goal) for f in FINGERS}
        elif state in (S.NO_OBJECT, S.FAULT, S.STOPPED):
            self._rest = {f: self._hold_here(f) for f in FINGERS}

    # -- measurements and controller reports ---------------------------------------------
    def measure(self, finger: str, theta: float, pressure: float, t: float,
                sampled: Optional[float] = None) -> None:
        """
        Take a measurement of ``finger``: angle (rad), gauge pressure (Pa), arrival time (s).

        ``sampled`` is when it was taken, on the samples' own clock (s; a stamp): the speed
        filter and the free-bending prediction run on that clock, so a sample delivered
        late, in a burst, or from a plant that fell behind the wall clock (a simulation
        held up) advances them by the time the finger really had, not by the time its
        delivery took.  Freshness is judged on the arrival time ``t``.  None: ``t``.
        """
        w = self.watch[finger]
        clock = t if sampled is None else sampled
        if w.sampled > -math.inf and clock > w.sampled:
            dt = clock - w.sampled
            alpha = min(1.0, dt / SPEED_FILTER_TIME)
            w.speed += alpha * ((theta - w.theta) / dt - w.speed)
            w.slow_speed += min(1.0, dt / SLOW_SPEED_FILTER_TIME) * (w.speed - w.slow_speed)
        self.detectors[finger].measure(theta, pressure, clock)
        if self.state == S.CALIBRATING and self.calibration is not None:
            self.calibration.record(finger, clock, theta, pressure)
        w.theta, w.pressure, w.stamp, w.sampled = theta, pressure, t, clock
        self.health.measured(finger, t)

    def controller_report(self, finger: str, state: ControllerState, t: float) -> None:
        """Take ``finger``'s controller state (its ``controller_state`` topic) at time ``t``."""
        self.health.controller_report(finger, state, t)

    def controller_output(self, finger: str, t: float) -> None:
        """Note that ``finger``'s controller commanded its pump at time ``t``."""
        self.health.controller_output(finger, t)

    def reference_listeners(self, finger: str, count: int) -> None:
        """
        Note how many subscribers ``finger``'s reference has (the transport's match count).

        Until it has one the gripper is not ready: a controller that runs and commands its
        pump but has not been matched to our references yet would miss the first move (seen
        live: a goal right after IDLE left one finger at 0 deg).
        """
        self.health.reference_listeners(finger, count)

    def measurements_fresh(self, t: float) -> bool:
        """Whether both fingers were measured within ``stale_timeout`` of ``t``."""
        return self.health.fresh(t)

    def measured_within(self, t: float, age: float) -> bool:
        """Whether both fingers' newest measurements are at most ``age`` s old at ``t``."""
        return self.health.measured_within(t, age)

    # -- the loop ------------------------------------------------------------------------
    def step(self, t: float) -> Dict[str, FingerReference]:
        """Advance to time ``t`` (s); return each finger's reference."""
        cfg = self.config
        dt = self.dt if self.last_t is None else max(0.0, t - self.last_t)
        self.last_t = t
        # A step held up (a busy machine) judges no ages until the queue behind it is read.
        judge_ages = self._loop_stalls.tick(t)
        if self.state == S.STARTING:
            waiting = self.health.waiting_for(t)
            if waiting:
                self.message = 'waiting for ' + ', '.join(waiting)
            else:
                self._enter(S.IDLE, 'ready: both controllers running on fresh measurements')
            return dict(self._rest)
        if self.pending_command is not None:
            self._run_pending(t)
        if judge_ages and self.state.active and not self.health.fresh(t):
            self._fault('measurements stale')
        if judge_ages and self.state not in (S.FAULT, S.STOPPED):
            problems = self.health.controller_problems(t, tolerate_held=False,
                                                       at_rest=self.at_rest)
            if problems:
                self._fault('; '.join(problems))
        for f, w in self.watch.items():
            # A limit violation is sustained (limit_confirm), not one noisy sample.
            if w.pressure > cfg.design.safe_pressure:
                if w.over_since is None:
                    w.over_since = t
                if t - w.over_since >= cfg.limit_confirm and self.state != S.FAULT:
                    self._fault(f'{f} pressure {w.pressure / 1e3:.1f} kPa above the safe '
                                f'{cfg.design.safe_pressure / 1e3:.1f} kPa for '
                                f'{(t - w.over_since) * 1e3:.0f} ms')
            else:
                w.over_since = None
        for f, w in self.watch.items():
            if w.releasing_contact and (self.state != S.OPENING or
                                        self.detectors[f].force() < cfg.min_hold_force):
                w.releasing_contact = False
        left, right = self.watch['left'], self.watch['right']
        self.sync_error = abs(left.theta - right.theta)
        if self.at_rest:
            # At rest: hold where the last operation left the fingers (nothing before any).
            return dict(self._rest)
        if self.state == S.HOLDING:
            out, ending = self.sequence.holding(t)
            return self._after(out, ending)
        if self.state == S.CLOSING and not (left.contact or right.contact):
            self.peak_sync_error = max(self.peak_sync_error, self.sync_error)
        # Synchronization: the slowest free finger sets the pace of the common clock.
        point, _ = self.motion.advance(
            [w.theta for w in self.watch.values() if not w.contact], dt, t)
        if self.state == S.CLOSING:
            return self._after(*self.sequence.closing(t, point))
        if self.state == S.CALIBRATING:
            return self._calibrating(t, point)
        return self._moving(t, point)

    def _hold_here(self, finger: str) -> FingerReference:
        w = self.watch[finger]
        return FingerReference(point=ReferencePoint(
            min(max(w.theta, 0.0), self.config.design.max_angle)))

    def _moving(self, t: float, point: ReferencePoint) -> Dict[str, FingerReference]:
        cfg = self.config
        motion = self.motion
        finished = motion.finished
        short = self._out_of_reach()
        stuck = motion.waiting_longer_than(t, cfg.settle_timeout)
        if not finished and (short or stuck):
            # The common move waits for a finger that cannot come: a controller at its
            # pressure ceiling says so, or nothing moved for settle_timeout (blocked).
            if short:
                message = (f'goal {math.degrees(motion.goal):.1f} deg unreachable under the '
                           f'pressure ceiling: {short}')
            else:
                message = (f'goal {math.degrees(motion.goal):.1f} deg not reached: the common '
                           f'move waited {t - motion.paused_since:.1f} s for a finger that did '
                           f'not follow (blocked or slow): {self._angles()}')
            self.outcome = Outcome(False, message, self.evidence())
            self._enter(S.IDLE, message)
            # Ended short: hold where the fingers are (the reachable angle), not the goal
            # (a finger left on an unreachable goal would sit at the pressure ceiling).
            self._rest = {f: self._hold_here(f) for f in FINGERS}
            return dict(self._rest)
        if finished:
            done_time = motion.mark_done(t)
            close = all(abs(w.theta - motion.goal) <= cfg.goal_tolerance
                        for w in self.watch.values())
            late = t - done_time > cfg.settle_timeout
            if close or late or short:
                what = 'open' if self.state == S.OPENING else \
                    f'at {math.degrees(motion.goal):.1f} deg'
                if close:
                    message = what
                elif short:
                    # The controller says so (its pressure at the ceiling, the finger
                    # short): no point in waiting for settle_timeout.
                    message = (f'goal {math.degrees(motion.goal):.1f} deg unreachable under '
                               f'the pressure ceiling: {short}')
                else:
                    message = (f'goal not reached within {cfg.settle_timeout:g} s (blocked '
                               f'or slow): {self._angles()}')
                self.outcome = Outcome(close, message, self.evidence())
                self._enter(S.IDLE, self.outcome.message)
        return {f: FingerReference(point=point) for f in FINGERS}

    def _after(self, out: Dict[str, FingerReference], ending: Optional[Ending]
               ) -> Dict[str, FingerReference]:
        """Enter the grasp sequence's ending, if any; the references of this period."""
        if ending is not None:
            if ending.state == S.FAULT:
                self._fault(ending.message)
            else:
                self._finish(ending.state, ending.success, ending.message)
        return out if self.state.active else dict(self._rest)

    def _finish(self, state: GripperState, success: bool, message: str) -> None:
        self.outcome = Outcome(success, message, self.evidence())
        if state != S.HOLDING:
            self.motion.stop()
        self._enter(state, message)

    def _fault(self, reason: str) -> None:
        self.motion.stop()
        self.outcome = Outcome(False, f'fault: {reason}', self.evidence())
        self._enter(S.FAULT, reason + ': pumps stopped')

    # -- what the measurements say -------------------------------------------------------
    def contact_force(self, finger: str) -> float:
        """Return the estimated contact force of ``finger``, N (see ``GraspSequence``)."""
        return self.sequence.contact_force(finger)

    def _out_of_reach(self) -> str:
        return unreachable_fingers(self.watch, self.health)

    def _angles(self) -> str:
        return describe_angles(self.watch)

    def evidence(self) -> Dict[str, FingerEvidence]:
        """Per-finger evidence now (contact angle, deficit, estimated force)."""
        out = {}
        for f, w in self.watch.items():
            det = self.detectors[f]
            out[f] = FingerEvidence(
                contact=w.contact,
                contact_angle=w.contact_angle if w.contact_angle is not None else math.nan,
                angle=w.theta, pressure=w.pressure, deficit=det.deficit,
                force=self.contact_force(f))
        return out

    @property
    def stalls(self) -> int:
        """Return how many steps came more than ``stall_gap`` after the previous one."""
        return self._loop_stalls.stalls

    @property
    def longest_stall(self) -> float:
        """Return the longest gap between two steps, s."""
        return self._loop_stalls.longest_stall

    @property
    def at_rest(self) -> bool:
        """Whether no operation runs (STARTING, IDLE, NO_OBJECT, FAULT, STOPPED; rest_grace)."""
        return not self.state.active

    @property
    def pumps_stopped(self) -> bool:
        """Whether the controllers must hold their pumps at zero (FAULT, STOPPED)."""
        return self.state.pumps_stopped


COORDINATOR_NODE_PARAMETERS = (
    ParameterSpec('control_rate', 'double', 100.0, 'Hz', 'Rate of the loop that streams the '
                  'common reference.', 1.0, 1000.0, read_only=True),
    ParameterSpec('grasp_timeout', 'double', 15.0, 's', 'A grasp service call answers by then '
                  '(timed out) at the latest.', 0.1, 300.0),
    ParameterSpec('release_timeout', 'double', 15.0, 's', 'A release service call answers by '
                  'then at the latest.', 0.1, 300.0),
    ParameterSpec('allow_stalling', 'bool', True, '', 'A gripper action goal stopped by an '
                  'object (a grasp) succeeds; false: it aborts (ros2_controllers semantics).'),
    ParameterSpec('action_timeout', 'double', 20.0, 's', 'A gripper action goal without a '
                  'verdict by then aborts (the fingers hold where they are).', 0.5, 300.0),
    ParameterSpec('calibration_timeout', 'double', 20.0, 's', 'A calibrate service call '
                  'answers by then at the latest.', 0.1, 300.0),
    ParameterSpec('calibrate_on_start', 'bool', False, '', 'Run the calibration move once, '
                  'when the gripper is first ready, before it reports IDLE (STARTING, '
                  'CALIBRATING, IDLE; nothing may be between the fingers).', read_only=True),
    ParameterSpec('calibration_file', 'string', '', '', 'JSON file of the per-finger static '
                  'gains: read at start (when its design is this one), written after each '
                  "accepted calibration; empty: none (the design's gains until a calibration).",
                  read_only=True),
    ParameterSpec('gripper_cmd_parallel', 'bool', False, '', "GripperCommand's position is the "
                  "sum of both finger joints (MoveIt's parallel: true): each finger goes to "
                  'half of it.', read_only=True),
)
"""The coordinator node's own parameters (besides :class:`CoordinatorConfig`'s)."""
