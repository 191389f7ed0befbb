# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Gripper goals as arm stacks send them, and the verdicts they get (ROS-free).

The semantics of ``control_msgs/action/GripperCommand`` and
``ParallelGripperCommand`` on this gripper, after ros2_controllers'
gripper_action_controller:

* a goal is a bending angle for both fingers (rad, in sync) and a largest contact
  force per finger (N; 0 = the configured ``grasp_force``);
* a goal above the present angle closes like a grasp toward it: free fingers
  stop at the goal (``reached_goal``), fingers stopped by an object are regulated
  to the force (``stalled``); a goal at or below it moves there (0: release);
* SUCCEEDED on reaching the goal, or on stalling against an object when
  ``allow_stalling``; ABORTED on FAULT, on a grasp that can neither reach the goal
  nor hold (at the ceiling, lost hold), on stalling without ``allow_stalling``, on
  a STOP and at the timeout.  A cancel holds the fingers where they are.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional, Sequence

from spa_gripper.core.errors import InvalidReferenceError
from spa_gripper.core.grasp.coordinator import Coordinator, MAX_GRASP_FORCE
from spa_gripper.core.grasp.states import GripperState
from spa_gripper.core.model.finger import FINGERS

S = GripperState

SUCCESS_MAX_AGE = 0.1
"""s: a success is declared only on measurements of both fingers at most this old; older
ones (a plant or driver that just stopped) leave the verdict waiting, for fresh ones or for
the FAULT that the stale measurements bring (seen: a release answered success just after
sim_plant was stopped, on its last samples)."""


class GoalStatus(enum.StrEnum):
    """Where a goal stands."""

    ACTIVE = 'active'
    SUCCEEDED = 'succeeded'
    ABORTED = 'aborted'
    CANCELED = 'canceled'


class GoalMotion(enum.StrEnum):
    """What a goal does, from where the fingers are when it starts."""

    GRASP = 'grasp'
    """Closes toward a position above the present angle and holds what it meets."""
    RELEASE = 'release'
    """Opens (a goal at 0 within the tolerance)."""
    MOVE = 'move'
    """Moves to a position at or below the present angle."""


@dataclass(frozen=True)
class GripperGoal:
    """
    One goal: both fingers to ``position`` (rad) with at most ``max_effort`` (N) each.

    ``max_effort`` 0 means the configured ``grasp_force`` (and with that 0, the
    squeeze rule).
    """

    position: float
    max_effort: float = 0.0

    @classmethod
    def checked(cls, position: float, max_effort: float, max_angle: float) -> 'GripperGoal':
        """
        Validate a goal.

        Raises
        ------
        InvalidReferenceError
            For a non-finite or out-of-range position (rad) or effort (N).

        """
        try:
            position, max_effort = float(position), float(max_effort)
        except (TypeError, ValueError):
            raise InvalidReferenceError('goal position and max_effort must be numbers') from None
        if not math.isfinite(position) or not 0.0 <= position <= max_angle:
            raise InvalidReferenceError(
                f'goal position {position} rad is outside [0, {max_angle:.4f}] rad')
        if not math.isfinite(max_effort) or not 0.0 <= max_effort <= MAX_GRASP_FORCE:
            raise InvalidReferenceError(
                f'goal max_effort {max_effort} N is outside [0, {MAX_GRASP_FORCE:g}] N')
        return cls(position, max_effort)

    @classmethod
    def from_gripper_command(cls, position: float, max_effort: float, max_angle: float,
                             parallel_sum: bool = False) -> 'GripperGoal':
        """
        Read a GripperCommand goal.

        With ``parallel_sum`` the position is the sum of the two finger joints (MoveIt's
        ``parallel: true`` sends that): each finger goes to half of it.
        """
        try:
            position = float(position)
        except (TypeError, ValueError):
            raise InvalidReferenceError('goal position must be a number') from None
        return cls.checked(position / 2.0 if parallel_sum else position, max_effort, max_angle)

    @classmethod
    def from_joint_command(cls, names: Sequence[str], positions: Sequence[float],
                           efforts: Sequence[float], joint_names: Sequence[str],
                           max_angle: float, tolerance: float) -> 'GripperGoal':
        """
        Read a ParallelGripperCommand goal (``sensor_msgs/JointState`` command).

        One joint name: both fingers go there.  Two: they must ask for the same angle
        (within ``tolerance``, rad): the fingers move in sync.  ``effort`` (optional)
        is the largest contact force; several values: the smallest.

        Raises
        ------
        InvalidReferenceError
            For unknown or repeated names, a missing position, positions that differ.

        """
        names = list(names)
        if not names or len(names) > len(joint_names) or len(set(names)) != len(names):
            raise InvalidReferenceError(
                f'the command names {names}: expected one or both of {list(joint_names)}')
        unknown = [n for n in names if n not in joint_names]
        if unknown:
            raise InvalidReferenceError(f'unknown joints {unknown}; this gripper has '
                                        f'{list(joint_names)}')
        if len(positions) != len(names):
            raise InvalidReferenceError(
                f'{len(names)} joint names but {len(positions)} positions')
        values = [float(p) for p in positions]
        if any(not math.isfinite(v) for v in values):
            raise InvalidReferenceError(f'goal positions must be finite, got {values}')
        if max(values) - min(values) > tolerance:
            raise InvalidReferenceError(
                f'the fingers move in sync: positions {values} differ by more than '
                f'{tolerance:.4f} rad')
        effort = min(float(e) for e in efforts) if len(efforts) else 0.0
        return cls.checked(sum(values) / len(values), effort, max_angle)


