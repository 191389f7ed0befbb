# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Step experiments in rosbag2 bags (sqlite3 or mcap), read and written with ``rosbags``.

No ROS installation is needed: ``rosbags`` carries the Jazzy message definitions.
The topics are the public contract: ``joint_states`` (sensor_msgs/JointState),
``<finger>/pressure`` (sensor_msgs/FluidPressure, *absolute* Pa) and
``<finger>/pump_command`` (sensor_msgs/JointState velocity, rad/s; std_msgs/Float64 in older
bags), under any namespace.
Angle and pressure are aligned on the header stamps; the pump command, which has
stamp names the sample it answers, not when it acted, is taken at its log time and held
until the next one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from spa_gripper.core.errors import IdentificationError
from spa_gripper.core.identification.records import StepExperiment
from spa_gripper.core.model.units import gauge_from_absolute, STANDARD_ATMOSPHERE

# FluidPressure carries absolute pressure (Pa); the experiments hold gauge pressure.


def _typestore():
    from rosbags.typesys import get_typestore, Stores
    return get_typestore(Stores.ROS2_JAZZY)


def align_streams(name: str, joints: Sequence[Tuple[float, float]],
                  pressures: Sequence[Tuple[float, float]],
                  commands: Sequence[Tuple[float, float]],
                  atmospheric_pressure: float = STANDARD_ATMOSPHERE) -> StepExperiment:
    """
    Build a step experiment from time-stamped streams (the record tool and bags share this).

    Parameters
    ----------
    name : str
        Experiment label.
    joints : sequence of (float, float)
        (stamp s, angle rad) of the finger's joint; these stamps are the time base.
    pressures : sequence of (float, float)
        (stamp s, absolute pressure Pa), interpolated at the joint stamps.
    commands : sequence of (float, float)
        (time s, motor speed rad/s), held (zero before the first).
    atmospheric_pressure : float
        Subtracted to give gauge pressure, Pa.

    Returns
    -------
    StepExperiment
        Time from the first joint sample, input kind ``motor_speed``.

    Raises
    ------
    IdentificationError
        If a stream is empty or the streams do not overlap.

    """
    if not joints or not pressures:
        raise IdentificationError(f'{name}: no joint_states or no pressure samples')
    j = np.array(sorted(joints), dtype=float)
    p = np.array(sorted(pressures), dtype=float)
    # Keep the joint samples the pressure stream covers (no extrapolation).
    keep = (j[:, 0] >= p[0, 0]) & (j[:, 0] <= p[-1, 0])
    j = j[keep]
    _, unique = np.unique(j[:, 0], return_index=True)
    j = j[unique]
    if j.shape[0] == 0:
        raise IdentificationError(f'{name}: joint_states and pressure do not overlap in time')
    pressure = gauge_from_absolute(np.interp(j[:, 0], p[:, 0], p[:, 1]), atmospheric_pressure)
    if commands:
        c = np.array(sorted(commands), dtype=float)
        idx = np.searchsorted(c[:, 0], j[:, 0], side='right') - 1
        command = np.where(idx >= 0, c[np.clip(idx, 0, None), 1], 0.0)
    else:
        command = np.zeros(j.shape[0])
    return StepExperiment(name, j[:, 0] - j[0, 0], command, j[:, 1], pressure, 'motor_speed')


def _topic_for(topics: Sequence[str], suffix: str) -> Optional[str]:
    """Return the topic named ``suffix`` under any namespace (``/ns/left/pressure``)."""
    matches = [t for t in topics if t == '/' + suffix or t.endswith('/' + suffix)]
    return matches[0] if matches else None


