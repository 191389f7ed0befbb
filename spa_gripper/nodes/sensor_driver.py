# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``sensor_driver``: the Arduino over serial, with the same topics as ``sim_plant``.

Opens ``port`` with ``serial.serial_for_url`` (``/dev/ttyACM0``, a pty path,
``loop://``, ``socket://host:port``), converts each SENSOR frame with the
per-finger calibration and publishes ``joint_states`` and ``<finger>/pressure``;
sends the ``<finger>/pump_command`` speeds in PUMP frames at ``command_rate``,
zero for a finger whose command is older than ``command_timeout``.  A serial
error never ends the node: the link is marked down, nothing stale is
published, and the port is reopened every ``reconnect_interval``.
"""

from __future__ import annotations

import math
import time
from typing import Any, List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, JointState
import serial
from spa_gripper.core.hardware.calibration import FlexCalibration, PressureCalibration
from spa_gripper.core.hardware.link import DRIVER_PARAMETERS, HostLink
from spa_gripper.core.model.presets import PUMP_PARAMETERS
from spa_gripper.core.parameters import NodeParameters
from spa_gripper.nodes.common import DEFAULT_NAMESPACE, handle_help, RELIABLE, run
from spa_gripper.nodes.messages import joint_state_message, pressure_message, status
from spa_gripper.nodes.parameters import declare_node
from std_msgs.msg import Float64

# The driver's limits are the pump's (one value for the driver's clip and the controllers'
# model); it needs no design.
SPEC = NodeParameters('sensor_driver', DRIVER_PARAMETERS + PUMP_PARAMETERS)
"""Every parameter of the sensor_driver node."""

TOPICS = [
    'pub joint_states (sensor_msgs/JointState, rad)',
    'pub <finger>/pressure (sensor_msgs/FluidPressure, Pa absolute)',
    'sub <finger>/pump_command (std_msgs/Float64, rad/s)',
    'pub /diagnostics (link state, frame rate, ages, error counters, device version)',
]


class SensorDriver(Node):
    """Thin node around :class:`spa_gripper.core.hardware.link.HostLink` and a pyserial port."""

    def __init__(self, **node_options: Any) -> None:
        # node_options (cli_args, use_global_arguments): one node of a composed process.
        super().__init__('sensor_driver', namespace=DEFAULT_NAMESPACE, **node_options)
        values = declare_node(self, SPEC)
        self.port_url = values['port']
        self.baudrate = values['baudrate']
        self.fingers = values['fingers']
        command_rate = values['command_rate']
        command_timeout = values['command_timeout']
        self.link_timeout = values['link_timeout']
        self.reconnect_interval = values['reconnect_interval']
        max_speed = values['pump.max_motor_speed']
        self.atmospheric = values['pump.atmospheric_pressure']
        if not self.fingers or len(set(self.fingers)) != len(self.fingers):
            raise ValueError(f'fingers must be distinct and at least one, got {self.fingers}')
        flex = [FlexCalibration(tuple(values[f'{f}.flex_coefficients'])) for f in self.fingers]
        pressure = [PressureCalibration(
            full_scale=values[f'{f}.pressure_full_scale'],
            low_fraction=values[f'{f}.pressure_low_fraction'],
            high_fraction=values[f'{f}.pressure_high_fraction']) for f in self.fingers]
        self.link = HostLink(flex, pressure, max_speed, command_timeout)
        self.port: Optional[serial.SerialBase] = None
        self.link_state = 'disconnected'
        self.reconnects = 0
        self.last_error = ''
        self.next_attempt = 0.0
        self.rejected = 0
        self._rate = (time.monotonic(), 0, 0.0)
        self.joint_pub = self.create_publisher(JointState, 'joint_states', RELIABLE)
        self.pressure_pubs = {f: self.create_publisher(FluidPressure, f'{f}/pressure', RELIABLE)
                              for f in self.fingers}
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        for i, f in enumerate(self.fingers):
            self.create_subscription(Float64, f'{f}/pump_command',
                                     lambda msg, i=i: self._on_command(i, msg),
                                     qos_profile_sensor_data)
        self.create_timer(0.002, self._poll)
        self.create_timer(1.0 / command_rate, self._send_commands)
        self.create_timer(1.0, self._diagnostics)
        self.get_logger().info(f'driver for {self.fingers} on {self.port_url} @ {self.baudrate}')

    # -- the port ------------------------------------------------------------------------
    def _connect(self, now: float) -> None:
        if now < self.next_attempt:
            return
        self.next_attempt = now + self.reconnect_interval
        try:
            self.port = serial.serial_for_url(self.port_url, baudrate=self.baudrate, timeout=0,
                                              write_timeout=0)
            self.port.reset_input_buffer()
        except (serial.SerialException, OSError, ValueError) as err:
            self._fail(f'cannot open {self.port_url}: {err}')
            return
        self.link.restart()
        self.link_state = 'connected'
        self.get_logger().info(f'opened {self.port_url}; saying HELLO')
        self._write(self.link.hello_frame())

    def _fail(self, message: str) -> None:
        if message != self.last_error:
            self.get_logger().error(message + f'; retrying every {self.reconnect_interval:g} s')
        self.last_error = message
        if self.port is not None:
            try:
                self.port.close()
            except (serial.SerialException, OSError):
                pass
            self.port = None
            self.reconnects += 1
        self.link_state = 'disconnected'

    def _write(self, data: bytes) -> None:
        if self.port is None:
            return
        try:
            self.port.write(data)
        except serial.SerialTimeoutException:
            pass  # output buffer full: the next frame supersedes this one
        except (serial.SerialException, OSError) as err:
            self._fail(f'write to {self.port_url} failed: {err}')

    # -- upstream ------------------------------------------------------------------------
    def _poll(self) -> None:
        now = time.monotonic()
        if self.port is None:
            self._connect(now)
            return
        try:
            data = self.port.read(self.port.in_waiting or 1)
        except (serial.SerialException, OSError, TypeError) as err:
            self._fail(f'read from {self.port_url} failed: {err}')
            return
        if data:
            for reading in self.link.receive(data, now):
                self._publish(reading)
        if self.link.age(now) > self.link_timeout:
            if self.link_state == 'streaming':
                self.get_logger().warning(
                    f'no SENSOR frame for {self.link_timeout:g} s: link stale, not publishing')
            self.link_state = 'stale' if self.link.last_reading is not None else 'connected'
        elif self.link_state != 'streaming':
            self.get_logger().info('SENSOR frames flowing: publishing')
            self.link_state = 'streaming'
            self.last_error = ''

    def _publish(self, reading) -> None:
        stamp = self.get_clock().now().to_msg()
        for name, gauge in zip(self.fingers, reading.pressures):
            self.pressure_pubs[name].publish(
                pressure_message(name, gauge, self.atmospheric, stamp))
        self.joint_pub.publish(joint_state_message(self.fingers, reading.angles, stamp))

    # -- downstream ----------------------------------------------------------------------
    def _on_command(self, index: int, msg: Float64) -> None:
        try:
            self.link.set_command(index, msg.data, time.monotonic())
        except ValueError as err:
            self.rejected += 1
            self.get_logger().warning(f'rejected pump command for {self.fingers[index]}: {err}',
                                      throttle_duration_sec=1.0)

    def _send_commands(self) -> None:
        if self.port is not None:
            self._write(self.link.pump_frame(time.monotonic(), self.link_timeout))

    def _diagnostics(self) -> None:
        now = time.monotonic()
        counters = self.link.decoder_counters()
        start, frames, rate = self._rate
        if now - start >= 1.0:
            rate = (counters.sensor_frames - frames) / (now - start)
            self._rate = (now, counters.sensor_frames, rate)
        level = {'streaming': DiagnosticStatus.OK, 'connected': DiagnosticStatus.WARN}.get(
            self.link_state, DiagnosticStatus.ERROR)
        age = self.link.age(now)
        values = {'link': self.link_state, 'port': self.port_url, 'frame_rate_hz': rate,
                  'last_frame_age_s': age if math.isfinite(age) else -1.0,
                  'device_version': str(self.link.version or 'unknown'),
                  'reconnects': self.reconnects, 'last_error': self.last_error,
                  'rejected_commands': self.rejected}
        values.update(vars(counters))
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status('sensor_driver: serial link', level, self.link_state, values)]
        self.diag_pub.publish(arr)

    def destroy_node(self) -> None:
        """Send zero speeds and close the port on the way out."""
        if self.port is not None:
            for i in range(self.link.fingers):
                self.link.set_command(i, 0.0, time.monotonic())
            port, self.port = self.port, None
            try:
                port.write(self.link.pump_frame(time.monotonic()))
                port.close()
            except (serial.SerialException, OSError):
                pass  # the device is gone already: its own watchdog stops the pumps
        super().destroy_node()


def main(args: Optional[List[str]] = None) -> int:
    """Run the ``sensor_driver`` node."""
    handle_help('sensor_driver', __doc__.strip().splitlines()[0], SPEC, TOPICS)
    return run(SensorDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
