# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Framing of the Arduino serial protocol (``docs/protocol.md``), ROS-free.

Frame layout (little endian)::

    0xA5 0x5A | version u8 | type u8 | sequence u16 | length u8 | payload | crc u16

The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, xorout 0;
``binascii.crc_hqx``) over version..payload.  :class:`FrameDecoder` checks the
version, then the length, then the CRC, and on the first failure drops one byte
and scans for the next start marker, so a valid frame hidden behind a false
marker is never lost; the failing check alone is counted.  The payload codecs
check each type's length (:func:`check_payload_length`).
"""

from __future__ import annotations

import binascii
from dataclasses import dataclass
import enum
import math
import struct
from typing import List, Sequence, Tuple


START = b'\xa5\x5a'


VERSION = 2
"""Protocol version (header byte and VERSION payload); 2 since STATUS carries every counter."""


MAX_PAYLOAD = 64


_HEADER = struct.Struct('<BBHB')  # version, type, sequence, length


HEADER_SIZE = len(START) + _HEADER.size


CRC_SIZE = 2


MAX_FRAME = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE


PUMP_SPEED_SCALE = 0.01
"""Pump speeds travel as int16 in units of 0.01 rad/s (+-327.67 rad/s)."""


class FrameType(enum.IntEnum):
    """Frame types; upstream = device to host."""

    HELLO = 0x01        # host -> device: start a session
    VERSION = 0x02      # device -> host: protocol and firmware version, fingers, rate
    SENSOR = 0x10       # device -> host: device time, status, raw ADC per finger
    PUMP = 0x20         # host -> device: motor speed per finger
    HEARTBEAT = 0x21    # host -> device: keep the device watchdog fed while idle
    STATUS = 0x30       # device -> host: flags and counters
    ERROR = 0x31        # device -> host: error code


class ProtocolError(ValueError):
    """A frame or payload that cannot be encoded or decoded."""


class StatusFlag(enum.IntFlag):
    """Bits of the status byte of SENSOR and STATUS frames."""

    WATCHDOG = 0x01          # the command watchdog stopped the pumps
    STROKE_END = 0x02        # a plunger is at a stroke end
    PRESSURE_RANGE = 0x04    # a pressure reading is outside the sensor's output range
    COMMAND_REJECTED = 0x08  # a command was rejected since the last SENSOR frame
    INTERLOCK = 0x10         # the pressure interlock is cutting a pump


def describe_flags(flags: int) -> str:
    """Return the names of the set status bits, comma separated ('' for none)."""
    return ', '.join(f.name.lower() for f in StatusFlag if flags & f)


class ErrorCode(enum.IntEnum):
    """Codes of ERROR frames (detail byte in brackets)."""

    BAD_PAYLOAD = 1       # (frame type) wrong payload length for the type
    UNKNOWN_TYPE = 2      # (frame type) a type the device does not take
    RX_OVERRUN = 3        # (bytes lost, saturating) the receive buffer overflowed
    PRESSURE_SENSOR = 4   # (finger index) a pressure reading outside the sensor's range
    INTERLOCK = 5         # (finger index) the interlock started cutting that pump
    WATCHDOG = 6          # (0) the command watchdog stopped the pumps


_FIXED_LENGTHS = {FrameType.HELLO: 0, FrameType.VERSION: 7, FrameType.HEARTBEAT: 0,
                  FrameType.STATUS: 17, FrameType.ERROR: 2}


def payload_length(frame_type: int, fingers: int) -> int:
    """
    Return the payload length (bytes) a frame of ``frame_type`` must have.

    Raises
    ------
    ProtocolError
        For an unknown frame type.

    """
    if frame_type == FrameType.SENSOR:
        return 5 + 4 * fingers
    if frame_type == FrameType.PUMP:
        return 2 * fingers
    if frame_type in _FIXED_LENGTHS:
        return _FIXED_LENGTHS[FrameType(frame_type)]
    raise ProtocolError(f'unknown frame type 0x{frame_type:02x}')


def check_payload_length(frame_type: int, payload: bytes, fingers: int) -> None:
    """Raise ProtocolError unless ``payload`` has the length its type requires."""
    wanted = payload_length(frame_type, fingers)
    if len(payload) != wanted:
        raise ProtocolError(f'{FrameType(frame_type).name} payload of {len(payload)} bytes, '
                            f'{wanted} expected for {fingers} fingers')


@dataclass(frozen=True)
class Frame:
    """One decoded frame."""

    frame_type: int
    sequence: int
    payload: bytes


def crc16(data: bytes) -> int:
    """Return the CRC-16/CCITT-FALSE of ``data``."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_frame(frame_type: int, sequence: int, payload: bytes = b'') -> bytes:
    """
    Encode one frame.

    Parameters
    ----------
    frame_type : int
        A :class:`FrameType` value (0-255).
    sequence : int
        Sequence number, wrapped to 16 bits.
    payload : bytes
        At most ``MAX_PAYLOAD`` bytes.

    Returns
    -------
    bytes
        The frame, start marker to CRC.

    Raises
    ------
    ProtocolError
        For an oversize payload or a type outside 0-255.

    """
    if len(payload) > MAX_PAYLOAD:
        raise ProtocolError(f'payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}')
    if not 0 <= int(frame_type) <= 255:
        raise ProtocolError(f'frame type {frame_type} is not a byte')
    body = _HEADER.pack(VERSION, int(frame_type), sequence & 0xFFFF, len(payload)) + payload
    return START + body + struct.pack('<H', crc16(body))


