# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``sensor_driver``: the Arduino over serial, with the same topics as ``sim_plant``.

A managed (lifecycle) node, driven through the standard lifecycle_msgs services by any
lifecycle manager, or by itself with ``autostart`` (the default): *configure* opens the
port and completes the HELLO/VERSION handshake (within ``handshake_timeout``; an absent,
silent or incompatible device fails it, with the reason in the log); *activate* forwards
the pump commands; *deactivate* holds the pumps at zero and keeps reading and publishing
the sensors; *cleanup* (and *shutdown*, and error processing) zero the pumps and close
the port.  With ``autostart`` a failed configure is tried again every
``reconnect_interval``.  While configured, a lost port (a pulled cable) is reopened with
a back-off from 50 ms up to ``reconnect_interval``; the link's state is latched on
``connection_state``.

Opens ``port`` with ``serial.serial_for_url`` (``/dev/ttyACM0``, a pty path,
``loop://``, ``socket://host:port``), converts each SENSOR frame with the
per-finger calibration and publishes ``joint_states`` and ``<finger>/pressure``
stamped from the device clock; sends the ``<finger>/pump_command`` speeds in PUMP
frames at ``command_rate``, zero for a finger whose command answers a sample older
than ``command_deadline`` or arrived longer ago than ``command_timeout``.  It says
HELLO until the device answers VERSION, and publishes nothing from (and sends only
zero speeds to) a device of another protocol version or finger count.  A device
that restarts on the open port is taken as a new session: its clock is aligned
afresh and its VERSION asked again.  Frames that arrive but cannot be published
(too old by the device clock) put the link in ``dropping``, said in the log and
on /diagnostics.  A finger whose
reading is a sensor fault (a pressure outside the sensor's output band, a flex at a
rail) is left out of what is published, so its controller goes stale.  The device's
STATUS and ERROR frames and status flags reach /diagnostics and the log.  A serial
error never ends the node: the link is marked down, nothing stale is published, and
the port is reopened every ``reconnect_interval``.
"""

from __future__ import annotations

import collections
import math
import time
from typing import Any, Deque, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, JointState
import serial
from spa_gripper.core.hardware.calibration import FlexCalibration, PressureCalibration
from spa_gripper.core.hardware.link import DRIVER_PARAMETERS, HostLink, LinkState, Reading
from spa_gripper.core.hardware.protocol import describe_flags, StatusFlag
from spa_gripper.core.model.presets import check_prefix, PREFIX_PARAMETER, PUMP_PARAMETERS
from spa_gripper.core.parameters import NodeParameters
from spa_gripper.nodes.common import DEFAULT_NAMESPACE, handle_help, LATCHED, RELIABLE, run
from spa_gripper.nodes.messages import (
    joint_state_message, pressure_message, pump_command_from_message, stamp_hardware_id,
    status)
from spa_gripper.nodes.parameters import declare_node
from std_msgs.msg import String

# The driver's limits are the pump's (one value for the driver's clip and the controllers'
# model); it needs no design.
SPEC = NodeParameters('sensor_driver', DRIVER_PARAMETERS + PUMP_PARAMETERS + (PREFIX_PARAMETER,))
"""Every parameter of the sensor_driver node."""

TOPICS = [
    'pub joint_states (sensor_msgs/JointState, rad)',
    'pub <finger>/pressure (sensor_msgs/FluidPressure, Pa absolute)',
    'sub <finger>/pump_command (sensor_msgs/JointState: <finger>_pump_motor, velocity rad/s, '
    'stamp = the sample it answers; refused past command_deadline)',
    'pub /diagnostics (link state, frame rate, ages, error counters, device version, the '
    "device's STATUS flags and counters, its last ERROR, sensor faults)",
    'pub connection_state (std_msgs/String, transient_local): the link state (disconnected, '
    'connected, streaming, dropping, rejecting, incompatible, stale)',
    'srv sensor_driver/change_state, get_state, get_available_transitions, ... '
    '(lifecycle_msgs): configure, activate, deactivate, cleanup, shutdown',
]

FIRST_BACKOFF = 0.05
"""s: the first wait before reopening a lost port; it doubles up to reconnect_interval."""

POLL_PERIOD = 0.002
"""s between reads of the port: a 100 Hz stream of SENSOR frames is read within 2 ms."""

TR = TransitionCallbackReturn


class SensorDriver(LifecycleNode):
    """Managed node around :class:`spa_gripper.core.hardware.link.HostLink` and a pyserial port."""

    def __init__(self, **node_options: Any) -> None:
        # node_options (cli_args, use_global_arguments): one node of a composed process.
        super().__init__('sensor_driver', namespace=DEFAULT_NAMESPACE, **node_options)
        values = declare_node(self, SPEC)
        self.prefix = check_prefix(values['prefix'])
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
        self.link = HostLink(flex, pressure, max_speed, command_timeout,
                             values['hello_interval'], values['command_deadline'])
        self.port: Optional[serial.SerialBase] = None
        self.handshake_timeout = values['handshake_timeout']
        self.autostart = values['autostart']
        self.configured = False      # between configure and cleanup: the port is ours
        self.forwarding = False      # active: pump commands go to the device
        self.ignored_commands = 0    # pump commands that came while not active
        self.backoff = FIRST_BACKOFF
        self.link_state = LinkState.DISCONNECTED
        self._restarts_seen = 0
        self.reconnects = 0
        self.last_error = ''
        self.next_attempt = 0.0
        self.rejected = 0
        self._frame_times: Deque[float] = collections.deque(maxlen=4096)
        self._faults: List[str] = [''] * len(self.fingers)
        self._device_error_count = 0
        self._device_flags = 0
        self._hellos_unanswered = 0
        self._configure_error = ''
        self.joint_pub = self.create_publisher(JointState, 'joint_states', RELIABLE)
        self.pressure_pubs = {f: self.create_publisher(FluidPressure, f'{f}/pressure', RELIABLE)
                              for f in self.fingers}
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        self.state_pub = self.create_publisher(String, 'connection_state', LATCHED)
        self.state_pub.publish(String(data=self.link_state.value))
        for i, f in enumerate(self.fingers):
            self.create_subscription(JointState, f'{f}/pump_command',
                                     lambda msg, i=i: self._on_command(i, msg),
                                     qos_profile_sensor_data)
        self.create_timer(POLL_PERIOD, self._poll)
        self.create_timer(1.0 / command_rate, self._send_commands)
        self.create_timer(1.0, self._diagnostics)
        self.get_logger().info(f'driver for {self.fingers} on {self.port_url} @ {self.baudrate}'
                               + (' (autostart)' if self.autostart else
                                  ': unconfigured, waiting for a lifecycle manager'))
        if self.autostart:
            self._start_up()
            self.create_timer(self.reconnect_interval, self._start_up)

    # -- the lifecycle -------------------------------------------------------------------
    def _start_up(self) -> None:
        """Autostart: configure and activate (again, while configure fails)."""
        if self.configured:
            return
        if self.trigger_configure() == TR.SUCCESS:
            self.trigger_activate()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the port and complete the HELLO/VERSION handshake."""
        now = time.monotonic()
        self.next_attempt = 0.0
        self._connect(now, quiet=True)
        deadline = now + self.handshake_timeout
        while self.port is not None and not self.link.compatible and \
                not self.link.version_problem and time.monotonic() < deadline:
            self._read(time.monotonic(), publish=False)
            time.sleep(0.005)
        problem = self.last_error if self.port is None else self.link.version_problem or (
            '' if self.link.compatible else
            f'no VERSION within handshake_timeout {self.handshake_timeout:g} s')
        if problem:
            self._close()
            self._update_state(time.monotonic())
            if problem != self._configure_error:
                self.get_logger().error(f'configure failed: {problem}')
            self._configure_error = problem
            return TR.FAILURE
        self._configure_error = ''
        self.configured = True
        self.get_logger().info(f'configured: {self.link.version} on {self.port_url}')
        return TR.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Forward the pump commands from now on."""
        self.forwarding = True
        self.get_logger().info('active: forwarding pump commands')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Hold the pumps at zero (at once) and keep reading."""
        self._stop_pumps()
        self.get_logger().info('inactive: pumps held at zero, still reading')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Zero the pumps and close the port."""
        self._release_port()
        self.get_logger().info(f'cleaned up: {self.port_url} closed')
        return TR.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Zero the pumps and close the port."""
        self._release_port()
        return TR.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Zero the pumps and close the port; back to unconfigured."""
        self._release_port()
        self.get_logger().error('error processing: pumps zeroed, port closed')
        return TR.SUCCESS

    def _stop_pumps(self) -> None:
        """Stop forwarding and send zero speeds now."""
        self.forwarding = False
        self.link.gate.zero()
        if self.port is not None:
            self._write(self.link.pump_frame(time.monotonic()))

    def _release_port(self) -> None:
        self._stop_pumps()
        self.configured = False
        self._close()
        self._update_state(time.monotonic())

    # -- the port ------------------------------------------------------------------------
    def _connect(self, now: float, quiet: bool = False) -> None:
        if now < self.next_attempt:
            return
        try:
            self.port = serial.serial_for_url(self.port_url, baudrate=self.baudrate, timeout=0,
                                              write_timeout=0)
            self.port.reset_input_buffer()
        except (serial.SerialException, OSError, ValueError) as err:
            self.port = None
            self._fail(f'cannot open {self.port_url}: {err}', quiet)
            return
        self.link.restart()
        self._hellos_unanswered = 1
        self.get_logger().info(f'opened {self.port_url}; saying HELLO')
        self._write(self.link.hello_frame(now))

    def _fail(self, message: str, quiet: bool = False) -> None:
        """Close the port after an error; reopen it after the back-off (doubling)."""
        if message != self.last_error and not quiet:
            self.get_logger().error(message + f'; retrying in {self.backoff:g} s, then up to '
                                    f'every {self.reconnect_interval:g} s')
        self.last_error = message
        if self.port is not None:
            self.reconnects += 1
        self._close()
        self.next_attempt = time.monotonic() + self.backoff
        self.backoff = min(2.0 * self.backoff, self.reconnect_interval)
        self._update_state(time.monotonic())

    def _close(self) -> None:
        if self.port is not None:
            try:
                self.port.close()
            except (serial.SerialException, OSError):
                pass
            self.port = None
        self.link.disconnect()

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
        if not self.configured:
            return
        now = time.monotonic()
        if self.port is None:
            self._connect(now)
            return
        self._read(now, publish=True)

    def _read(self, now: float, publish: bool) -> None:
        """Read what the port has, publish the readings (if asked), say HELLO when due."""
        try:
            data = self.port.read(self.port.in_waiting or 1)
        except (serial.SerialException, OSError, TypeError) as err:
            self._fail(f'read from {self.port_url} failed: {err}')
            return
        if data:
            for reading in self.link.receive(data, now, self.link_timeout):
                if publish:
                    self._frame_times.append(now)
                    self._publish(reading)
            self._device_news()
        if self.link.counters.device_restarts != self._restarts_seen:
            self._restarts_seen = self.link.counters.device_restarts
            self.get_logger().warning(
                'the device restarted (its sequence or clock went back): aligning its clock '
                'afresh, pumps at zero, saying HELLO')
            self._hellos_unanswered = 0
        if self.link.hello_due(now):
            unanswered = self._hellos_unanswered
            if unanswered <= 5 or unanswered % 10 == 0:   # the first few, then every 10th
                self.get_logger().warning(
                    f'no VERSION after {unanswered} HELLO(s): saying HELLO again (a Mega '
                    'resets when the port opens and its bootloader takes the first bytes)')
            self._hellos_unanswered += 1
            self._write(self.link.hello_frame(now))
        self._update_state(now)

    def _update_state(self, now: float) -> None:
        """Take the link state from the core; log each change once."""
        state = self.link.state(now, self.link_timeout)
        if state == self.link_state:
            return
        link = self.link
        self.state_pub.publish(String(data=state.value))
        if state == LinkState.STREAMING:
            self.get_logger().info(f'SENSOR frames flowing from {link.version}: publishing')
            self.last_error = ''
            self.backoff = FIRST_BACKOFF
        elif state == LinkState.INCOMPATIBLE:
            self.get_logger().error(f'refusing to stream: {link.version_problem} '
                                    f'({link.version}); pumps held at zero')
        elif state == LinkState.REJECTING:
            self.get_logger().error(f'frames arrive but are rejected: {link.last_rejection}'
                                    '; not publishing')
        elif state == LinkState.DROPPING:
            self.get_logger().error(
                f'SENSOR frames arrive but are {1e3 * link.last_dropped_age:.0f} ms old by the '
                f'device clock (limit {1e3 * self.link_timeout:.0f} ms): dropped, not '
                f'publishing ({link.counters.stale_dropped} dropped so far)')
        elif state == LinkState.STALE and self.link_state == LinkState.STREAMING:
            self.get_logger().warning(
                f'no SENSOR frame for {self.link_timeout:g} s: link stale, not publishing')
        elif self.link_state == LinkState.STREAMING:
            self.get_logger().warning(f'link {state.value}: not publishing')
        self.link_state = state

    def _device_news(self) -> None:
        """Log what the device said (STATUS flag changes, ERROR frames) once each."""
        link = self.link
        if link.counters.device_errors != self._device_error_count:
            self._device_error_count = link.counters.device_errors
            self.get_logger().error(f'device ERROR {link.last_device_error}',
                                    throttle_duration_sec=1.0)
        flags = link.last_reading.status if link.last_reading is not None else 0
        if flags != self._device_flags:
            if flags & ~self._device_flags:
                self.get_logger().warning(
                    f'device status: {describe_flags(flags) or "clear"}')
            self._device_flags = flags

    def _publish(self, reading: Reading) -> None:
        # Stamped when the device sampled it (its clock, aligned to ours), not when read.
        age = time.monotonic() - reading.stamp
        stamp = (self.get_clock().now() - Duration(seconds=max(age, 0.0))).to_msg()
        for i, fault in enumerate(reading.faults):
            if fault != self._faults[i]:
                if fault:
                    self.get_logger().error(f'{self.fingers[i]} finger: {fault}; not '
                                            'publishing its data')
                else:
                    self.get_logger().info(f'{self.fingers[i]} finger: sensor readings valid '
                                           'again')
                self._faults[i] = fault
        healthy = reading.healthy()
        for i in healthy:
            self.pressure_pubs[self.fingers[i]].publish(pressure_message(
                self.fingers[i], reading.pressures[i], self.atmospheric, stamp,
                prefix=self.prefix))
        if healthy:
            self.joint_pub.publish(joint_state_message(
                [self.fingers[i] for i in healthy], [reading.angles[i] for i in healthy], stamp,
                self.prefix))

    # -- downstream ----------------------------------------------------------------------
    def _on_command(self, index: int, msg: JointState) -> None:
        if not self.forwarding:
            self.ignored_commands += 1   # not active: the pumps stay at zero
            return
        now = time.monotonic()
        try:
            speed, stamp = pump_command_from_message(msg, self.fingers[index])
            # The sample it answers, on this process's monotonic clock (unstamped: none).
            measured_at = math.nan if stamp is None else \
                now - (self.get_clock().now().nanoseconds - stamp) * 1e-9
            self.link.set_command(index, speed, now, measured_at)
        except ValueError as err:
            self.rejected += 1
            self.get_logger().warning(f'rejected pump command for {self.fingers[index]}: {err}',
                                      throttle_duration_sec=1.0)

    def _send_commands(self) -> None:
        if self.port is not None:
            self._write(self.link.pump_frame(time.monotonic(), self.link_timeout))

    def _diagnostics(self) -> None:
        now = time.monotonic()
        link = self.link
        counters = link.decoder_counters()
        # Published SENSOR frames over the last second (a sliding window: no lag).
        while self._frame_times and now - self._frame_times[0] > 1.0:
            self._frame_times.popleft()
        rate = float(len(self._frame_times))
        level, message = self._verdict()
        age = link.age(now)
        device = link.device_status
        values = {'link': self.link_state.value, 'port': self.port_url, 'frame_rate_hz': rate,
                  'command_deadline_s': link.gate.deadline, 'configured': self.configured,
                  'active': self.forwarding, 'ignored_commands': self.ignored_commands,
                  'last_frame_age_s': age if math.isfinite(age) else -1.0,
                  'device_version': str(link.version) if link.version else 'unknown',
                  'version_problem': link.version_problem,
                  'device_flags': describe_flags(self._device_flags),
                  'device_last_error': str(link.last_device_error or ''),
                  'last_rejection': link.last_rejection,
                  'reconnects': self.reconnects, 'last_error': self.last_error,
                  'rejected_commands': self.rejected}
        for i, name in enumerate(self.fingers):
            values[f'{name}_sensor_fault'] = self._faults[i]
        if device is not None:
            values.update({f'device_{k}': v for k, v in vars(device).items() if k != 'flags'})
        values.update(vars(counters))
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status('sensor_driver: serial link', level, message, values)]
        self.diag_pub.publish(stamp_hardware_id(arr, self.get_namespace()))

    def _verdict(self) -> Tuple[bytes, str]:
        """Return the diagnostics level and message: the worst of link, sensors and device."""
        link, state = self.link, self.link_state
        if state == LinkState.INCOMPATIBLE:
            return DiagnosticStatus.ERROR, f'incompatible device: {link.version_problem}'
        if state == LinkState.REJECTING:
            return DiagnosticStatus.ERROR, f'frames rejected: {link.last_rejection}'
        if state == LinkState.DROPPING:
            return DiagnosticStatus.ERROR, (
                f'frames dropped as {1e3 * link.last_dropped_age:.0f} ms old by the device '
                'clock: not publishing')
        if not state.publishing:
            level = DiagnosticStatus.WARN if state == LinkState.CONNECTED else \
                DiagnosticStatus.ERROR
            waiting = ' (no VERSION yet)' if link.version is None and \
                state == LinkState.CONNECTED else ''
            return level, state.value + waiting
        faults = [f'{self.fingers[i]}: {f}' for i, f in enumerate(self._faults) if f]
        if faults:
            return DiagnosticStatus.ERROR, 'sensor fault, not publishing ' + '; '.join(faults)
        flags = self._device_flags
        if flags & (StatusFlag.WATCHDOG | StatusFlag.INTERLOCK | StatusFlag.STROKE_END |
                    StatusFlag.COMMAND_REJECTED):
            return DiagnosticStatus.WARN, f'device reports {describe_flags(flags)}'
        return DiagnosticStatus.OK, 'streaming'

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
