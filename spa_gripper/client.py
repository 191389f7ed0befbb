# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
A small client for arm programs, in the style of nav2_simple_commander's BasicNavigator.

::

    import rclpy
    from spa_gripper.client import GripperClient

    rclpy.init()
    gripper = GripperClient()
    if gripper.wait_until_ready(timeout=30.0):
        result = gripper.grasp(force=2.0)      # N per finger
        if result.succeeded and result.stalled:
            ...                                 # holding an object: lift it
        gripper.release()
    gripper.destroy_node()
    rclpy.shutdown()

Every call blocks until it has its answer or its timeout (it spins the client's own
node meanwhile) and returns a typed result; none raises for a refusal.  Motions go
through the ``gripper_cmd`` action (control_msgs/action/GripperCommand), ``stop``
through the ``stop`` service, readiness through the public ``state`` topic: only
what an arm program sees.  ``state`` is published with DDS liveliness (lease
1 s): when the coordinator dies or freezes, :attr:`GripperClient.state` reads
:data:`UNREACHABLE` within that lease instead of its last word.  A rejected goal's
reason comes from the coordinator's ``refusals`` topic.  Spinning the client's node on
another executor (``rclpy.spin_until_future_complete(client, future)``) is allowed: the
client takes its node back into its own executor at its next call.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import enum
import math
import time
from typing import Callable, Deque, List, Optional, Tuple

from action_msgs.msg import GoalStatus
from control_msgs.action import GripperCommand
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.event_handler import QoSLivelinessChangedInfo, SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, LivelinessPolicy, qos_profile_sensor_data, QoSProfile,
                       ReliabilityPolicy)
from sensor_msgs.msg import JointState
from spa_gripper.core.grasp.coordinator import DEFAULT_CLOSE_ANGLE as CORE_CLOSE_ANGLE
from spa_gripper.nodes.messages import goal_summary, GoalAction
from std_msgs.msg import String
from std_srvs.srv import Trigger

DEFAULT_CLOSE_ANGLE = CORE_CLOSE_ANGLE
"""rad: where :meth:`GripperClient.grasp` closes to when it meets nothing: the coordinator's
default ``close_angle`` (a gripper configured otherwise is asked with ``position``)."""

UNREACHABLE = 'UNREACHABLE'
"""What :attr:`GripperClient.state` reads while the coordinator's liveliness is lost."""

STATE_LIVELINESS_LEASE = 1.0
"""s: the liveliness lease the coordinator offers on ``state`` (nodes/common.py)."""


class ResultStatus(enum.StrEnum):
    """How one call of :class:`GripperClient` ended (compares equal to its text)."""

    SUCCEEDED = 'succeeded'
    ABORTED = 'aborted'
    CANCELED = 'canceled'
    REJECTED = 'rejected'
    """Refused: not ready, or an invalid goal (the message says why)."""
    TIMEOUT = 'timeout'
    """No answer in time (a goal is then canceled)."""
    UNKNOWN = 'unknown'
    """The action ended with a status other than the three above (the message names it)."""


_STATUS = {GoalStatus.STATUS_SUCCEEDED: ResultStatus.SUCCEEDED,
           GoalStatus.STATUS_ABORTED: ResultStatus.ABORTED,
           GoalStatus.STATUS_CANCELED: ResultStatus.CANCELED}


@dataclass(frozen=True)
class GripperResult:
    """
    What one call achieved.

    Attributes
    ----------
    status : ResultStatus
        ``succeeded``, ``aborted``, ``canceled``, ``rejected`` (refused: not ready or
        an invalid goal) or ``timeout`` (no answer in time; the goal is canceled).
    position : float
        Mean finger angle at the end, rad (nan when there was no result).
    effort : float
        Mean estimated contact force per finger at the end, N.
    stalled : bool
        Stopped by an object (a grasp).
    reached_goal : bool
        Both fingers within the goal tolerance of the goal.
    state : str
        The gripper's public state when the call returned.
    message : str
        Why, in words.

    """

    status: ResultStatus
    position: float = math.nan
    effort: float = 0.0
    stalled: bool = False
    reached_goal: bool = False
    state: str = ''
    message: str = ''

    @property
    def succeeded(self) -> bool:
        """Whether the goal succeeded."""
        return self.status is ResultStatus.SUCCEEDED