def load_bag(path: Union[str, Path], finger: str = 'left', name: Optional[str] = None,
             atmospheric_pressure: float = STANDARD_ATMOSPHERE) -> StepExperiment:
    """
    Read one finger's step experiment from a rosbag2 directory (sqlite3 or mcap).

    Raises
    ------
    IdentificationError
        If the bag cannot be read or lacks the finger's topics.

    """
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise IdentificationError(f'{path}: no such bag')
    joint = f'{finger}_finger_joint'
    joints: List[Tuple[float, float]] = []
    pressures: List[Tuple[float, float]] = []
    commands: List[Tuple[float, float]] = []
    try:
        with AnyReader([path], default_typestore=_typestore()) as reader:
            topics = [c.topic for c in reader.connections]
            wanted = {'joint_states': _topic_for(topics, 'joint_states'),
                      'pressure': _topic_for(topics, f'{finger}/pressure'),
                      'command': _topic_for(topics, f'{finger}/pump_command')}
            missing = [k for k in ('joint_states', 'pressure') if wanted[k] is None]
            if missing:
                raise IdentificationError(f'{path}: no {missing} topic for finger {finger!r}; '
                                          f'topics: {topics}')
            connections = [c for c in reader.connections if c.topic in wanted.values()]
            for conn, stamp_ns, raw in reader.messages(connections=connections):
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == wanted['joint_states']:
                    if joint in msg.name:
                        joints.append((_stamp(msg.header.stamp), float(
                            msg.position[list(msg.name).index(joint)])))
                elif conn.topic == wanted['pressure']:
                    pressures.append((_stamp(msg.header.stamp), float(msg.fluid_pressure)))
                elif hasattr(msg, 'velocity'):   # sensor_msgs/JointState, velocity rad/s
                    commands.append((stamp_ns * 1e-9, float(msg.velocity[0])))
                else:                            # std_msgs/Float64 (bags before the stamps)
                    commands.append((stamp_ns * 1e-9, float(msg.data)))
    except IdentificationError:
        raise
    except Exception as err:  # noqa: B902 - rosbags raises many reader-specific types
        raise IdentificationError(f'{path}: cannot read the bag: {err}') from err
    return align_streams(name or path.name, joints, pressures, commands, atmospheric_pressure)


def _stamp(stamp) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def write_bag(path: Union[str, Path], finger: str, joints: Sequence[Tuple[float, float]],
              pressures: Sequence[Tuple[float, float]],
              commands: Sequence[Tuple[float, float]], namespace: str = '/spa_gripper',
              storage: str = 'sqlite3') -> Path:
    """
    Write time-stamped streams as a rosbag2 bag with the public topics.

    Parameters
    ----------
    path : str or Path
        Bag directory to create (must not exist).
    finger : str
        Finger name (topics ``<namespace>/<finger>/...``).
    joints, pressures, commands : sequences of (float, float)
        (stamp s, angle rad), (stamp s, absolute pressure Pa), (time s, motor speed rad/s).
    namespace : str
        Topic namespace.
    storage : str
        ``sqlite3`` or ``mcap``.

    Returns
    -------
    Path
        The bag directory.

    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _typestore()
    types = store.types
    JointState = types['sensor_msgs/msg/JointState']
    FluidPressure = types['sensor_msgs/msg/FluidPressure']
    Header = types['std_msgs/msg/Header']
    Time = types['builtin_interfaces/msg/Time']
    plugin = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}[storage]
    path = Path(path)

    def header(t: float, frame: str):
        sec = int(np.floor(t))
        return Header(stamp=Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000),
                      frame_id=frame)

    events: List[Tuple[int, str, object]] = []
    for t, angle in joints:
        msg = JointState(header=header(t, ''), name=[f'{finger}_finger_joint'],
                         position=np.array([angle], dtype=np.float64),
                         velocity=np.array([], dtype=np.float64),
                         effort=np.array([], dtype=np.float64))
        events.append((int(round(t * 1e9)), 'joint_states', msg))
    for t, value in pressures:
        msg = FluidPressure(header=header(t, f'{finger}_finger_link'), fluid_pressure=value,
                            variance=0.0)
        events.append((int(round(t * 1e9)), f'{finger}/pressure', msg))
    for t, value in commands:
        msg = JointState(header=header(t, ''), name=[f'{finger}_pump_motor'],
                         position=np.array([], dtype=np.float64),
                         velocity=np.array([value], dtype=np.float64),
                         effort=np.array([], dtype=np.float64))
        events.append((int(round(t * 1e9)), f'{finger}/pump_command', msg))
    events.sort(key=lambda e: e[0])
    msgtypes = {'joint_states': JointState.__msgtype__,
                f'{finger}/pressure': FluidPressure.__msgtype__,
                f'{finger}/pump_command': JointState.__msgtype__}
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conns: Dict[str, object] = {
            topic: writer.add_connection(f'{namespace}/{topic}', msgtype, typestore=store)
            for topic, msgtype in msgtypes.items()}
        for stamp, topic, msg in events:
            writer.write(conns[topic], stamp, store.serialize_cdr(msg, msgtypes[topic]))
    return path
