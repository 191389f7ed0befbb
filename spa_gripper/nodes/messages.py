# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The message layer: conversions between core values and ROS messages, written once.

Every node converts through here, and nothing in the core imports it:

* pressures: ``sensor_msgs/FluidPressure`` carries absolute Pa, the core works in
  gauge Pa (:func:`pressure_message`, :func:`gauge_pressure`);
* angles: one ``sensor_msgs/JointState`` with a ``<finger>_finger_joint`` per finger
  (:func:`joint_name`, :func:`joint_state_message`, :func:`joint_angles`);
* pump commands: ``sensor_msgs/JointState`` with one joint ``<finger>_pump_motor``,
  velocity[0] the motor speed (rad/s), header.stamp the stamp of the measurement the
  command answers (:func:`pump_command_message`, :func:`pump_command_from_message`);
* references: ``trajectory_msgs/JointTrajectoryPoint`` with positions[0] rad,
  velocities[0] rad/s, accelerations[0] rad/s^2, or, for a pressure hold (force
  control), no position and effort[0] = the gauge pressure to hold, Pa
  (:func:`reference_message`, :func:`reference_from_message`);
* states: ``std_msgs/String`` with the enum's value (:func:`state_message`,
  :func:`state_from_message`);
* diagnostics: :func:`status`.
"""

from __future__ import annotations

import enum
import math
from typing import Any, Dict, Iterable, Mapping, Optional, Sequence, Tuple, Type, TypeVar

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.core.control.trajectory import FingerReference, ReferencePoint
from spa_gripper.core.errors import InvalidReferenceError
from spa_gripper.core.grasp.states import parse_state
from spa_gripper.core.model.units import absolute_from_gauge, gauge_from_absolute
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectoryPoint

E = TypeVar('E', bound=enum.Enum)


def joint_name(finger: str, prefix: str = '') -> str:
    """Return the JointState name of ``finger``'s bending joint (the description's)."""
    return f'{prefix}{finger}_finger_joint'


def pump_joint_name(finger: str) -> str:
    """Return the JointState name of ``finger``'s pump motor (pump commands)."""
    return f'{finger}_pump_motor'


def pump_command_message(finger: str, speed: float, stamp: Optional[TimeMsg]) -> JointState:
    """
    Return ``finger``'s pump command: motor speed ``speed`` (rad/s) answering ``stamp``.

    ``stamp`` is the header stamp of the measurement the command was computed from (None
    for a zero command that answers none: stopping is always applied).
    """
    msg = JointState(name=[pump_joint_name(finger)], velocity=[float(speed)])
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def pump_command_from_message(msg: JointState, finger: str) -> Tuple[float, Optional[int]]:
    """
    Return (speed rad/s, stamp ns or None when unstamped) of a pump command for ``finger``.

    Raises
    ------
    ValueError
        Unless the message names ``finger``'s pump motor once with one finite velocity.

    """
    expected = pump_joint_name(finger)
    if list(msg.name) != [expected] or len(msg.velocity) != 1:
        raise ValueError(f'a pump command names [{expected!r}] with one velocity, got names '
                         f'{list(msg.name)} and {len(msg.velocity)} velocities')
    speed = float(msg.velocity[0])
    if not math.isfinite(speed):
        raise ValueError(f'pump command must be finite, got {speed}')
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return speed, (stamp if stamp > 0 else None)


def stamp_seconds(msg: Any) -> Optional[float]:
    """
    Return when a stamped message's sample was taken, s on its source's clock (None: unstamped).

    sim_plant stamps its plant time, the driver the device's clock aligned to ours.
    """
    stamp = msg.header.stamp
    return stamp.sec + stamp.nanosec * 1e-9 if (stamp.sec or stamp.nanosec) else None


def frame_id(finger: str, prefix: str = '') -> str:
    """Return the frame of ``finger``'s sensors."""
    return f'{prefix}{finger}_finger_link'


def pressure_message(finger: str, gauge: float, atmospheric: float,
                     stamp: Optional[TimeMsg] = None, variance: float = 0.0,
                     prefix: str = '') -> FluidPressure:
    """Return a FluidPressure (absolute Pa) for a gauge pressure ``gauge`` (Pa)."""
    msg = FluidPressure(fluid_pressure=absolute_from_gauge(gauge, atmospheric),
                        variance=float(variance))
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id(finger, prefix)
    return msg


def gauge_pressure(msg: FluidPressure, atmospheric: float) -> float:
    """
    Return the gauge pressure (Pa) of a FluidPressure (absolute Pa).

    Raises
    ------
    ValueError
        For a non-finite reading.

    """
    value = gauge_from_absolute(msg.fluid_pressure, atmospheric)
    if not math.isfinite(value):
        raise ValueError(f'non-finite pressure {msg.fluid_pressure}')
    return value