@dataclass(frozen=True)
class GoalReport:
    """What the action reports (feedback, and the result at the end)."""

    status: GoalStatus
    position: float
    """Mean bending angle of the fingers, rad."""
    angles: tuple
    """Each finger's angle, rad (FINGERS order)."""
    forces: tuple
    """Each finger's estimated contact force, N."""
    stalled: bool
    reached_goal: bool
    message: str

    @property
    def effort(self) -> float:
        """Mean estimated contact force per finger, N."""
        return sum(self.forces) / len(self.forces)


class GoalTracker:
    """
    Runs one goal on a :class:`Coordinator` and decides its verdict.

    Parameters
    ----------
    goal : GripperGoal
        The goal.
    coordinator : Coordinator
        The gripper's core (the caller holds its lock).
    t : float
        Start time, s.
    timeout : float
        ABORTED after this long without a verdict, s.
    allow_stalling : bool
        A goal stopped by an object (HOLDING) succeeds.

    Raises
    ------
    InvalidReferenceError
        When the coordinator refuses to start (not ready, FAULT); nothing changes.

    """

    def __init__(self, goal: GripperGoal, coordinator: Coordinator, t: float, timeout: float,
                 allow_stalling: bool) -> None:
        self.goal = goal
        self.core = coordinator
        self.deadline = t + timeout
        self.timeout = timeout
        self.allow_stalling = allow_stalling
        self.verdict: Optional[GoalReport] = None
        tolerance = coordinator.config.goal_tolerance
        current = self._mean_angle()
        self.closing = goal.position > current + tolerance
        if self.closing:
            coordinator.grasp(t, force=goal.max_effort or None, close_angle=goal.position)
            self.motion = GoalMotion.GRASP
        elif goal.position <= tolerance:
            coordinator.release(t)
            self.motion = GoalMotion.RELEASE
        else:
            coordinator.command(goal.position, t)
            self.motion = GoalMotion.MOVE

    def _mean_angle(self) -> float:
        return sum(self.core.watch[f].theta for f in FINGERS) / len(FINGERS)

    def report(self, status: GoalStatus, message: str = '') -> GoalReport:
        """Return the report of the goal now (feedback while ACTIVE)."""
        core = self.core
        angles = tuple(core.watch[f].theta for f in FINGERS)
        forces = tuple(core.contact_force(f) for f in FINGERS)
        stalled = core.state == S.HOLDING or (
            status != GoalStatus.ACTIVE and any(core.watch[f].contact for f in FINGERS))
        tolerance = core.config.goal_tolerance
        if self.goal.position <= tolerance:
            # Fully open: a finger reads at or a little below zero when it is open (its
            # elastic return overshoots; the flex sensor's zero): that is the goal reached.
            reached = all(a <= self.goal.position + tolerance for a in angles)
        else:
            reached = all(abs(a - self.goal.position) <= tolerance for a in angles)
        return GoalReport(status, sum(angles) / len(angles), angles, forces, stalled,
                          reached, message or core.message)

    def poll(self, t: float) -> Optional[GoalReport]:
        """Return the verdict once there is one (and keep it), else None."""
        if self.verdict is not None:
            return self.verdict
        core = self.core
        state = core.state
        outcome = core.outcome.text() if core.outcome is not None else core.message
        if state == S.FAULT:
            return self._end(GoalStatus.ABORTED, f'FAULT: {core.message}')
        if state == S.STOPPED:
            return self._end(GoalStatus.ABORTED, 'stopped by request')
        if core.measured_within(t, SUCCESS_MAX_AGE):
            # (Nothing below is proven on older measurements: wait for fresh ones, or the
            # FAULT that stale ones bring.)
            verdict = self._settled_verdict(state, outcome)
            if verdict is not None:
                return verdict
        if t > self.deadline:
            core.hold_here(t)
            return self._end(GoalStatus.ABORTED, f'timed out after {self.timeout:g} s in '
                             f'{state.value}; holding where the fingers are')
        return None

    def _settled_verdict(self, state: GripperState, outcome: str) -> Optional[GoalReport]:
        """Return the verdict the state gives on fresh measurements (None: none yet)."""
        core = self.core
        if state == S.HOLDING:
            if self.allow_stalling:
                return self._end(GoalStatus.SUCCEEDED, f'stalled against an object: {outcome}')
            return self._end(GoalStatus.ABORTED, f'stalled against an object and '
                             f'allow_stalling is false: {outcome}')
        if state == S.NO_OBJECT:
            if self.closing and core.sequence.reached_goal:
                return self._end(GoalStatus.SUCCEEDED, f'reached the goal: {outcome}')
            return self._end(GoalStatus.ABORTED, outcome)
        if state == S.IDLE and not self.closing:
            report = self.report(GoalStatus.ACTIVE)
            if report.reached_goal or self.motion is GoalMotion.RELEASE:
                return self._end(GoalStatus.SUCCEEDED, f'reached the goal: {outcome}')
            return self._end(GoalStatus.ABORTED, f'the move ended short of the goal: '
                             f'{outcome}')
        return None

    def cancel(self, t: float) -> GoalReport:
        """Cancel: hold the fingers where they are (no verdict yet: CANCELED)."""
        if self.verdict is None:
            self.core.hold_here(t)
            self._end(GoalStatus.CANCELED, 'canceled: holding where the fingers are')
        return self.verdict

    def preempt(self) -> GoalReport:
        """End this goal because a newer one replaces it (ABORTED, the motion goes on)."""
        if self.verdict is None:
            self._end(GoalStatus.ABORTED, 'preempted by a newer goal')
        return self.verdict

    def _end(self, status: GoalStatus, message: str) -> GoalReport:
        self.verdict = self.report(status, message)
        return self.verdict
