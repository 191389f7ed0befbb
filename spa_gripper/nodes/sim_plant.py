# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``sim_plant``: the simulated gripper, in real time, with the driver's topics.

Publishes ``joint_states`` and ``<finger>/pressure`` at the sensor rate and
takes ``<finger>/pump_command`` exactly like ``sensor_driver``, so nothing
upstream can tell simulation from hardware.  The truth model lives in
:mod:`spa_gripper.core.plant`.
"""

from __future__ import annotations

import math
import time
from typing import List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.core.plant import GripperPlant, SensorModel
from spa_gripper.nodes.common import (
    declare_design_and_pump, DEFAULT_NAMESPACE, FINGERS, handle_help, joint_name, RELIABLE,
    run, status)
from std_msgs.msg import Float64

PARAMETERS = [
    'design_preset (string, design1): preset the truth is drawn from',
    'design.* / pump.* (from the preset): overrides, e.g. via --params-file',
    'seed (int, 0): seed of the truth draw and the sensor noise',
    'sensor_rate (double, 100.0 Hz): publishing rate of the sensors',
    'command_timeout (double, 0.2 s): a pump command older than this stops the motor',
    'fingers (string array, [left, right])',
]
TOPICS = [
    'pub joint_states (sensor_msgs/JointState, rad)',
    'pub <finger>/pressure (sensor_msgs/FluidPressure, Pa absolute)',
    'sub <finger>/pump_command (std_msgs/Float64, rad/s)',
    'pub /diagnostics (diagnostic_msgs/DiagnosticArray)',
]


class SimPlant(Node):
    """Real-time wrapper around the core GripperPlant."""

    def __init__(self) -> None:
        super().__init__('sim_plant', namespace=DEFAULT_NAMESPACE)
        design, pump = declare_design_and_pump(self)
        seed = self.declare_parameter('seed', 0).value
        rate = self.declare_parameter('sensor_rate', 100.0).value
        timeout = self.declare_parameter('command_timeout', 0.2).value
        fingers = list(self.declare_parameter('fingers', list(FINGERS)).value)
        if not isinstance(seed, int) or seed < 0:
            raise ValueError(f'seed must be a non-negative integer, got {seed!r}')
        if not math.isfinite(rate) or not 1.0 <= rate <= 1000.0:
            raise ValueError(f'sensor_rate must lie in [1, 1000] Hz, got {rate}')
        if not fingers or any(f not in FINGERS for f in fingers):
            raise ValueError(f'fingers must be a subset of {list(FINGERS)}, got {fingers}')
        self.plant = GripperPlant(design, pump, fingers, seed=seed,
                                  sensor_model=SensorModel(sample_period=1.0 / rate),
                                  command_timeout=timeout)
        self.atmospheric = pump.atmospheric_pressure
        self.rejected = 0
        self.received = 0
        self.joint_pub = self.create_publisher(JointState, 'joint_states', RELIABLE)
        self.pressure_pubs = {f: self.create_publisher(FluidPressure, f'{f}/pressure', RELIABLE)
                              for f in fingers}
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        for f in fingers:
            self.create_subscription(Float64, f'{f}/pump_command',
                                     lambda msg, f=f: self._on_command(f, msg),
                                     qos_profile_sensor_data)
        self._t0 = time.monotonic()
        self._last: Optional[float] = None
        self.create_timer(1.0 / rate, self._tick)
        self.create_timer(1.0, self._diagnostics)
        truths = ', '.join(f'{n}: wn={f.truth.omega_n:.3f} rad/s zeta={f.truth.damping_ratio:.2f} '
                           f'gain={f.truth.static_gain:.3e} rad/Pa'
                           for n, f in zip(fingers, self.plant.fingers))
        self.get_logger().info(f'simulating {design.name} (seed {seed}) at {rate:g} Hz; {truths}')

    def _now(self) -> float:
        return time.monotonic() - self._t0

    def _on_command(self, finger: str, msg: Float64) -> None:
        self._catch_up()
        try:
            self.plant.set_command(finger, msg.data)
            self.received += 1
        except ValueError as err:
            self.rejected += 1
            self.get_logger().warning(f'rejected pump command: {err}',
                                      throttle_duration_sec=1.0)

    def _catch_up(self) -> None:
        """Advance the plant to wall time (monotonic)."""
        now = self._now()
        if self._last is None:
            self._last = now
            return
        elapsed = now - self._last
        if elapsed > 0.0:
            # A stalled process must not make the plant jump: cap one catch-up.
            self.plant.advance(min(elapsed, 0.1))
            self._last = now

    def _tick(self) -> None:
        self._catch_up()
        stamp = self.get_clock().now().to_msg()
        meas = self.plant.measure()
        for name, m in zip(self.plant.names, meas):
            p = FluidPressure()
            p.header.stamp = stamp
            p.header.frame_id = f'{name}_finger_link'
            p.fluid_pressure = m.pressure + self.atmospheric
            p.variance = self.plant.sensors.model.pressure_noise_std ** 2
            self.pressure_pubs[name].publish(p)
        js = JointState()
        js.header.stamp = stamp
        js.name = [joint_name(n) for n in self.plant.names]
        js.position = [m.theta for m in meas]
        self.joint_pub.publish(js)

    def _diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        statuses: List[DiagnosticStatus] = []
        for name, finger in zip(self.plant.names, self.plant.fingers):
            stale = self.plant.command_is_stale(name)
            level = DiagnosticStatus.WARN if stale else DiagnosticStatus.OK
            statuses.append(status(
                f'sim_plant: {name} finger', level,
                'no fresh pump command: motor stopped' if stale else 'running',
                {'theta_rad': finger.state.theta, 'pressure_pa_gauge': finger.pressure,
                 'plunger_m': finger.state.plunger, 'motor_speed_rad_s': finger.state.motor_speed,
                 'command_rad_s': self.plant.command(name), 'commands_received': self.received,
                 'commands_rejected': self.rejected}))
        arr.status = statuses
        self.diag_pub.publish(arr)


def main(args: Optional[List[str]] = None) -> int:
    """Run the ``sim_plant`` node."""
    handle_help('sim_plant', __doc__.strip().splitlines()[0], PARAMETERS, TOPICS)
    return run(SimPlant, args)


if __name__ == '__main__':
    raise SystemExit(main())
