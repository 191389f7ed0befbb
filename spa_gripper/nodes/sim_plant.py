# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``sim_plant``: the simulated gripper, in real time, with the driver's topics.

Publishes ``joint_states`` and ``<finger>/pressure`` at the sensor rate and
takes ``<finger>/pump_command`` exactly like ``sensor_driver``, so nothing
upstream can tell simulation from hardware.  The truth model lives in
:mod:`spa_gripper.core.sim.plant`.
"""

from __future__ import annotations

import math
import time
from typing import List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.core.sim.objects import GraspJudge, OBJECTS
from spa_gripper.core.sim.plant import GripperPlant, SensorModel
from spa_gripper.nodes.common import (
    declare_design_and_pump, DEFAULT_NAMESPACE, FINGERS, handle_help, joint_name, RELIABLE, run,
    status)
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

PARAMETERS = [
    'design_preset (string, design1): preset the truth is drawn from',
    'design.* / pump.* (from the preset): overrides, e.g. via --params-file',
    'seed (int, 0): seed of the truth draw and the sensor noise',
    'sensor_rate (double, 100.0 Hz): publishing rate of the sensors',
    'command_timeout (double, 0.2 s): a pump command older than this stops the motor',
    'fingers (string array, [left, right])',
    "object (string, ''): tomato | strawberry | egg | sponge placed between the fingers",
    'object_offset (double, 0.0 m): toward the right finger',
]
TOPICS = [
    'pub joint_states (sensor_msgs/JointState, rad)',
    'pub <finger>/pressure (sensor_msgs/FluidPressure, Pa absolute)',
    'sub <finger>/pump_command (std_msgs/Float64, rad/s)',
    'pub /diagnostics (diagnostic_msgs/DiagnosticArray; with an object: contact forces, '
    "slide, the hold rule's outcome)",
    'srv sim/lift (std_srvs/SetBool): the arm lifts (true) or puts down (false) the object',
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
        object_name = self.declare_parameter('object', '').value
        offset = self.declare_parameter('object_offset', 0.0).value
        if object_name and object_name not in OBJECTS:
            raise ValueError(f'object must be one of {sorted(OBJECTS)} or empty, '
                             f'got {object_name!r}')
        if not isinstance(seed, int) or seed < 0:
            raise ValueError(f'seed must be a non-negative integer, got {seed!r}')
        if not math.isfinite(rate) or not 1.0 <= rate <= 1000.0:
            raise ValueError(f'sensor_rate must lie in [1, 1000] Hz, got {rate}')
        if not fingers or any(f not in FINGERS for f in fingers):
            raise ValueError(f'fingers must be a subset of {list(FINGERS)}, got {fingers}')
        self.plant = GripperPlant(design, pump, fingers, seed=seed,
                                  sensor_model=SensorModel(sample_period=1.0 / rate),
                                  command_timeout=timeout)
        self.judge: Optional[GraspJudge] = None
        if object_name:
            self.plant.place_object(OBJECTS[object_name], offset)
            self.judge = GraspJudge(OBJECTS[object_name], start_offset=offset)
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
        self.create_service(SetBool, 'sim/lift', self._on_lift)
        self._t0 = time.monotonic()
        self._epoch = self._t0
        self._stamp_epoch = self.get_clock().now().nanoseconds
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
            self._epoch = time.monotonic() - self.plant.time
            self._stamp_epoch = self.get_clock().now().nanoseconds - int(self.plant.time * 1e9)
            return
        elapsed = now - self._last
        if elapsed > 0.0:
            # A stalled process must not make the plant jump: cap one catch-up.
            self.plant.advance(min(elapsed, 0.1))
            self._last = now

    def _on_lift(self, request, response):
        if self.judge is None:
            response.success, response.message = False, 'no object in the simulation'
            return response
        self.plant.lifting = bool(request.data)
        response.success = True
        response.message = 'lifting' if request.data else 'on the table'
        return response

    def _tick(self) -> None:
        self._catch_up()
        if self.judge is not None:
            self.judge.update(tuple(self.plant.contact_forces), self.plant.object_offset,
                              self.plant.lifting)
        # Stamped by the device clock (the plant's time), like the firmware's SENSOR frames:
        # a stalled host loses wall time the plant did not live, and data recorded from
        # these stamps keeps the simulated dynamics intact.
        stamp = Time(nanoseconds=self._stamp_epoch + int(self.plant.time * 1e9)).to_msg()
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
                 'commands_rejected': self.rejected,
                 'pressure_interlock_pa': self.plant.pressure_limit,
                 'pressure_interlock_trips': finger.interlock_trips}))
        if self.judge is not None:
            j = self.judge
            statuses.append(status(
                f'sim_plant: object {j.obj.name}', DiagnosticStatus.OK,
                'lifted' if self.plant.lifting else 'on the table',
                {'outcome': j.outcome(), 'left_force_n': self.plant.contact_forces[0],
                 'right_force_n': self.plant.contact_forces[1], 'peak_force_n': j.peak_force,
                 'slide_m': j.max_slide, 'lifting': self.plant.lifting,
                 'lift_min_force_n': j.lift_min_force if j.lift_samples else -1.0,
                 'left_contact_time': self._stamp(self.plant.contact_times[0]),
                 'right_contact_time': self._stamp(self.plant.contact_times[1])}))
        arr.status = statuses
        self.diag_pub.publish(arr)

    def _stamp(self, plant_time: Optional[float]) -> float:
        """Plant time to this process's monotonic clock (-1 when never)."""
        return -1.0 if plant_time is None else plant_time + self._epoch


def main(args: Optional[List[str]] = None) -> int:
    """Run the ``sim_plant`` node."""
    handle_help('sim_plant', __doc__.strip().splitlines()[0], PARAMETERS, TOPICS)
    return run(SimPlant, args)


if __name__ == '__main__':
    raise SystemExit(main())