@dataclass
class DecoderStats:
    """Counters of everything the decoder saw."""

    frames: int = 0
    crc_errors: int = 0
    version_errors: int = 0
    oversize_errors: int = 0
    discarded_bytes: int = 0


class FrameDecoder:
    """Incremental decoder: feed bytes as they arrive, get whole frames back."""

    def __init__(self) -> None:
        self.buffer = bytearray()
        self.stats = DecoderStats()

    def feed(self, data: bytes) -> List[Frame]:
        """
        Append ``data`` and return every complete valid frame, in order.

        Never raises on any input: bad bytes are dropped and counted.  A frame
        is returned as soon as its last byte arrived, except behind a false
        start marker whose claimed length is not yet complete (it is returned
        once ``MAX_FRAME`` more bytes arrived or the false frame fails its CRC).
        """
        self.buffer += data
        out: List[Frame] = []
        buf = self.buffer
        while True:
            start = buf.find(START)
            if start < 0:
                # Keep a trailing 0xA5: it may be the first half of a marker.
                keep = 1 if buf[-1:] == START[:1] else 0
                self.stats.discarded_bytes += len(buf) - keep
                del buf[:len(buf) - keep]
                break
            if start:
                self.stats.discarded_bytes += start
                del buf[:start]
            if len(buf) < HEADER_SIZE:
                break
            version, frame_type, sequence, length = _HEADER.unpack_from(buf, len(START))
            if version != VERSION:
                self._drop_one(version_error=True)
                continue
            if length > MAX_PAYLOAD:
                self._drop_one(oversize=True)
                continue
            end = HEADER_SIZE + length + CRC_SIZE
            if len(buf) < end:
                break
            body = bytes(buf[len(START):HEADER_SIZE + length])
            (crc,) = struct.unpack_from('<H', buf, HEADER_SIZE + length)
            if crc != crc16(body):
                self._drop_one(crc_error=True)
                continue
            out.append(Frame(frame_type, sequence, body[_HEADER.size:]))
            self.stats.frames += 1
            del buf[:end]
        return out

    def _drop_one(self, crc_error: bool = False, version_error: bool = False,
                  oversize: bool = False) -> None:
        self.stats.crc_errors += crc_error
        self.stats.version_errors += version_error
        self.stats.oversize_errors += oversize
        self.stats.discarded_bytes += 1
        del self.buffer[:1]


@dataclass(frozen=True)
class SensorSample:
    """Payload of a SENSOR frame."""

    device_time_us: int
    status: int
    flex_raw: Tuple[int, ...]
    pressure_raw: Tuple[int, ...]


def encode_sensor(sample: SensorSample) -> bytes:
    """Encode a SENSOR payload: u32 time (us), u8 status, u16 flex and pressure per finger."""
    if len(sample.flex_raw) != len(sample.pressure_raw):
        raise ProtocolError('one flex and one pressure reading per finger')
    out = struct.pack('<IB', sample.device_time_us & 0xFFFFFFFF, sample.status & 0xFF)
    for flex, pressure in zip(sample.flex_raw, sample.pressure_raw):
        out += struct.pack('<HH', flex, pressure)
    return out


def decode_sensor(payload: bytes) -> SensorSample:
    """Decode a SENSOR payload; raise ProtocolError on a malformed one."""
    if len(payload) < 5 or (len(payload) - 5) % 4:
        raise ProtocolError(f'SENSOR payload of {len(payload)} bytes is malformed')
    time_us, status = struct.unpack_from('<IB', payload)
    count = (len(payload) - 5) // 4
    pairs = [struct.unpack_from('<HH', payload, 5 + 4 * i) for i in range(count)]
    return SensorSample(time_us, status, tuple(p[0] for p in pairs), tuple(p[1] for p in pairs))


