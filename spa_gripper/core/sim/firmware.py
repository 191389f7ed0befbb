# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The Arduino's side of the protocol, backed by the simulated plant (ROS-free).

:class:`DeviceModel` is what the firmware does (docs/protocol.md, version 2): stream
SENSOR frames from the plant's raw ADC readings, answer every HELLO with VERSION and
STATUS, send STATUS once a second and ERROR frames when something goes wrong (at most
one per code per 100 ms), take PUMP frames, and stop the pumps when no valid PUMP or
HEARTBEAT frame came for ``watchdog`` seconds.  The ``device_emulator`` tool puts it on a
pseudo-terminal.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Dict, List, Optional

from spa_gripper.core.hardware.calibration import PressureCalibration
from spa_gripper.core.hardware.protocol import (
    check_payload_length, decode_pump, DeviceError, DeviceStatus, DeviceVersion, encode_error,
    encode_frame, encode_sensor, encode_status, encode_version, ErrorCode, FrameDecoder,
    FrameType, ProtocolError, SensorSample, StatusFlag, VERSION)
from spa_gripper.core.sim.plant import GripperPlant


FIRMWARE_VERSION = (2, 0, 0)


STATUS_PERIOD = 1.0
"""s between STATUS frames."""


ERROR_HOLDOFF = 0.1
"""s: at most one ERROR frame of each code this often."""


@dataclass
class DeviceCounters:
    """What the device received and did."""

    pump_frames: int = 0
    heartbeats: int = 0
    bad_payloads: int = 0
    unknown_types: int = 0
    watchdog_trips: int = 0
    sensor_frames: int = 0
    status_frames: int = 0
    error_frames: int = 0


