# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The grasp sequence, ROS-free: contact per finger, the squeeze, and the hold.

:class:`GraspSequence` runs one grasp on the coordinator's common closing move and the
fingers it watches (:class:`FingerWatch`):

1. **Closing.** Each free finger is judged by its contact detector every period: contact
   (the finger then rests at the static pressure of its contact angle while the other
   closes), a controller not responding, or a free finger at the pressure ceiling (no
   object).  A move that ends with the free fingers closed, or not closing, is no object.
2. **Squeeze.** Once both touch, each holds its contact pressure plus the pressure of
   ``squeeze`` (or the pressure its force estimate says gives ``force_target``), and after
   ``hold_settle`` the hold is judged: HOLDING only if both fingers show ``min_hold_force``.
3. **Hold.** While HOLDING the force target is followed as the object yields, and a hold
   that loses its force for ``hold_settle`` is no object.

It returns each finger's reference and, when the grasp ends, an :class:`Ending`; the
coordinator turns that into its state and outcome.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Dict, List, Mapping, Optional, Tuple

from spa_gripper.core.control.trajectory import FingerReference, ReferencePoint
from spa_gripper.core.grasp.contact import ContactDetector, Verdict
from spa_gripper.core.grasp.health import GripperHealth
from spa_gripper.core.grasp.motion import SynchronizedMotion
from spa_gripper.core.grasp.states import ControllerState, GripperState
from spa_gripper.core.model.finger import FINGERS

__all__ = ['Ending', 'FingerWatch', 'GraspSequence', 'GraspSequenceConfig', 'describe_angles',
           'unreachable_fingers']

S = GripperState

HOLD_SETTLED_SHARE = 0.05
"""A finger's pressure within this share of its hold (or :data:`HOLD_SETTLED_FLOOR`) is there."""
HOLD_SETTLED_FLOOR = 1.0e3
"""Pa: the smallest pressure difference a hold counts as settled within."""
BALANCE_LIMIT = 0.3
"""Largest share of the force target the balance moves from one finger to the other."""
BALANCE_FLOOR = 1.5
"""The balance never takes a finger below this many times ``min_hold_force``."""
SQUEEZE_BALANCE_LEAD = 0.1
"""s: the squeeze rule's balance looks this far ahead (with its own gain: 0.3 s let the
tomato slide 0.85 mm against 0.59 at 0.1 s on design gains, benchmarks/README.md)."""
BALANCE_LEAD = 0.3
"""s: the balance acts on the drift this far ahead (its rate): a yielding sponge's slide
during the lift 1.26 -> 0.96 mm at most (benchmarks/README.md, "Force while an object
yields")."""


@dataclass
class FingerWatch:
    """Per-finger observation state (measurements, contact; health: ``Coordinator.health``)."""

    theta: float = 0.0
    speed: float = 0.0
    slow_speed: float = 0.0                # speed low-passed again (the force reported)
    pressure: float = 0.0
    stamp: float = -math.inf               # last measurement's arrival, s
    sampled: float = -math.inf             # when it was taken, on the samples' clock, s
    contact: bool = False
    # In contact when the release began: its force is still reported (the object still
    # presses while the fingers open) until it falls below min_hold_force.
    releasing_contact: bool = False
    contact_time: Optional[float] = None
    contact_declared: Optional[float] = None   # when the rules declared it (the loop's t), s
    contact_angle: Optional[float] = None
    contact_pressure: Optional[float] = None
    over_since: Optional[float] = None


@dataclass(frozen=True)
class GraspSequenceConfig:
    """
    The coordinator settings a grasp runs on (see ``CoordinatorConfig`` for each).

    Attributes
    ----------
    ceiling_pressure : float
        The highest pressure held, Pa.
    squeeze : float
        Bending offset beyond contact a hold presses with, rad.
    hold_settle : float
        Time a hold settles before it is judged, and a lost hold is tolerated, s.
    settle_timeout : float
        Longest wait for a move's end or a force target's pressures, s.
    min_hold_force : float
        The least contact force per finger that counts as holding, N.
    tip_stiffness : float
        The fingertip's contact stiffness, N/m.
    length : float
        The finger's length, m.
    goal_tolerance : float
        How close to the close angle a free finger counts as closed, rad.
    response_timeout : float
        How long a lagging finger may show no progress before its controller is not
        responding, s.
    balance_gain : float
        Force moved between the fingers per rad of the object's drift from where it was
        touched, N/rad (0: each finger held alone).
    balance_squeeze : bool
        Whether the squeeze rule (no force target) is balanced too.
    balance_squeeze_gain : float
        The squeeze rule's balance gain, N/rad (its drift led over
        :data:`SQUEEZE_BALANCE_LEAD`).
    hold_force_lead : float
        Share of the finger's damping time ``2 zeta / wn`` by which a held force target's
        pressure leads the finger's slow speed in HOLDING (0: none; see
        :meth:`GraspSequence._regulate_force`).

    """

    ceiling_pressure: float
    squeeze: float
    hold_settle: float
    settle_timeout: float
    min_hold_force: float
    tip_stiffness: float
    length: float
    goal_tolerance: float
    response_timeout: float
    balance_gain: float = 0.0
    balance_squeeze: bool = False
    balance_squeeze_gain: float = 0.0
    hold_force_lead: float = 0.0


