# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The host's side of the serial link (ROS-free): frames in, readings out, pump frames back.

:class:`HostLink` owns the decoder, converts SENSOR frames with the per-finger
calibrations, aligns the device clock (again after a device restart), tracks sequence
gaps, link age and the :class:`LinkState`, and builds PUMP frames in which a finger's
speed is zero unless its command answers a measurement younger than
``command_deadline`` (and arrived within ``command_timeout``), and every speed is
zero while the device is not accepted or not seen.  The ``sensor_driver`` node only
moves bytes and messages around it.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
import math
import struct
from typing import List, Optional, Sequence, Tuple

from spa_gripper.core.hardware.calibration import FlexCalibration, PressureCalibration
from spa_gripper.core.hardware.protocol import (
    check_payload_length, decode_error, decode_sensor, decode_status, decode_version,
    DecoderStats, DeviceError, DeviceStatus, DeviceVersion, encode_frame, encode_pump,
    FrameDecoder, FrameType, ProtocolError, VERSION)
from spa_gripper.core.model.command_gate import COMMAND_DEADLINE, PumpCommandGate
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.parameters import field_specs, ParameterSpec


@dataclass(frozen=True)
class Reading:
    """One converted SENSOR frame."""

    device_time_us: int
    status: int
    angles: Tuple[float, ...]       # rad
    pressures: Tuple[float, ...]    # Pa gauge
    received: float                 # host time it was read, s
    stamp: float = math.nan         # host time it was sampled (from the device clock), s
    faults: Tuple[str, ...] = ()    # per finger: why its data cannot be used ('' if it can)

    def healthy(self) -> Tuple[int, ...]:
        """Return the indices of the fingers whose data can be published."""
        return tuple(i for i, fault in enumerate(self.faults or ('',) * len(self.angles))
                     if not fault)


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
    stale_dropped: int = 0
    sensor_faults: int = 0
    status_frames: int = 0
    device_errors: int = 0
    hellos_sent: int = 0
    pump_frames_sent: int = 0
    stale_command_zeroed: int = 0
    late_commands_refused: int = 0
    expired_commands: int = 0
    device_restarts: int = 0

    def add_decoder(self, stats: DecoderStats) -> None:
        """Fold a finished decoder's counters in."""
        self.frames += stats.frames
        self.crc_errors += stats.crc_errors
        self.version_errors += stats.version_errors
        self.oversize_errors += stats.oversize_errors
        self.discarded_bytes += stats.discarded_bytes