class DeviceModel:
    """
    Firmware behaviour over a :class:`GripperPlant`.

    Parameters
    ----------
    plant : GripperPlant
        The simulated fingers (their names give the finger order on the wire).
    watchdog : float
        Pumps stop when no valid PUMP or HEARTBEAT frame came for this long, s.
    ignore_watchdog : bool
        Fault switch: a broken firmware that keeps the last speeds forever.
    status_period : float
        s between STATUS frames (inf: only in reply to HELLO).

    """

    def __init__(self, plant: GripperPlant, watchdog: float = 0.2,
                 ignore_watchdog: bool = False, status_period: float = STATUS_PERIOD) -> None:
        self.status_period = status_period
        self.plant = plant
        self.watchdog = watchdog
        self.ignore_watchdog = ignore_watchdog
        self.decoder = FrameDecoder()
        self.counters = DeviceCounters()
        self.speeds = [0.0] * len(plant.names)
        self.last_valid = -math.inf
        self.tripped = False
        self.sequence = 0
        self.status_flags = 0
        self.pressure_sensor = PressureCalibration()
        # Fault switches: a finger index -> the raw pressure reading it is stuck at.
        self.stuck_pressure: Dict[int, int] = {}
        self.deaf_hellos = 0                     # HELLOs to ignore (a bootloader's)
        self.claimed_version: Optional[tuple] = None   # (protocol, fingers) to claim
        self._last_status = -math.inf
        self._last_error: Dict[int, float] = {}
        self._interlock_trips = 0
        self._interlocking = [False] * len(plant.names)
        # The plant's own command watchdog would hide a broken device watchdog.
        self.plant.command_timeout = math.inf
        self.last_pump_time: Optional[float] = None
        # The device clock: host time since its last reset, times a rate (a resonator or
        # crystal off by some parts per million, or more).
        self.clock_origin = 0.0
        self.clock_rate = 1.0

    def reset(self, now: float) -> None:
        """Restart the device as a brown-out or a watchdog reset does: sequence 1, clock 0."""
        self.decoder = FrameDecoder()
        self.counters = DeviceCounters()
        self.speeds = [0.0] * len(self.plant.names)
        self.last_valid = -math.inf
        self.tripped = False
        self.sequence = 0
        self.status_flags = 0
        self._last_status = -math.inf
        self._last_error = {}
        self._interlock_trips = 0
        self._interlocking = [False] * len(self.plant.names)
        self.last_pump_time = None
        self.clock_origin = now

    def device_time_us(self, now: float) -> int:
        """Return the device clock at host time ``now``: u32 microseconds since reset."""
        return int((now - self.clock_origin) * self.clock_rate * 1e6) & 0xFFFFFFFF

    @property
    def fingers(self) -> int:
        """Return the number of fingers on the wire."""
        return len(self.plant.names)

    def _frame(self, frame_type: int, payload: bytes = b'') -> bytes:
        self.sequence = (self.sequence + 1) & 0xFFFF
        return encode_frame(frame_type, self.sequence, payload)

    def status(self) -> DeviceStatus:
        """Return the flags and counters a STATUS frame carries now."""
        stats = self.decoder.stats
        return DeviceStatus(self._flags(), self.counters.watchdog_trips, stats.crc_errors,
                            stats.oversize_errors, stats.version_errors,
                            self.counters.bad_payloads, self.counters.unknown_types, 0,
                            self._interlock_trips)

    def _error(self, code: ErrorCode, detail: int, now: float) -> List[bytes]:
        if now - self._last_error.get(code, -math.inf) < ERROR_HOLDOFF:
            return []
        self._last_error[code] = now
        self.counters.error_frames += 1
        return [self._frame(FrameType.ERROR, encode_error(DeviceError(int(code), detail)))]

    def receive(self, data: bytes, now: float) -> List[bytes]:
        """
        Take bytes from the host; return the frames to send back.

        Parameters
        ----------
        data : bytes
            Whatever arrived on the line.
        now : float
            Device time, s.

        """
        replies: List[bytes] = []
        for frame in self.decoder.feed(data):
            try:
                check_payload_length(frame.frame_type, frame.payload, self.fingers)
            except ProtocolError:
                known = frame.frame_type in (FrameType.HELLO, FrameType.PUMP,
                                             FrameType.HEARTBEAT)
                if known:
                    self.counters.bad_payloads += 1
                    self.status_flags |= StatusFlag.COMMAND_REJECTED
                else:
                    self.counters.unknown_types += 1
                replies += self._error(ErrorCode.BAD_PAYLOAD if known else
                                       ErrorCode.UNKNOWN_TYPE, frame.frame_type, now)
                continue
            if frame.frame_type == FrameType.HELLO:
                if self.deaf_hellos > 0:
                    self.deaf_hellos -= 1
                    continue
                protocol, fingers = self.claimed_version or (VERSION, self.fingers)
                version = DeviceVersion(protocol, FIRMWARE_VERSION, fingers, int(round(
                    1.0 / self.plant.sensors.model.sample_period)))
                replies.append(self._frame(FrameType.VERSION, encode_version(version)))
                replies.append(self._status_frame(now))
            elif frame.frame_type == FrameType.PUMP:
                self.speeds = list(decode_pump(frame.payload))
                self.counters.pump_frames += 1
                self.last_valid = now
                self.last_pump_time = now
                self.tripped = False
            elif frame.frame_type == FrameType.HEARTBEAT:
                self.counters.heartbeats += 1
                self.last_valid = now
            else:
                self.counters.unknown_types += 1
                replies += self._error(ErrorCode.UNKNOWN_TYPE, frame.frame_type, now)
        return replies

    def applied_speeds(self, now: float) -> List[float]:
        """Return the motor speeds in force at ``now`` (zero after a watchdog trip), rad/s."""
        if not self.ignore_watchdog and now - self.last_valid > self.watchdog:
            if not self.tripped and any(s != 0.0 for s in self.speeds):
                self.counters.watchdog_trips += 1
            self.tripped = True
            self.speeds = [0.0] * len(self.speeds)
        return list(self.speeds)

    def _flags(self) -> int:
        flags = (StatusFlag.WATCHDOG if self.tripped else 0) | self.status_flags
        for finger in self.plant.fingers:
            if finger.state.plunger >= finger.pump.stroke or finger.state.plunger <= 0.0 and \
                    finger.state.motor_speed < 0.0:
                flags |= StatusFlag.STROKE_END
        if any(self._interlocking):
            flags |= StatusFlag.INTERLOCK
        return int(flags)

    def _status_frame(self, now: float) -> bytes:
        self._last_status = now
        self.counters.status_frames += 1
        return self._frame(FrameType.STATUS, encode_status(self.status()))

    def sample(self, now: float, dt: float) -> List[bytes]:
        """
        Advance the plant ``dt`` seconds under the applied speeds; return the frames to send.

        Always a SENSOR frame; before it an ERROR for what went wrong meanwhile, after it a
        STATUS frame once a second.
        """
        trips = self.counters.watchdog_trips
        out: List[bytes] = []
        for name, speed in zip(self.plant.names, self.applied_speeds(now)):
            self.plant.set_command(name, speed)
        if self.counters.watchdog_trips > trips:   # a trip that stopped a running pump
            out += self._error(ErrorCode.WATCHDOG, 0, now)
        trips_before = [f.interlock_trips for f in self.plant.fingers]
        self.plant.advance(dt)
        meas = self.plant.measure()
        pressure_raw = [self.stuck_pressure.get(i, m.pressure_raw) for i, m in enumerate(meas)]
        for i, finger in enumerate(self.plant.fingers):
            interlocking = finger.interlock_trips > trips_before[i]
            if interlocking and not self._interlocking[i]:
                self._interlock_trips += 1
                out += self._error(ErrorCode.INTERLOCK, i, now)
            self._interlocking[i] = interlocking
            if self.pressure_sensor.fault(pressure_raw[i]):
                self.status_flags |= StatusFlag.PRESSURE_RANGE
                out += self._error(ErrorCode.PRESSURE_SENSOR, i, now)
        flags = self._flags()
        self.status_flags = 0
        sample = SensorSample(self.device_time_us(now), flags,
                              tuple(m.flex_raw for m in meas), tuple(pressure_raw))
        self.counters.sensor_frames += 1
        out.append(self._frame(FrameType.SENSOR, encode_sensor(sample)))
        if now - self._last_status >= self.status_period:
            out.append(self._status_frame(now))
        return out