def encode_pump(speeds: Sequence[float]) -> bytes:
    """
    Encode a PUMP payload: int16 per finger in units of 0.01 rad/s, rounded half away from 0.

    Raises
    ------
    ProtocolError
        For a non-finite speed or one outside +-327.67 rad/s.

    """
    out = b''
    for speed in speeds:
        if not math.isfinite(speed) or abs(speed) > 32767 * PUMP_SPEED_SCALE:
            raise ProtocolError(f'pump speed {speed} rad/s cannot be encoded')
        units = math.floor(abs(speed) / PUMP_SPEED_SCALE + 0.5)
        out += struct.pack('<h', int(math.copysign(min(units, 32767), speed)))
    return out


def decode_pump(payload: bytes) -> Tuple[float, ...]:
    """Decode a PUMP payload to motor speeds, rad/s."""
    if len(payload) % 2:
        raise ProtocolError(f'PUMP payload of {len(payload)} bytes is malformed')
    return tuple(v * PUMP_SPEED_SCALE for (v,) in struct.iter_unpack('<h', payload))


@dataclass(frozen=True)
class DeviceVersion:
    """Payload of a VERSION frame."""

    protocol: int
    firmware: Tuple[int, int, int]
    fingers: int
    sample_rate: int

    def __str__(self) -> str:
        major, minor, patch = self.firmware
        return (f'protocol {self.protocol}, firmware {major}.{minor}.{patch}, '
                f'{self.fingers} fingers at {self.sample_rate} Hz')


_VERSION_PAYLOAD = struct.Struct('<BBBBBH')


def encode_version(version: DeviceVersion) -> bytes:
    """Encode a VERSION payload."""
    return _VERSION_PAYLOAD.pack(version.protocol, *version.firmware, version.fingers,
                                 version.sample_rate)


def decode_version(payload: bytes) -> DeviceVersion:
    """Decode a VERSION payload; raise ProtocolError on a malformed one."""
    if len(payload) != _VERSION_PAYLOAD.size:
        raise ProtocolError(f'VERSION payload of {len(payload)} bytes, 7 expected')
    proto, major, minor, patch, fingers, rate = _VERSION_PAYLOAD.unpack(payload)
    return DeviceVersion(proto, (major, minor, patch), fingers, rate)


@dataclass(frozen=True)
class DeviceStatus:
    """Payload of a STATUS frame: the flags and every device counter (since its reset)."""

    flags: int = 0
    watchdog_trips: int = 0
    bad_crc: int = 0
    bad_length: int = 0
    bad_version: int = 0
    bad_payload: int = 0
    unknown_type: int = 0
    rx_overruns: int = 0
    interlock_trips: int = 0


_STATUS_PAYLOAD = struct.Struct('<B8H')


def encode_status(status: DeviceStatus) -> bytes:
    """Encode a STATUS payload; counters saturate at 65535."""
    counters = [min(max(int(v), 0), 0xFFFF) for v in (
        status.watchdog_trips, status.bad_crc, status.bad_length, status.bad_version,
        status.bad_payload, status.unknown_type, status.rx_overruns, status.interlock_trips)]
    return _STATUS_PAYLOAD.pack(status.flags & 0xFF, *counters)


def decode_status(payload: bytes) -> DeviceStatus:
    """Decode a STATUS payload; raise ProtocolError on a malformed one."""
    if len(payload) != _STATUS_PAYLOAD.size:
        raise ProtocolError(f'STATUS payload of {len(payload)} bytes, 17 expected')
    return DeviceStatus(*_STATUS_PAYLOAD.unpack(payload))


@dataclass(frozen=True)
class DeviceError:
    """Payload of an ERROR frame."""

    code: int
    detail: int

    def __str__(self) -> str:
        try:
            name = ErrorCode(self.code).name
        except ValueError:
            name = f'code {self.code}'
        return f'{name} ({self.detail})'


def encode_error(error: DeviceError) -> bytes:
    """Encode an ERROR payload."""
    return struct.pack('<BB', error.code & 0xFF, error.detail & 0xFF)


def decode_error(payload: bytes) -> DeviceError:
    """Decode an ERROR payload; raise ProtocolError on a malformed one."""
    if len(payload) != 2:
        raise ProtocolError(f'ERROR payload of {len(payload)} bytes, 2 expected')
    return DeviceError(*struct.unpack('<BB', payload))