class DeviceClock:
    """
    Device time (u32 us, wrapping) to host time, on the lower envelope of the delays.

    Each sample gives ``candidate = received - device time``: the true offset plus that
    sample's transport delay.  The offset is the line under the smallest candidates of
    ``bucket``-long slices of the last ``window`` s of host time, its slope fitted to
    those minima (clipped to +-``max_rate_error``).  A device whose clock runs slower or
    faster than the host's (a resonator off by 0.5 %, a simulated device behind real
    time) is followed, while samples the host read late in a burst (a host stall) keep
    their true, old stamps: the slope is fitted only to finished slices, so a burst
    cannot tilt the line it is judged by.
    """

    def __init__(self, window: float = 2.0, bucket: float = 0.1,
                 max_rate_error: float = 0.5, step: float = 0.02) -> None:
        self.window = window
        self.bucket = bucket
        self.max_rate_error = max_rate_error
        self.step = step
        self.last_device = math.nan              # unwrapped device time of the last sample, s
        self.offset: Optional[float] = None      # the offset at the last sample, s
        self.slope = 0.0                         # offset change per device second
        self._last_raw: Optional[int] = None
        self._wraps = 0
        # Per slice: [host time it began, device time at its minimum, minimum candidate].
        self._minima: List[List[float]] = []

    def device_seconds(self, device_time_us: int) -> float:
        """Return the unwrapped device time of ``device_time_us``, s (call in order)."""
        if self._last_raw is not None and device_time_us < self._last_raw and \
                self._last_raw - device_time_us > 0x80000000:
            self._wraps += 1
        self._last_raw = device_time_us
        self.last_device = (device_time_us + (self._wraps << 32)) * 1e-6
        return self.last_device

    def stamp(self, device_time_us: int, received: float) -> float:
        """Return the host time (s) at which the device took a sample."""
        device = self.device_seconds(device_time_us)
        candidate = received - device
        minima = self._minima
        if not minima or received - minima[-1][0] >= self.bucket:
            minima.append([received, device, candidate])
            # Keep the last finished slice whatever its age: after a long host stall it
            # is what tells the burst's old samples from fresh ones.
            while len(minima) > 2 and received - minima[0][0] > self.window:
                minima.pop(0)
            if len(minima) >= 4 and all(
                    self._above(minima[:-3], m) > self.step for m in minima[-3:-1]):
                # Two whole slices, each with its least-delayed sample, above the line:
                # not a host stall (a burst's newest sample is on time) but a step in the
                # clock itself (a device held up, a clock set): align afresh from them.
                del minima[:-3]
            self.slope = self._fit(minima[:-1])
        elif candidate < minima[-1][2]:
            minima[-1][1:] = [device, candidate]
        # The line of this slope under every slice's minimum, evaluated at this sample.
        self.offset = min(c + self.slope * (device - d) for _, d, c in minima)
        return device + self.offset

    def _above(self, points: List[List[float]], point: List[float]) -> float:
        """How far ``point``'s candidate lies above the line under ``points``, s."""
        slope = self._fit(points)
        line = min(c + slope * (point[1] - d) for _, d, c in points)
        return point[2] - line

    def _fit(self, points: List[List[float]]) -> float:
        """Least-squares slope of candidate over device time, clipped; 0 below 2 points."""
        if len(points) < 2:
            return 0.0
        n = len(points)
        mean_d = sum(p[1] for p in points) / n
        mean_c = sum(p[2] for p in points) / n
        var = sum((p[1] - mean_d) ** 2 for p in points)
        if var <= 0.0:
            return 0.0
        slope = sum((p[1] - mean_d) * (p[2] - mean_c) for p in points) / var
        return min(max(slope, -self.max_rate_error), self.max_rate_error)


