# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The Arduino's side of the protocol, backed by the simulated plant (ROS-free).

:class:`DeviceModel` is what the firmware does: answer HELLO with VERSION,
take PUMP frames, stop the pumps when no valid PUMP or HEARTBEAT frame came
for ``watchdog`` seconds, and produce SENSOR frames from the plant's raw ADC
readings.  The ``device_emulator`` tool puts it on a pseudo-terminal.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import struct
from typing import List, Optional

from spa_gripper.core.hardware.protocol import (
    decode_pump, encode_frame, encode_sensor, FrameDecoder, FrameType, ProtocolError, SensorSample,
    VERSION)
from spa_gripper.core.sim.plant import GripperPlant


FIRMWARE_VERSION = (1, 0, 0)


STATUS_WATCHDOG = 0x01


STATUS_STROKE_END = 0x02


STATUS_PRESSURE_RANGE = 0x04


STATUS_COMMAND_REJECTED = 0x08


@dataclass
class DeviceCounters:
    """What the device received and did."""

    pump_frames: int = 0
    heartbeats: int = 0
    bad_payloads: int = 0
    watchdog_trips: int = 0
    sensor_frames: int = 0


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

    """

    def __init__(self, plant: GripperPlant, watchdog: float = 0.2,
                 ignore_watchdog: bool = False) -> None:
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
        # The plant's own command watchdog would hide a broken device watchdog.
        self.plant.command_timeout = math.inf
        self.last_pump_time: Optional[float] = None

    def _frame(self, frame_type: int, payload: bytes = b'') -> bytes:
        self.sequence = (self.sequence + 1) & 0xFFFF
        return encode_frame(frame_type, self.sequence, payload)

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
            if frame.frame_type == FrameType.HELLO:
                payload = struct.pack('<BBBBBH', VERSION, *FIRMWARE_VERSION,
                                      len(self.plant.names),
                                      int(round(1.0 / self.plant.sensors.model.sample_period)))
                replies.append(self._frame(FrameType.VERSION, payload))
                self.last_valid = now
            elif frame.frame_type == FrameType.PUMP:
                try:
                    speeds = decode_pump(frame.payload)
                    if len(speeds) != len(self.speeds):
                        raise ProtocolError(f'{len(speeds)} speeds for {len(self.speeds)} pumps')
                except ProtocolError:
                    self.counters.bad_payloads += 1
                    self.status_flags |= STATUS_COMMAND_REJECTED
                    continue
                self.speeds = list(speeds)
                self.counters.pump_frames += 1
                self.last_valid = now
                self.last_pump_time = now
                self.tripped = False
            elif frame.frame_type == FrameType.HEARTBEAT:
                self.counters.heartbeats += 1
                self.last_valid = now
        return replies

    def applied_speeds(self, now: float) -> List[float]:
        """Return the motor speeds in force at ``now`` (zero after a watchdog trip), rad/s."""
        if not self.ignore_watchdog and now - self.last_valid > self.watchdog:
            if not self.tripped and any(s != 0.0 for s in self.speeds):
                self.counters.watchdog_trips += 1
            self.tripped = True
            self.speeds = [0.0] * len(self.speeds)
        return list(self.speeds)

    def sample(self, now: float, dt: float) -> bytes:
        """Advance the plant ``dt`` seconds under the applied speeds; return a SENSOR frame."""
        for name, speed in zip(self.plant.names, self.applied_speeds(now)):
            self.plant.set_command(name, speed)
        self.plant.advance(dt)
        meas = self.plant.measure()
        flags = (STATUS_WATCHDOG if self.tripped else 0) | self.status_flags
        for finger in self.plant.fingers:
            if finger.state.plunger >= finger.pump.stroke or finger.state.plunger <= 0.0 and \
                    finger.state.motor_speed < 0.0:
                flags |= STATUS_STROKE_END
        self.status_flags = 0
        sample = SensorSample(int(now * 1e6) & 0xFFFFFFFF, flags,
                              tuple(m.flex_raw for m in meas), tuple(m.pressure_raw for m in meas))
        self.counters.sensor_frames += 1
        return self._frame(FrameType.SENSOR, encode_sensor(sample))