def joint_state_message(fingers: Sequence[str], angles: Sequence[float],
                        stamp: Optional[TimeMsg] = None, prefix: str = '') -> JointState:
    """Return the JointState of the fingers' bending angles (rad)."""
    msg = JointState()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.name = [joint_name(f, prefix) for f in fingers]
    msg.position = [float(a) for a in angles]
    return msg


def joint_angles(msg: JointState, fingers: Iterable[str],
                 prefix: str = '') -> Dict[str, float]:
    """
    Return the angle (rad) of each of ``fingers`` that ``msg`` carries.

    Fingers absent from the message are left out; a present but non-finite
    angle is returned as it is, for the caller to reject (and count).
    """
    names = list(msg.name)
    out: Dict[str, float] = {}
    for f in fingers:
        try:
            out[f] = float(msg.position[names.index(joint_name(f, prefix))])
        except (ValueError, IndexError):
            continue
    return out


def reference_message(ref: FingerReference) -> JointTrajectoryPoint:
    """Encode a finger reference: a position point, or a pressure hold in effort[0]."""
    msg = JointTrajectoryPoint()
    if ref.pressure is not None:
        msg.effort = [float(ref.pressure)]
    else:
        p = ref.point
        msg.positions = [float(p.position)]
        msg.velocities = [float(p.velocity)]
        msg.accelerations = [float(p.acceleration)]
    return msg


def reference_from_message(msg: JointTrajectoryPoint) -> FingerReference:
    """
    Decode a finger reference (velocity and acceleration default to 0).

    Raises
    ------
    InvalidReferenceError
        For a message that is neither one position nor a lone effort.

    """
    if not len(msg.positions) and len(msg.effort) == 1:
        return FingerReference(pressure=float(msg.effort[0]))
    if len(msg.positions) != 1:
        raise InvalidReferenceError(
            f'expected exactly one position (or none and one effort = hold pressure), got '
            f'{len(msg.positions)} positions and {len(msg.effort)} efforts')
    velocity = float(msg.velocities[0]) if len(msg.velocities) else 0.0
    acceleration = float(msg.accelerations[0]) if len(msg.accelerations) else 0.0
    return FingerReference(point=ReferencePoint(float(msg.positions[0]), velocity,
                                                acceleration))


class GoalAction(enum.StrEnum):
    """The coordinator's two action servers, by the name they are served under."""

    GRIPPER = 'gripper_cmd'
    """control_msgs/action/GripperCommand."""
    PARALLEL = 'parallel_gripper_cmd'
    """control_msgs/action/ParallelGripperCommand."""


def goal_summary(goal: Any, action: GoalAction) -> str:
    """
    Name a GripperCommand or ParallelGripperCommand goal (``action``) by its content.

    What the coordinator prefixes to a goal's refusal on ``refusals`` and what a client
    matches it by (an action's goal callback does not see the goal id); floats as ``repr``.
    """
    command = goal.command
    if action is GoalAction.GRIPPER:
        return (f'gripper_cmd goal position={float(command.position)!r} '
                f'max_effort={float(command.max_effort)!r}')
    positions = ', '.join(repr(float(v)) for v in command.position)
    efforts = ', '.join(repr(float(v)) for v in command.effort)
    return (f'parallel_gripper_cmd goal name=[{", ".join(command.name)}] '
            f'position=[{positions}] effort=[{efforts}]')


def state_message(state: enum.Enum) -> String:
    """Return a state as a String (its value)."""
    return String(data=str(state.value))


def state_from_message(enum_type: Type[E], msg: String) -> E:
    """
    Parse a state String.

    Raises
    ------
    ValueError
        For a text that is not one of the enum's values.

    """
    return parse_state(enum_type, msg.data)


def spread(values: Sequence[float]) -> Tuple[float, float, float]:
    """Return the p50, p99 and max of ``values`` for a diagnostic report (-1 each when empty)."""
    if not len(values):
        return (-1.0, -1.0, -1.0)
    return tuple(float(v) for v in np.percentile(values, [50, 99, 100]))


def stamp_hardware_id(array: DiagnosticArray, namespace: str) -> DiagnosticArray:
    """Give every status of ``array`` the gripper's namespace as its hardware_id, in place."""
    for entry in array.status:
        entry.hardware_id = namespace   # two grippers on one /diagnostics stay apart
    return array


def status(name: str, level: Any, message: str, values: Mapping[str, Any],
           hardware_id: str = '') -> DiagnosticStatus:
    """
    Build one DiagnosticStatus with string key/values.

    Floats go to 6 significant digits, except the instants (keys ending in ``_time``: the
    machine's monotonic clock, hours of it): to 0.1 ms, so two of them can be subtracted.
    """
    if isinstance(level, int):
        level = bytes([level])
    msg = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    msg.values = [KeyValue(key=k, value=_diagnostic_text(k, v)) for k, v in values.items()]
    return msg


def _diagnostic_text(key: str, value: Any) -> str:
    if not isinstance(value, float):
        return str(value)
    return f'{value:.4f}' if key.endswith('_time') else f'{value:.6g}'
