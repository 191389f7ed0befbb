# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Serial framing: round trips, resynchronisation, and arbitrary bytes (hypothesis)."""

from hypothesis import given, settings, strategies as st
import pytest
from spa_gripper.core.hardware.protocol import (
    crc16, decode_pump, decode_sensor, encode_frame, encode_pump, encode_sensor, Frame,
    FrameDecoder, FrameType, MAX_FRAME, MAX_PAYLOAD, ProtocolError, SensorSample)

frames = st.builds(Frame, st.sampled_from([int(t) for t in FrameType]),
                   st.integers(0, 0xFFFF), st.binary(max_size=MAX_PAYLOAD))


def _encode(frame: Frame) -> bytes:
    return encode_frame(frame.frame_type, frame.sequence, frame.payload)


def test_crc_is_ccitt_false():
    assert crc16(b'123456789') == 0x29B1  # the standard check value


@given(frames)
def test_every_valid_frame_round_trips(frame):
    decoder = FrameDecoder()
    assert decoder.feed(_encode(frame)) == [frame]
    assert decoder.stats.frames == 1 and decoder.stats.crc_errors == 0


@given(st.lists(frames, min_size=1, max_size=8), st.data())
def test_byte_by_byte_feeding_gives_the_same_frames(batch, data):
    stream = b''.join(_encode(f) for f in batch)
    decoder = FrameDecoder()
    out = []
    i = 0
    while i < len(stream):
        n = data.draw(st.integers(1, 16))
        out += decoder.feed(stream[i:i + n])
        i += n
    assert out == batch


@settings(max_examples=300)
@given(st.lists(st.tuples(st.binary(max_size=40), frames), min_size=1, max_size=6))
def test_noise_between_valid_frames_loses_no_valid_frame(chunks):
    stream = b''.join(noise + _encode(frame) for noise, frame in chunks)
    decoder = FrameDecoder()
    # The stream goes on after the last frame (a device keeps talking).
    out = decoder.feed(stream + bytes(MAX_FRAME))
    expected = [frame for _, frame in chunks]
    it = iter(out)
    assert all(any(got == want for got in it) for want in expected), (out, expected)


@settings(max_examples=300)
@given(st.binary(max_size=600))
def test_arbitrary_bytes_never_raise(data):
    decoder = FrameDecoder()
    decoder.feed(data)
    decoder.feed(data[::-1])
    s = decoder.stats
    assert min(s.frames, s.crc_errors, s.version_errors, s.oversize_errors,
               s.discarded_bytes) >= 0
    assert len(decoder.buffer) < MAX_FRAME


def test_errors_are_counted():
    good = encode_frame(FrameType.HEARTBEAT, 7)
    corrupt = bytearray(encode_frame(FrameType.PUMP, 8, b'\x01\x02'))
    corrupt[-1] ^= 0xFF
    wrong_version = bytearray(good)
    wrong_version[2] = 9
    oversize = b'\xa5\x5a\x02\x20\x00\x00\xff'
    decoder = FrameDecoder()
    out = decoder.feed(b'junk' + bytes(corrupt) + bytes(wrong_version) + oversize + good)
    assert out == [Frame(FrameType.HEARTBEAT, 7, b'')]
    assert decoder.stats.crc_errors == 1
    assert decoder.stats.version_errors == 1
    assert decoder.stats.oversize_errors == 1


def test_encoder_rejects_oversize_payloads():
    with pytest.raises(ProtocolError):
        encode_frame(FrameType.SENSOR, 0, bytes(MAX_PAYLOAD + 1))


@given(st.integers(0, 2 ** 32 - 1), st.integers(0, 255),
       st.lists(st.tuples(st.integers(0, 1023), st.integers(0, 1023)), min_size=1, max_size=4))
def test_sensor_payload_round_trips(time_us, status, readings):
    sample = SensorSample(time_us, status, tuple(r[0] for r in readings),
                          tuple(r[1] for r in readings))
    assert decode_sensor(encode_sensor(sample)) == sample


def test_pump_payload_round_trips_and_rejects_bad_speeds():
    assert decode_pump(encode_pump([12.34, -100.0])) == pytest.approx((12.34, -100.0))
    for bad in (float('nan'), float('inf'), 400.0):
        with pytest.raises(ProtocolError):
            encode_pump([bad])
    with pytest.raises(ProtocolError):
        decode_sensor(b'\x00\x01')