class LinkState(Enum):
    """What the serial link is doing, as the driver reports it."""

    DISCONNECTED = 'disconnected'   # no port open
    CONNECTED = 'connected'         # port open, no compatible VERSION or no frames yet
    STREAMING = 'streaming'         # readings published within the link timeout
    DROPPING = 'dropping'           # SENSOR frames arrive, but too old to publish
    REJECTING = 'rejecting'         # frames arrive, but their payloads are rejected
    INCOMPATIBLE = 'incompatible'   # the device speaks another protocol or finger count
    STALE = 'stale'                 # no SENSOR frame for the link timeout

    @property
    def publishing(self) -> bool:
        """Whether readings reach the topics in this state."""
        return self is LinkState.STREAMING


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
        A finger whose last command arrived longer ago than this is sent zero, s.
    hello_interval : float
        HELLO is repeated this often until a VERSION arrives, s.
    command_deadline : float
        A finger's non-zero command is sent only while the measurement it answers
        is younger than this, s.

    """

    def __init__(self, flex: Sequence[FlexCalibration], pressure: Sequence[PressureCalibration],
                 max_speed: float, command_timeout: float = 0.2,
                 hello_interval: float = 0.5,
                 command_deadline: float = COMMAND_DEADLINE) -> None:
        if len(flex) != len(pressure) or not flex:
            raise ValueError('one flex and one pressure calibration per finger')
        if not math.isfinite(max_speed) or max_speed <= 0.0:
            raise ValueError(f'max_speed must be positive, got {max_speed}')
        self.flex = tuple(flex)
        self.pressure = tuple(pressure)
        self.max_speed = max_speed
        self.command_timeout = command_timeout
        self.hello_interval = hello_interval
        self.counters = LinkCounters()
        self.decoder = FrameDecoder()
        self.last_device_error: Optional[DeviceError] = None
        self.last_rejection = ''
        self.last_rejected_time = -math.inf
        self._last_sequence: Optional[int] = None
        self._sequence = 0
        self.gate = PumpCommandGate(len(flex), command_deadline, max_speed, command_timeout)
        self.port_open = False
        self.last_dropped_age = math.nan         # the last dropped reading's age, s
        self._device_restarted()                 # the device session's state, none yet

    @property
    def fingers(self) -> int:
        """Return the number of fingers on the wire."""
        return len(self.flex)

    @property
    def compatible(self) -> bool:
        """Whether the device said a VERSION this host can stream from."""
        return self.version is not None and not self.version_problem

    def restart(self) -> None:
        """Start a new connection (the port was opened): fresh decoder and session."""
        self.counters.add_decoder(self.decoder.stats)
        self.decoder = FrameDecoder()
        self._last_sequence = None
        self.disconnect()
        self.port_open = True
        self.last_hello = -math.inf

    def disconnect(self) -> None:
        """Take the port as closed: forget what the device said, hold every pump at zero."""
        self.port_open = False
        self._device_restarted()

    def _device_restarted(self) -> None:
        """Start a new device session: no version, status or clock alignment; pumps at zero."""
        self.version: Optional[DeviceVersion] = None
        self.version_problem = ''
        self.device_status: Optional[DeviceStatus] = None
        self.last_reading: Optional[Reading] = None
        self.last_published = -math.inf          # host time the last reading was returned
        self.clock = DeviceClock()
        self._last_device_time: Optional[int] = None
        self._newest_device = -math.inf          # newest device time seen, s (unwrapped)
        self._newest_received = -math.inf        # host time it was read, s
        self.last_hello = -math.inf
        self.gate.zero()

    def decoder_counters(self) -> LinkCounters:
        """Return the counters including the live decoder's."""
        total = LinkCounters(**vars(self.counters))
        total.add_decoder(self.decoder.stats)
        return total

    # -- upstream ------------------------------------------------------------------------
    def receive(self, data: bytes, now: float, max_age: float = math.inf) -> List[Reading]:
        """
        Feed bytes from the device; return the converted SENSOR readings to publish.

        Nothing is returned before a compatible VERSION arrived. A reading more than
        ``max_age`` s older, by the device clock, than the newest sample the device has
        sent (a backlog: the host stalled and the port buffered it) is dropped and
        counted, not returned with a fresh stamp.  A
        device that restarted (its sequence jumped back, or its clock did without a
        wrap) starts a new device session: the clock is aligned afresh, the version
        asked again (HELLO) and the pumps held at zero until it answers.
        """
        readings: List[Reading] = []
        converted: List[Tuple[Reading, float]] = []
        restarts = self.counters.device_restarts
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
                    self._restart_detected()
            self._last_sequence = frame.sequence
            try:
                reading = self._take(frame, now)
            except (ProtocolError, ValueError, struct.error) as err:
                self.counters.bad_payloads += 1
                self.last_rejection = str(err)
                self.last_rejected_time = now
                continue
            if self.counters.device_restarts != restarts:
                # This read's earlier samples are the old session's: its clock must not set
                # the newest device time the new session's samples are aged by.
                restarts = self.counters.device_restarts
                converted.clear()
            if reading is None:
                continue
            self.last_reading = reading
            converted.append((reading, self.clock.last_device))
        # How old each sample is, by the device clock against the newest one the device
        # sent (read now, or earlier): a backlog the host read late is told from fresh
        # samples whatever the device clock's rate or a hold-up of the device itself.
        for _, device in converted:
            if not device <= self._newest_device:
                self._newest_device, self._newest_received = device, now
        for reading, device in converted:
            age = (self._newest_device - device) + (now - self._newest_received)
            if age > max_age:
                self.counters.stale_dropped += 1
                self.last_dropped_age = age
                continue
            if self.compatible:
                self.last_published = now
                readings.append(reading)
        return readings

    def _restart_detected(self) -> None:
        """Take the device as restarted on the open port (brown-out, watchdog reset, DTR)."""
        self.counters.device_restarts += 1
        self._device_restarted()

    def _take(self, frame, now: float) -> Optional[Reading]:
        kind = frame.frame_type
        if kind not in (FrameType.SENSOR, FrameType.VERSION, FrameType.STATUS,
                        FrameType.ERROR):
            raise ProtocolError(f'frame type 0x{kind:02x} is not sent by a device')
        check_payload_length(kind, frame.payload, self.fingers)
        if kind == FrameType.SENSOR:
            reading = self._convert(frame.payload, now)
            self.counters.sensor_frames += 1
            return reading
        if kind == FrameType.VERSION:
            self.version = decode_version(frame.payload)
            self.version_problem = ''
            if self.version.protocol != VERSION:
                self.version_problem = (f'device speaks protocol {self.version.protocol}, '
                                        f'this host {VERSION}')
            elif self.version.fingers != self.fingers:
                self.version_problem = (f'device has {self.version.fingers} fingers, '
                                        f'{self.fingers} configured')
        elif kind == FrameType.STATUS:
            self.device_status = decode_status(frame.payload)
            self.counters.status_frames += 1
        else:
            self.last_device_error = decode_error(frame.payload)
            self.counters.device_errors += 1
        return None

    def _convert(self, payload: bytes, now: float) -> Reading:
        sample = decode_sensor(payload)
        if len(sample.flex_raw) != self.fingers:
            raise ProtocolError(f'SENSOR frame with {len(sample.flex_raw)} fingers, '
                                f'{self.fingers} configured')
        last = self._last_device_time
        if last is not None and sample.device_time_us < last and \
                last - sample.device_time_us < 0x80000000:
            # The clock went back without a wrap (and the sequence did not say so): a
            # restart all the same; this sample is the new session's first.
            self._restart_detected()
        self._last_device_time = sample.device_time_us
        faults = []
        for flex, pressure, flex_raw, pressure_raw in zip(
                self.flex, self.pressure, sample.flex_raw, sample.pressure_raw):
            if not 0 <= flex_raw <= flex.adc_max or not 0 <= pressure_raw <= pressure.adc_max:
                raise ProtocolError(f'SENSOR reading outside 0..1023 (flex {flex_raw}, '
                                    f'pressure {pressure_raw})')
            faults.append(pressure.fault(pressure_raw) or flex.fault(flex_raw))
        if any(faults):
            self.counters.sensor_faults += 1
        angles = tuple(c.angle(r) for c, r in zip(self.flex, sample.flex_raw))
        pressures = tuple(c.gauge(r) for c, r in zip(self.pressure, sample.pressure_raw))
        return Reading(sample.device_time_us, sample.status, angles, pressures, now,
                       self.clock.stamp(sample.device_time_us, now), tuple(faults))

    def age(self, now: float) -> float:
        """Seconds since the last SENSOR reading (inf before the first)."""
        return math.inf if self.last_reading is None else now - self.last_reading.received

    def state(self, now: float, link_timeout: float) -> LinkState:
        """Return what the link is doing at ``now`` (``link_timeout``: the stale limit, s)."""
        if not self.port_open:
            return LinkState.DISCONNECTED
        if self.version_problem:
            return LinkState.INCOMPATIBLE
        if now - self.last_published <= link_timeout:
            return LinkState.STREAMING
        if self.age(now) <= link_timeout:
            # Frames arrive: usable once a VERSION came, unless every one is dropped.
            if self.compatible and self.counters.stale_dropped and \
                    self.last_reading is not None and \
                    now - self.last_reading.received <= link_timeout:
                return LinkState.DROPPING
            return LinkState.CONNECTED
        if now - self.last_rejected_time <= link_timeout:
            return LinkState.REJECTING
        return LinkState.STALE if self.last_reading is not None else LinkState.CONNECTED

    def hello_due(self, now: float) -> bool:
        """Whether to (re)send HELLO now: no VERSION yet and the interval passed."""
        return self.version is None and now - self.last_hello >= self.hello_interval

    # -- downstream ----------------------------------------------------------------------
    def set_command(self, finger: int, speed: float, now: float,
                    measured_at: Optional[float] = None) -> float:
        """
        Take a pump command (rad/s) for finger index ``finger``; return the speed in force.

        ``measured_at`` is the host time (s) of the measurement the command answers
        (default ``now``); past ``command_deadline`` a non-zero command is held at
        zero and counted.

        Raises
        ------
        ValueError
            For a non-finite speed or an unknown finger; nothing changes.

        """
        before = self.gate.counters.late_refused
        speed = self.gate.take(finger, speed, now if measured_at is None else measured_at, now)
        self.counters.late_commands_refused += self.gate.counters.late_refused - before
        return speed

    def commands(self, now: float) -> List[float]:
        """Return the speeds to send now: zero for a finger whose command went stale."""
        gate = self.gate.counters
        expired, timed_out = gate.expired, gate.timed_out
        out = self.gate.speeds(now)
        self.counters.expired_commands += gate.expired - expired
        # Counted once per stale command: the command is forgotten, not re-zeroed.
        self.counters.stale_command_zeroed += gate.timed_out - timed_out
        return out

    def _frame(self, frame_type: int, payload: bytes = b'') -> bytes:
        self._sequence = (self._sequence + 1) & 0xFFFF
        return encode_frame(frame_type, self._sequence, payload)

    def pump_frame(self, now: float, link_timeout: Optional[float] = None) -> bytes:
        """
        Return the PUMP frame for ``now``.

        Every speed is zero while the device is not accepted (no VERSION yet, or an
        incompatible one) and, with ``link_timeout`` given, while no SENSOR frame came
        for that long: the host never drives pumps it cannot see.
        """
        self.counters.pump_frames_sent += 1
        speeds = self.commands(now)
        if not self.compatible or (link_timeout is not None and self.age(now) > link_timeout):
            self.gate.zero()
            speeds = [0.0] * len(speeds)
        return self._frame(FrameType.PUMP, encode_pump(speeds))

    def hello_frame(self, now: float = 0.0) -> bytes:
        """Return a HELLO frame (and note when it was sent, for :meth:`hello_due`)."""
        self.last_hello = now
        self.counters.hellos_sent += 1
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
    ParameterSpec('command_timeout', 'double', 0.2, 's', 'Pump commands received longer ago '
                  'than this are sent as zero.', 0.01, 5.0, read_only=True),
    ParameterSpec('command_deadline', 'double', COMMAND_DEADLINE, 's', 'A non-zero pump command '
                  'is sent only while the measurement it answers (its stamp) is younger than '
                  'this; otherwise the pump is held at zero and the command counted.', 0.005,
                  1.0, read_only=True),
    ParameterSpec('link_timeout', 'double', 0.1, 's', 'No SENSOR frame this long: link stale, '
                  'stop publishing, send zero speeds.', 0.01, 5.0, read_only=True),
    ParameterSpec('reconnect_interval', 'double', 0.5, 's', 'Longest wait between attempts to '
                  'reopen a lost port (the wait starts at 50 ms and doubles up to this).',
                  0.05, 60.0, read_only=True),
    ParameterSpec('hello_interval', 'double', 0.5, 's', 'HELLO is repeated this often until '
                  'the device answers VERSION (a Mega resets on port open and its bootloader '
                  'swallows the first bytes).', 0.05, 10.0, read_only=True),
    ParameterSpec('handshake_timeout', 'double', 3.0, 's', 'configure fails unless the device '
                  'answers VERSION within this (a Mega bootloader takes 1-2 s after the port '
                  'opens).', 0.1, 60.0, read_only=True),
    ParameterSpec('autostart', 'bool', True, '', 'Configure and activate at start (and try '
                  'configure again every reconnect_interval while it fails); false leaves the '
                  'node unconfigured for a lifecycle manager.', read_only=True),
) + _calibration_specs()
"""The sensor_driver node's own parameters; its limits are the ``pump.*`` parameters."""
