# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The host's side of the serial link (ROS-free): frames in, readings out, pump frames back.

:class:`HostLink` owns the decoder, converts SENSOR frames with the per-finger
calibrations, tracks sequence gaps and link age, and builds PUMP frames in
which a finger whose command is older than ``command_timeout`` gets zero.
The ``sensor_driver`` node only moves bytes and messages around it.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import struct
from typing import List, Optional, Sequence, Tuple

from spa_gripper.core.hardware.calibration import FlexCalibration, PressureCalibration
from spa_gripper.core.hardware.protocol import (
    decode_sensor, DecoderStats, encode_frame, encode_pump, FrameDecoder, FrameType, ProtocolError)
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.parameters import field_specs, ParameterSpec


@dataclass(frozen=True)
class Reading:
    """One converted SENSOR frame."""

    device_time_us: int
    status: int
    angles: Tuple[float, ...]       # rad
    pressures: Tuple[float, ...]    # Pa gauge
    received: float                 # host time, s


@dataclass
class LinkCounters:
    """Everything the host counted, across reconnections."""

    frames: int = 0
    crc_errors: int = 0
    version_errors: int = 0
    oversize_errors: int = 0
    discarded_bytes: int = 0
    bad_payloads: int = 0
    lost_frames: int = 0
    duplicate_frames: int = 0
    sequence_resets: int = 0
    sensor_frames: int = 0
    pump_frames_sent: int = 0
    stale_command_zeroed: int = 0

    def add_decoder(self, stats: DecoderStats) -> None:
        """Fold a finished decoder's counters in."""
        self.frames += stats.frames
        self.crc_errors += stats.crc_errors
        self.version_errors += stats.version_errors
        self.oversize_errors += stats.oversize_errors
        self.discarded_bytes += stats.discarded_bytes


@dataclass(frozen=True)
class DeviceVersion:
    """What the device said in its VERSION frame."""

    protocol: int
    firmware: Tuple[int, int, int]
    fingers: int
    sample_rate: int

    def __str__(self) -> str:
        major, minor, patch = self.firmware
        return (f'protocol {self.protocol}, firmware {major}.{minor}.{patch}, '
                f'{self.fingers} fingers at {self.sample_rate} Hz')


