# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Framing of the Arduino serial protocol (``docs/protocol.md``), ROS-free.

Frame layout (little endian)::

    0xA5 0x5A | version u8 | type u8 | sequence u16 | length u8 | payload | crc u16

The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF; ``binascii.crc_hqx``)
over version..payload.  :class:`FrameDecoder` resynchronises after garbage:
on a bad CRC, a wrong version or an oversize length it drops one byte and
scans for the next start marker, so a valid frame hidden behind a false
marker is never lost; every error is counted.
"""

from __future__ import annotations

import binascii
from dataclasses import dataclass
import enum
import math
import struct
from typing import List, Sequence, Tuple


START = b'\xa5\x5a'


VERSION = 1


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
    Encode a PUMP payload: int16 per finger in units of 0.01 rad/s.

    Raises
    ------
    ProtocolError
        For a non-finite speed or one outside +-327.67 rad/s.

    """
    out = b''
    for speed in speeds:
        if not math.isfinite(speed) or abs(speed) > 32767 * PUMP_SPEED_SCALE:
            raise ProtocolError(f'pump speed {speed} rad/s cannot be encoded')
        out += struct.pack('<h', int(round(speed / PUMP_SPEED_SCALE)))
    return out


def decode_pump(payload: bytes) -> Tuple[float, ...]:
    """Decode a PUMP payload to motor speeds, rad/s."""
    if len(payload) % 2:
        raise ProtocolError(f'PUMP payload of {len(payload)} bytes is malformed')
    return tuple(v * PUMP_SPEED_SCALE for (v,) in struct.iter_unpack('<h', payload))