@dataclass(frozen=True)
class Ending:
    """How a grasp ended: the gripper's next state, whether it succeeded, and why."""

    state: GripperState
    success: bool
    message: str


def describe_angles(watch: Mapping[str, FingerWatch]) -> str:
    """Each finger's measured angle, for a message."""
    return ', '.join(f'{f} {math.degrees(w.theta):.1f} deg' for f, w in watch.items())


def unreachable_fingers(watch: Mapping[str, FingerWatch], health: GripperHealth) -> str:
    """
    Name the fingers whose controller reports TARGET_UNREACHABLE, with their angles.

    Returns '' when none does.  The angle a finger holds is the one it reaches.
    """
    return ', '.join(f'{f} reaches {math.degrees(w.theta):.1f} deg' for f, w in watch.items()
                     if health.fingers[f].controller == ControllerState.TARGET_UNREACHABLE)


class GraspSequence:
    """
    One grasp's closing, squeeze and hold (see the module docstring).

    Parameters
    ----------
    config : GraspSequenceConfig
        The settings.
    watch : mapping of str to FingerWatch
        The coordinator's per-finger observations (read, and the contact fields written).
    detectors : mapping of str to ContactDetector
        Each finger's contact detector (prediction, verdicts, force estimate).
    health : GripperHealth
        The controllers' reports (a target out of reach).
    motion : SynchronizedMotion
        The common closing move.

    Attributes
    ----------
    force_target : float or None
        The contact force per finger the hold regulates to, N (None: the squeeze rule).
    close_target : float
        Where the grasp closes to when it meets nothing, rad.
    reached_goal : bool
        Whether the grasp closed to ``close_target`` without contact.
    held : dict of str to float or None
        The pressure each finger holds once both touch, Pa.

    """

    def __init__(self, config: GraspSequenceConfig, watch: Mapping[str, FingerWatch],
                 detectors: Mapping[str, ContactDetector], health: GripperHealth,
                 motion: SynchronizedMotion, close_target: float) -> None:
        self.config = config
        self.watch = watch
        self.detectors = detectors
        self.health = health
        self.motion = motion
        self.force_target: Optional[float] = None
        self.balance = True
        self.close_target = close_target
        self.reached_goal = False
        self.held: Dict[str, Optional[float]] = dict.fromkeys(FINGERS)
        self.hold_since: Optional[float] = None
        self.weak_since: Optional[float] = None
        # The squeeze rule's pressures at the hold's start, Pa (the balance moves from them).
        self.squeeze_held: Dict[str, float] = {}

    def start(self, close_target: float, force_target: Optional[float],
              balance: bool = True) -> None:
        """
        Begin a grasp toward ``close_target`` (rad), regulated to ``force_target`` (N).

        ``balance``: whether the hold may move force between the fingers
        (:meth:`balanced_targets`); False keeps ``force_target`` on each finger (a force
        asked explicitly, max_effort, is the largest per finger).
        """
        self.force_target = force_target
        self.balance = balance
        self.close_target = close_target
        self.reached_goal = False
        for f, w in self.watch.items():
            w.contact = w.releasing_contact = False
            w.contact_time = w.contact_angle = w.contact_pressure = None
            w.contact_declared = None
            self.detectors[f].reset_rules()
        self.hold_since = None
        self.weak_since = None
        self.squeeze_held = {}

    def clear_holds(self) -> None:
        """Forget the hold pressures (a new move is planned)."""
        self.held = dict.fromkeys(FINGERS)

    def contact_force(self, finger: str) -> float:
        """
        Estimated tip contact force of ``finger``, N (0 when no contact is detected).

        Through a release, a finger that was in contact reports its force until the
        estimate falls below ``min_hold_force``: opening does not free it at once.

        In contact under the gripper's own force target (:attr:`yield_aware`) the damping's
        share is left out, at the finger's slow speed (``slow_speed``: through the fast one
        alone sensor noise reads 0.09 N on Design 1); otherwise the estimate is
        quasi-static.
        """
        w = self.watch[finger]
        if not (w.contact or w.releasing_contact):
            return 0.0
        speed = w.slow_speed if w.contact and self.yield_aware else 0.0
        return self.detectors[finger].force(speed)

    @property
    def yield_aware(self) -> bool:
        """
        Whether the hold leaves the finger's damping out of its force: a balanced target.

        Not without the balance (``balance_gain`` 0), nor under an explicit force
        (max_effort, not balanced): there the damping term pressed harder with the
        finger an object slides toward and let the other give way (on design gains a
        force_limited grasp pushed 6 objects out of 100), and its 0.49 N on a yielding
        sponge read under ``min_hold_force``.  Not in the squeeze rule (design gains):
        there the gain error dwarfs the damping's share, and 2 sponges in 50 read under
        ``min_hold_force`` (benchmarks/README.md, "Force while an object yields").
        """
        return (self.balance and self.force_target is not None and
                self.config.balance_gain > 0.0)

    def _held_references(self) -> Dict[str, FingerReference]:
        return {f: FingerReference(pressure=self.held[f]) for f in FINGERS}

    # -- closing -------------------------------------------------------------------------
    def closing(self, t: float, point: ReferencePoint
                ) -> Tuple[Dict[str, FingerReference], Optional[Ending]]:
        """One closing period at ``t`` (s) on the common ``point``: contact, squeeze or an end."""
        direction = self.motion.direction
        out = {}
        for f, w in self.watch.items():
            if not w.contact:
                ending = self._assess_contact(f, w, t, point, direction)
                if ending is not None:
                    return {}, ending
            out[f] = FingerReference(pressure=w.contact_pressure) if w.contact else \
                FingerReference(point=point)
        if all(w.contact for w in self.watch.values()):
            return self._squeeze(t)
        if self.motion.finished:
            ending = self._closed_without_contact(t)
            if ending is not None:
                return {}, ending
        return out, None

    def _assess_contact(self, f: str, w: FingerWatch, t: float, point: ReferencePoint,
                        direction: float) -> Optional[Ending]:
        """Judge one free finger; the grasp's end when that ends it (FAULT or NO_OBJECT)."""
        cfg = self.config
        det = self.detectors[f]
        verdict = det.assess(t, w.speed, direction * (point.position - w.theta))
        if verdict == Verdict.CONTACT:
            w.contact = True
            w.contact_time = det.contact_time
            w.contact_declared = t
            w.contact_angle = det.contact_angle
            # Hold the static pressure of the contact angle: the finger rests against the
            # object without pushing (the pressure that moved it there was mostly
            # accelerating it, and would become force).  Never below ambient: a finger
            # touched while bent back (a syringe below ambient) holds at 0 Pa gauge.
            w.contact_pressure = min(max(det.static_pressure(w.theta), 0.0),
                                     cfg.ceiling_pressure)
        elif verdict == Verdict.NOT_RESPONDING:
            return Ending(S.FAULT, False,
                          f'{f} controller not responding: it lags the reference by '
                          f'{math.degrees(direction * (point.position - w.theta)):.1f} '
                          f'deg with no progress for {cfg.response_timeout:g} s '
                          f'({det.describe()})')
        elif verdict == Verdict.AT_CEILING:
            other = [g for g, v in self.watch.items() if g != f and v.contact]
            touched = f'; {other[0]} touched at ' \
                f'{math.degrees(self.watch[other[0]].contact_angle):.1f} deg' if other else ''
            return Ending(S.NO_OBJECT, False,
                          f'{f} could not close beyond {math.degrees(w.theta):.1f} deg: '
                          f'at the pressure ceiling ({w.pressure / 1e3:.1f} kPa) with no '
                          f'contact (deficit {math.degrees(det.deficit):.1f} deg)' + touched)
        return None

    def _closed_without_contact(self, t: float) -> Optional[Ending]:
        """After the closing move: NO_OBJECT once the free fingers closed or timed out."""
        cfg = self.config
        done_time = self.motion.mark_done(t)
        free = [w for w in self.watch.values() if not w.contact]
        closed = all(abs(w.theta - self.close_target) <= cfg.goal_tolerance for w in free)
        if not closed and t - done_time <= cfg.settle_timeout:
            return None
        touched = [f for f, w in self.watch.items() if w.contact]
        target = self.close_target
        msg = f'closed fully to {math.degrees(target):.0f} deg without contact' \
            if not touched else f'only {touched[0]} touched something; the other closed fully'
        if not closed:
            msg = f'the fingers did not reach {math.degrees(target):.0f} deg ' \
                  f'within {cfg.settle_timeout:g} s and showed no contact ' \
                  f'({describe_angles(self.watch)})'
            short = unreachable_fingers(self.watch, self.health)
            if short:
                msg += f'; unreachable under the pressure ceiling: {short}'
        self.reached_goal = closed and not touched
        return Ending(S.NO_OBJECT, False, msg)

    # -- squeeze and hold ----------------------------------------------------------------
    def _squeeze(self, t: float) -> Tuple[Dict[str, FingerReference], Optional[Ending]]:
        """Both fingers touch: hold contact plus squeeze pressures, then judge the hold."""
        cfg = self.config
        if self.hold_since is None:
            self.hold_since = t
            for f, w in self.watch.items():
                squeeze = self.detectors[f].static_pressure(cfg.squeeze)
                self.held[f] = min(w.contact_pressure + squeeze, cfg.ceiling_pressure)
            self.squeeze_held = dict(self.held)
        self._regulate_force()
        if t - self.hold_since < cfg.hold_settle:
            return self._held_references(), None
        weak = self._weak_fingers()
        if weak and self.force_target is not None and not self._pressures_settled() and \
                t - self.hold_since < cfg.hold_settle + cfg.settle_timeout:
            # Force control still bringing the pressures to the force target (a soft
            # object yields while they move): judge the hold once they are there.
            return self._held_references(), None
        if weak:
            return {}, Ending(S.NO_OBJECT, False, 'no hold: ' + '; '.join(weak))
        left, right = self.watch['left'], self.watch['right']
        difference = abs(left.contact_time - right.contact_time) * 1e3
        return self._held_references(), Ending(
            S.HOLDING, True,
            f'holding: contact at {math.degrees(left.contact_angle):.1f} / '
            f'{math.degrees(right.contact_angle):.1f} deg, contact-time '
            f'difference {difference:.0f} ms, '
            + (f'squeeze {math.degrees(cfg.squeeze):.0f} deg'
               if self.force_target is None else 'force-limited') +
            ', estimated force '
            f'{self.contact_force("left"):.2f} / '
            f'{self.contact_force("right"):.2f} N' + self._force_note())

    def holding(self, t: float) -> Tuple[Dict[str, FingerReference], Optional[Ending]]:
        """One HOLDING period: follow the force target; end the hold once its force is lost."""
        self._regulate_force(self.config.hold_force_lead)
        weak = self._weak_fingers()
        if not weak:
            self.weak_since = None
        else:
            if self.weak_since is None:
                self.weak_since = t
            if t - self.weak_since >= self.config.hold_settle:
                return {}, Ending(S.NO_OBJECT, False, 'lost the hold: ' + '; '.join(weak))
        return self._held_references(), None

    def _pressures_settled(self) -> bool:
        """Whether each finger's measured pressure is within 5 % (or 1 kPa) of its hold."""
        return all(abs(self.watch[f].pressure - self.held[f]) <=
                   max(HOLD_SETTLED_FLOOR, HOLD_SETTLED_SHARE * self.held[f]) for f in FINGERS)

    def _regulate_force(self, lead: float = 0.0) -> None:
        """
        With a force target, hold the pressure whose estimated contact force is the target.

        The estimate is ``F = k_tip L (k_s P - theta - d(theta'))`` (``d``: the share
        of the finger's damping, :meth:`ContactDetector.damping_deficit`), so the
        pressure for force F at the finger's present angle and speed is ``(F / (k_tip L)
        + theta + d) / k_s``; recomputed every period, it follows the object as it yields.
        It takes ``d`` at the fast speed, which stops with the finger at an impact (at the
        slow one a strawberry's peak rose from 68 to 73 % of its crush force); the force
        reported takes it at the slow one (:meth:`contact_force`: one sample, less noise).
        Capped at the ceiling (the force then falls short, and the reply says so) and
        never below the contact pressure.
        In HOLDING ``lead`` (``hold_force_lead``) adds ``lead d`` at the slow speed: a
        yielding object keeps the finger moving in, and the contact damps that motion
        beyond the finger's own damping, so without it a sponge's force was still up to 13 %
        short at the end of the lift (benchmarks/README.md, "The held force's lead").
        The targets are balanced (:meth:`balanced_targets`) to keep the object where it
        was touched; without a force target the squeeze rule's pressures are
        (:meth:`_balance_squeeze`).
        """
        if self.force_target is None:
            self._balance_squeeze()
            return
        cfg = self.config
        for f, target in self.balanced_targets().items():
            w, det = self.watch[f], self.detectors[f]
            damping = det.damping_deficit(w.speed) + lead * det.damping_deficit(w.slow_speed) \
                if self.yield_aware else 0.0
            pressure = det.static_pressure(target / (cfg.tip_stiffness * cfg.length) +
                                           w.theta + damping)
            self.held[f] = min(max(pressure, w.contact_pressure), cfg.ceiling_pressure)

    def balance_force(self, gain: Optional[float] = None, lead: float = BALANCE_LEAD) -> float:
        """
        Return the force to move from the left finger to the right one, N (< 0: the other way).

        An object that slides toward the right finger bends the left finger further and
        lets the right one open: the drift ``((theta_l - theta_l0) - (theta_r - theta_r0))
        / 2`` from the contact angles is its sideways movement over the finger length,
        and a squeeze that presses both alike leaves it at 0.  The force is ``gain``
        (N/rad, default ``balance_gain``) times the drift led by its rate over ``lead``
        (s, default :data:`BALANCE_LEAD`); 0 before both fingers touch.
        """
        gain = self.config.balance_gain if gain is None else gain
        left, right = self.watch['left'], self.watch['right']
        if gain == 0.0 or left.contact_angle is None or right.contact_angle is None:
            return 0.0
        drift = 0.5 * ((left.theta - left.contact_angle) - (right.theta - right.contact_angle))
        rate = 0.5 * (left.speed - right.speed)
        return gain * (drift + lead * rate)

    def balanced_targets(self) -> Dict[str, float]:
        """
        Return each finger's force target, N: the grasp's, moved toward the drifting side.

        :meth:`balance_force` goes from the finger the object moves away from to the one
        it moves toward, at most :data:`BALANCE_LIMIT` of the target, never leaving a
        finger below :data:`BALANCE_FLOOR` times ``min_hold_force``; nothing moves for a
        force asked explicitly (:meth:`start`).  Equal estimated forces alone let a 15 g
        sponge slide 1.4 mm during the lift (its true forces differ while it yields);
        balanced, 0.8 mm (benchmarks/README.md, "Hold balance").  Taking force only off
        the finger the object leaves (no finger over the target) let 1-2 eggs in 50 slip.
        """
        target = self.force_target
        cfg = self.config
        if not self.balance:
            return {f: target for f in FINGERS}
        limit = min(BALANCE_LIMIT, max(0.0, 1.0 - BALANCE_FLOOR * cfg.min_hold_force / target))
        share = max(-limit, min(limit, self.balance_force() / target))
        return {'left': target * (1.0 - share), 'right': target * (1.0 + share)}

    def _balance_squeeze(self) -> None:
        """
        Move the squeeze rule's pressures by :meth:`balance_force`'s pressure.

        With ``balance_squeeze_gain`` and :data:`SQUEEZE_BALANCE_LEAD`; at most
        :data:`BALANCE_LIMIT` of each finger's squeeze pressure (its hold over its contact
        pressure) either way, so a finger keeps most of its squeeze force.
        """
        if not self.squeeze_held or not self.config.balance_squeeze:
            return
        cfg = self.config
        moved = self.balance_force(cfg.balance_squeeze_gain, SQUEEZE_BALANCE_LEAD) / \
            (cfg.tip_stiffness * cfg.length)   # rad of deficit
        for f, sign in (('left', -1.0), ('right', 1.0)):
            base, w = self.squeeze_held[f], self.watch[f]
            room = BALANCE_LIMIT * max(0.0, base - w.contact_pressure)
            shift = max(-room, min(room, sign * self.detectors[f].static_pressure(moved)))
            self.held[f] = min(max(base + shift, w.contact_pressure), cfg.ceiling_pressure)

    def _force_note(self) -> str:
        if self.force_target is None:
            return ''
        short = [f for f in FINGERS if self.held[f] >= self.config.ceiling_pressure]
        note = f', requested {self.force_target:.2f} N'
        if short:
            note += f' (limited by the pressure ceiling on {" and ".join(short)})'
        return note

    def _weak_fingers(self) -> List[str]:
        """Describe the fingers whose estimated contact force is below ``min_hold_force``."""
        return [f'{f} shows {self.contact_force(f):.2f} N (< {self.config.min_hold_force:g} N, '
                f'{self.detectors[f].describe()})'
                for f in FINGERS if self.contact_force(f) < self.config.min_hold_force]