class HostLink:
    """
    Host-side protocol state of one serial connection.

    Parameters
    ----------
    flex : sequence of FlexCalibration
        One per finger, in wire order.
    pressure : sequence of PressureCalibration
        One per finger, in wire order.
    max_speed : float
        Motor speed limit, rad/s; commands are clipped to it here, the lowest
        layer on the host.
    command_timeout : float
        A finger whose last command is older than this is sent zero, s.

    """

    def __init__(self, flex: Sequence[FlexCalibration], pressure: Sequence[PressureCalibration],
                 max_speed: float, command_timeout: float = 0.2) -> None:
        if len(flex) != len(pressure) or not flex:
            raise ValueError('one flex and one pressure calibration per finger')
        if not math.isfinite(max_speed) or max_speed <= 0.0:
            raise ValueError(f'max_speed must be positive, got {max_speed}')
        self.flex = tuple(flex)
        self.pressure = tuple(pressure)
        self.max_speed = max_speed
        self.command_timeout = command_timeout
        self.counters = LinkCounters()
        self.decoder = FrameDecoder()
        self.version: Optional[DeviceVersion] = None
        self.last_reading: Optional[Reading] = None
        self._last_sequence: Optional[int] = None
        self._sequence = 0
        self._commands = [0.0] * len(flex)
        self._command_times = [-math.inf] * len(flex)

    @property
    def fingers(self) -> int:
        """Return the number of fingers on the wire."""
        return len(self.flex)

    def restart(self) -> None:
        """Start a new connection: fresh decoder, counters kept."""
        self.counters.add_decoder(self.decoder.stats)
        self.decoder = FrameDecoder()
        self._last_sequence = None
        self.version = None

    def decoder_counters(self) -> LinkCounters:
        """Return the counters including the live decoder's."""
        total = LinkCounters(**vars(self.counters))
        total.add_decoder(self.decoder.stats)
        return total

    # -- upstream ------------------------------------------------------------------------
    def receive(self, data: bytes, now: float) -> List[Reading]:
        """Feed bytes from the device; return the converted SENSOR readings."""
        readings = []
        for frame in self.decoder.feed(data):
            if self._last_sequence is not None:
                if frame.sequence == self._last_sequence:
                    # A repeated frame (a flood, a replay) carries nothing new: publishing
                    # it would run the controllers twice on one sample.
                    self.counters.duplicate_frames += 1
                    continue
                gap = (frame.sequence - self._last_sequence - 1) & 0xFFFF
                if gap < 0x8000:
                    self.counters.lost_frames += gap
                else:
                    self.counters.sequence_resets += 1  # the device restarted its count
            self._last_sequence = frame.sequence
            try:
                if frame.frame_type == FrameType.SENSOR:
                    readings.append(self._convert(frame.payload, now))
                    self.counters.sensor_frames += 1
                elif frame.frame_type == FrameType.VERSION:
                    proto, major, minor, patch, fingers, rate = struct.unpack(
                        '<BBBBBH', frame.payload)
                    self.version = DeviceVersion(proto, (major, minor, patch), fingers, rate)
            except (ProtocolError, ValueError, struct.error):
                self.counters.bad_payloads += 1
        if readings:
            self.last_reading = readings[-1]
        return readings

    def _convert(self, payload: bytes, now: float) -> Reading:
        sample = decode_sensor(payload)
        if len(sample.flex_raw) != self.fingers:
            raise ProtocolError(f'{len(sample.flex_raw)} fingers on the wire, '
                                f'{self.fingers} configured')
        angles = tuple(c.angle(r) for c, r in zip(self.flex, sample.flex_raw))
        pressures = tuple(c.gauge(r) for c, r in zip(self.pressure, sample.pressure_raw))
        return Reading(sample.device_time_us, sample.status, angles, pressures, now)

    def age(self, now: float) -> float:
        """Seconds since the last SENSOR reading (inf before the first)."""
        return math.inf if self.last_reading is None else now - self.last_reading.received

    # -- downstream ----------------------------------------------------------------------
    def set_command(self, finger: int, speed: float, now: float) -> float:
        """
        Take a pump command (rad/s) for finger index ``finger``; return it as clipped.

        Raises
        ------
        ValueError
            For a non-finite speed or an unknown finger; nothing changes.

        """
        if not 0 <= finger < self.fingers:
            raise ValueError(f'finger index {finger} outside 0..{self.fingers - 1}')
        speed = float(speed)
        if not math.isfinite(speed):
            raise ValueError(f'pump command must be finite, got {speed}')
        speed = min(max(speed, -self.max_speed), self.max_speed)
        self._commands[finger] = speed
        self._command_times[finger] = now
        return speed

    def commands(self, now: float) -> List[float]:
        """Return the speeds to send now: zero for a finger whose command went stale."""
        out = []
        for speed, stamp in zip(self._commands, self._command_times):
            stale = now - stamp > self.command_timeout
            if stale and speed != 0.0:
                self.counters.stale_command_zeroed += 1
            out.append(0.0 if stale else speed)
        return out

    def _frame(self, frame_type: int, payload: bytes = b'') -> bytes:
        self._sequence = (self._sequence + 1) & 0xFFFF
        return encode_frame(frame_type, self._sequence, payload)

    def pump_frame(self, now: float, link_timeout: Optional[float] = None) -> bytes:
        """
        Return the PUMP frame for ``now``.

        With ``link_timeout`` given, every speed is zero while no SENSOR frame
        came for that long: the host never drives pumps it cannot see.
        """
        self.counters.pump_frames_sent += 1
        speeds = self.commands(now)
        if link_timeout is not None and self.age(now) > link_timeout:
            speeds = [0.0] * len(speeds)
        return self._frame(FrameType.PUMP, encode_pump(speeds))

    def hello_frame(self) -> bytes:
        """Return a HELLO frame."""
        return self._frame(FrameType.HELLO)


def _calibration_specs() -> Tuple[ParameterSpec, ...]:
    specs: List[ParameterSpec] = []
    for finger in FINGERS:
        specs += field_specs(FlexCalibration, f'{finger}.flex_', exclude=('adc_max',))
        specs += field_specs(PressureCalibration, f'{finger}.pressure_', exclude=('adc_max',))
    return tuple(specs)


DRIVER_PARAMETERS = (
    ParameterSpec('port', 'string', '/dev/ttyACM0', '', 'Device path or pyserial URL '
                  '(a pty path, loop://, socket://host:port).', read_only=True),
    ParameterSpec('baudrate', 'int', 115200, 'baud', 'Serial speed.', 300, 4000000,
                  read_only=True),
    ParameterSpec('fingers', 'string_array', FINGERS, '', 'Fingers in wire order.',
                  choices=FINGERS, read_only=True),
    ParameterSpec('command_rate', 'double', 100.0, 'Hz', 'PUMP frame rate.', 1.0, 1000.0,
                  read_only=True),
    ParameterSpec('command_timeout', 'double', 0.2, 's', 'Pump commands older than this are '
                  'sent as zero.', 0.01, 5.0, read_only=True),
    ParameterSpec('link_timeout', 'double', 0.1, 's', 'No SENSOR frame this long: link stale, '
                  'stop publishing, send zero speeds.', 0.01, 5.0, read_only=True),
    ParameterSpec('reconnect_interval', 'double', 0.5, 's', 'Time between attempts to reopen '
                  'the port.', 0.05, 60.0, read_only=True),
) + _calibration_specs()
"""The sensor_driver node's own parameters; its limits are the ``pump.*`` parameters."""