class GripperClient(Node):
    """
    The gripper as an arm program drives it.

    Parameters
    ----------
    namespace : str
        The gripper's namespace.
    node_name : str
        Name of the client's node.
    context : rclpy.context.Context, optional
        The rclpy context (default: the global one, after ``rclpy.init()``).

    """

    def __init__(self, namespace: str = '/spa_gripper', node_name: str = 'gripper_client',
                 context: Optional[Context] = None) -> None:
        super().__init__(node_name, context=context)
        # Its own executor: the client spins only itself, whatever else the program spins.
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self)
        ns = namespace.rstrip('/')
        self._states: List[str] = []
        self._alive = True   # until DDS says the state's writer lost its liveliness
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             liveliness=LivelinessPolicy.AUTOMATIC,
                             liveliness_lease_duration=Duration(seconds=STATE_LIVELINESS_LEASE))
        self.create_subscription(
            String, f'{ns}/state', lambda m: self._states.append(m.data), latched,
            event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_liveliness))
        # The coordinator's refusals, each with its reason (the action's reply has no text).
        self._refusals: Deque[Tuple[float, str]] = deque(maxlen=50)
        recent = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(
            String, f'{ns}/refusals',
            lambda m: self._refusals.append((time.monotonic(), m.data)), recent)
        self._angles: Optional[List[float]] = None   # the fingers' latest angles, rad
        self.create_subscription(JointState, f'{ns}/joint_states', self._on_joints,
                                 qos_profile_sensor_data)
        self._action = ActionClient(self, GripperCommand, f'{ns}/gripper_cmd')
        self._stop = self.create_client(Trigger, f'{ns}/stop')
        self._calibrate = self.create_client(Trigger, f'{ns}/calibrate')
        self.feedback: Optional[GripperCommand.Feedback] = None
        """The latest feedback of the running goal."""

    # -- state ---------------------------------------------------------------------------
    def _reclaim(self) -> None:
        # A caller that spun this node on an executor of its own (rclpy.spin_until_future_
        # complete(client, ...)) took it from the client's: take it back before spinning.
        if self.executor is not self._executor:
            self._executor.add_node(self)

    def _on_joints(self, msg: JointState) -> None:
        self._angles = [p for n, p in zip(msg.name, msg.position) if n.endswith('finger_joint')]

    @property
    def position(self) -> float:
        """Return the fingers' mean angle on the latest joint_states, rad (nan before one)."""
        self._take_queued()
        return math.fsum(self._angles) / len(self._angles) if self._angles else math.nan

    def _on_liveliness(self, info: QoSLivelinessChangedInfo) -> None:
        self._alive = info.alive_count > 0

    def _latest(self) -> str:
        if not self._alive:
            return UNREACHABLE
        return self._states[-1] if self._states else ''

    @property
    def state(self) -> str:
        """
        Return the gripper's latest public state.

        Empty before the first message; :data:`UNREACHABLE` while the coordinator's
        liveliness is lost (killed, frozen or cut off for longer than the lease).
        """
        self._take_queued()
        return self._latest()

    def _take_queued(self) -> None:
        # Take what has queued up since the last call (the client spins only in its calls;
        # the action client's status and feedback messages queue up beside the state).
        self._reclaim()
        for _ in range(50):
            self._executor.spin_once(timeout_sec=0.0)

    def _spin_for(self, seconds: float, until: Optional[Callable[[], bool]] = None) -> bool:
        self._reclaim()
        deadline = time.monotonic() + seconds
        while True:
            if until is not None and until():
                return True
            left = deadline - time.monotonic()
            if left <= 0.0:
                self._executor.spin_once(timeout_sec=0.0)
                return until() if until is not None else True
            self._executor.spin_once(timeout_sec=min(left, 0.05))

    def wait_until_ready(self, timeout: float = 30.0) -> bool:
        """
        Wait until the gripper reports IDLE and its action server is there.

        Returns
        -------
        bool
            Whether it became ready within ``timeout`` (s).

        """
        deadline = time.monotonic() + timeout
        ready = self._spin_for(timeout, lambda: self._latest() == 'IDLE')
        left = max(0.0, deadline - time.monotonic())
        return ready and self._action.wait_for_server(timeout_sec=left)

    # -- motions -------------------------------------------------------------------------
    def move_to(self, angle: float, timeout: float = 20.0) -> GripperResult:
        """Move both fingers in sync to ``angle`` (rad); a closing move grasps what it meets."""
        return self._goal(angle, 0.0, timeout)

    def grasp(self, force: Optional[float] = None, position: float = DEFAULT_CLOSE_ANGLE,
              timeout: float = 20.0) -> GripperResult:
        """
        Close in sync until contact and hold with ``force`` N per finger.

        ``force`` None uses the gripper's ``grasp_force``.  Success with ``stalled`` means
        an object is held; success with ``reached_goal`` means the fingers closed to
        ``position`` (rad) without meeting anything.
        """
        return self._goal(position, 0.0 if force is None else force, timeout)

    def release(self, timeout: float = 20.0) -> GripperResult:
        """Open both fingers."""
        return self._goal(0.0, 0.0, timeout)

    def stop(self, timeout: float = 5.0) -> GripperResult:
        """
        Stop the pumps now (the syringes hold their air).

        The result's ``position`` is the fingers' mean angle on the latest joint_states
        when the stop answered; a moving finger then settles on the held air's angle.
        """
        return self._trigger(self._stop, 'stop', timeout)

    def calibrate(self, timeout: float = 25.0) -> GripperResult:
        """
        Measure each finger's static gain on a free move (nothing between the fingers).

        Succeeds once both gains are measured and the fingers are open again; aborted,
        with the reason in ``message``, when the gripper refused the measurement (a
        finger held back, gains that disagree) and kept the gains it had.
        """
        return self._trigger(self._calibrate, 'calibrate', timeout)

    def _trigger(self, client, name: str, timeout: float) -> GripperResult:
        """Call the std_srvs/Trigger service ``name`` and return its reply as a result."""
        deadline = time.monotonic() + timeout
        if not client.wait_for_service(timeout_sec=timeout):
            return GripperResult(ResultStatus.TIMEOUT, state=self.state,
                                 message=f'no {name} service')
        future = client.call_async(Trigger.Request())
        if not self._spin_for(max(0.0, deadline - time.monotonic()), future.done):
            return GripperResult(ResultStatus.TIMEOUT, state=self.state,
                                 message=f'{name} did not answer')
        reply = future.result()
        self._spin_for(0.05)  # the joint_states of the answer
        status = ResultStatus.SUCCEEDED if reply.success else ResultStatus.ABORTED
        return GripperResult(status, self.position, state=self.state, message=reply.message)

    def _goal(self, position: float, max_effort: float, timeout: float) -> GripperResult:
        deadline = time.monotonic() + timeout
        if not self._action.wait_for_server(timeout_sec=timeout):
            return GripperResult(ResultStatus.TIMEOUT, state=self.state,
                                 message='no gripper_cmd server')
        goal = GripperCommand.Goal()
        goal.command.position = float(position)
        goal.command.max_effort = float(max_effort)
        self.feedback = None
        sent_at = time.monotonic()
        sent = self._action.send_goal_async(
            goal, feedback_callback=lambda m: setattr(self, 'feedback', m.feedback))
        if not self._spin_for(max(0.0, deadline - time.monotonic()), sent.done):
            return GripperResult(ResultStatus.TIMEOUT, state=self.state,
                                 message='goal not answered')
        handle = sent.result()
        if not handle.accepted:
            why = self._refusal_of(goal_summary(goal, GoalAction.GRIPPER), sent_at)
            return GripperResult(ResultStatus.REJECTED, state=self.state,
                                 message=f'rejected: {why}')
        result = handle.get_result_async()
        if not self._spin_for(max(0.0, deadline - time.monotonic()), result.done):
            cancel = handle.cancel_goal_async()
            self._spin_for(2.0, cancel.done)
            return GripperResult(ResultStatus.TIMEOUT, state=self.state,
                                 message=f'no result within {timeout:g} s: canceled')
        answer = result.result()
        r = answer.result
        status = _STATUS.get(answer.status, ResultStatus.UNKNOWN)
        said = status.value if status is not ResultStatus.UNKNOWN else \
            f'status {answer.status}'
        self._spin_for(0.05)  # let the state that came with the result arrive
        return GripperResult(status, r.position, r.effort, r.stalled, r.reached_goal,
                             self.state, f'{said}: stalled={r.stalled}, '
                             f'reached_goal={r.reached_goal}')

    def _refusal_of(self, goal: str, since: float, wait: float = 0.5) -> str:
        """Return the coordinator's reason for refusing ``goal`` (published beside its reply)."""
        prefix = f'{goal} refused: '

        def found() -> Optional[str]:
            for t, text in reversed(self._refusals):
                if t >= since and text.startswith(prefix):
                    return text[len(prefix):]
            return None
        self._spin_for(wait, lambda: found() is not None)
        return found() or f'no reason received (state {self.state or "unknown"})'

    def destroy_node(self) -> None:
        """Destroy the node and its executor."""
        self._executor.remove_node(self)
        self._executor.shutdown(timeout_sec=1.0)
        super().destroy_node()
