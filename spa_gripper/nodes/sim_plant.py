# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``sim_plant``: the simulated gripper, in real time, with the driver's topics.

Publishes ``joint_states`` and ``<finger>/pressure`` at the sensor rate and
takes ``<finger>/pump_command`` exactly like ``sensor_driver``, so nothing
upstream can tell simulation from hardware: a non-zero command applies only while
the sample it answers (its stamp, on the plant's clock) is younger than
``command_deadline``; otherwise the motor is held at zero and the command counted.
The truth model lives in :mod:`spa_gripper.core.sim.plant`.
"""

from __future__ import annotations

from collections import deque
import math
from pathlib import Path
import time
from typing import Any, Deque, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.core.errors import ModelParameterError
from spa_gripper.core.model.presets import check_prefix, PRESET_PARAMETERS
from spa_gripper.core.parameters import NodeParameters
from spa_gripper.core.sim.objects import GraspJudge, OBJECTS
from spa_gripper.core.sim.plant import GripperPlant, SensorModel, SIM_PLANT_PARAMETERS
from spa_gripper.core.sim.timing_replay import write_timing_log
from spa_gripper.nodes.common import DEFAULT_NAMESPACE, handle_help, LATCHED, RELIABLE, run
from spa_gripper.nodes.messages import (
    joint_state_message, pressure_message, pump_command_from_message, spread,
    stamp_hardware_id, status)
from spa_gripper.nodes.parameters import declare_node, design_and_pump_of
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

SPEC = NodeParameters('sim_plant', PRESET_PARAMETERS + SIM_PLANT_PARAMETERS)
"""Every parameter of the sim_plant node."""

PLACE_MAX_ANGLE = math.radians(5.0)
"""rad: sim/place puts the object between the fingers only while both are below this."""

TRUE_FORCE_DECIMATION = 5
"""Samples per true contact force message (20 Hz at the default 100 Hz sensor rate)."""

TOPICS = [
    'pub joint_states (sensor_msgs/JointState, rad)',
    'pub <finger>/pressure (sensor_msgs/FluidPressure, Pa absolute)',
    'sub <finger>/pump_command (sensor_msgs/JointState: <finger>_pump_motor, velocity rad/s, '
    'stamp = the sample it answers; refused past command_deadline)',
    'pub /diagnostics (diagnostic_msgs/DiagnosticArray; with an object: contact forces, '
    "slide, the hold rule's outcome)",
    'srv sim/lift (std_srvs/SetBool): the arm lifts (true) or puts down (false) the object',
    'srv sim/reset (std_srvs/Trigger): fingers to rest, the object back to object_offset',
    'srv sim/place (std_srvs/SetBool): take the object away (false: e.g. to calibrate) or put '
    'it back at object_offset (true; refused unless both fingers are below 5 deg)',
    'pub sim/verdict (std_msgs/String, transient_local): the hold rule on the object: held, '
    'slipped, crushed, pushed_out, not_lifted',
    'pub sim/<finger>/contact_force (std_msgs/Float64, N, 20 Hz): the true contact force',
]


class SimPlant(Node):
    """Real-time wrapper around the core GripperPlant."""

    def __init__(self, **node_options: Any) -> None:
        # node_options (cli_args, use_global_arguments): one node of a composed process.
        super().__init__('sim_plant', namespace=DEFAULT_NAMESPACE, **node_options)
        values = declare_node(self, SPEC)
        design, pump = design_and_pump_of(values)
        seed, rate = values['seed'], values['sensor_rate']
        timeout, fingers = values['command_timeout'], values['fingers']
        object_name, offset = values['object'], values['object_offset']
        self.prefix = check_prefix(values['prefix'])
        if not fingers or len(set(fingers)) != len(fingers):
            raise ValueError(f'fingers must be distinct and at least one, got {fingers}')
        scales = list(values['static_gain_scale'])
        if scales == [1.0, 1.0] and len(fingers) != 2:
            scales = [1.0] * len(fingers)   # the default, whatever the fingers
        self.plant = GripperPlant(design, pump, fingers, seed=seed,
                                  sensor_model=SensorModel(sample_period=1.0 / rate),
                                  command_timeout=timeout,
                                  command_deadline=values['command_deadline'],
                                  static_gain_scales=scales,
                                  motor_time_constant=values['motor_time_constant'])
        self.judge: Optional[GraspJudge] = None
        self.sim_object = OBJECTS[object_name] if object_name else None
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
            self.create_subscription(JointState, f'{f}/pump_command',
                                     lambda msg, f=f: self._on_command(f, msg),
                                     qos_profile_sensor_data)
        self.create_service(SetBool, 'sim/lift', self._on_lift)
        self.create_service(Trigger, 'sim/reset', self._on_reset)
        self.create_service(SetBool, 'sim/place', self._on_place)
        self.verdict_pub = self.create_publisher(String, 'sim/verdict', LATCHED)
        self.true_force_pubs = {f: self.create_publisher(Float64, f'sim/{f}/contact_force',
                                                         RELIABLE) for f in fingers}
        self._ticks = 0
        self._verdict = ''
        self._t0 = time.monotonic()
        self._epoch = self._t0
        self._stamp_epoch = self.get_clock().now().nanoseconds
        self._last: Optional[float] = None
        # Each finger's first touch: (plant time, this process's monotonic time then).
        self._contact_walls: List[Optional[Tuple[float, float]]] = [None] * len(fingers)
        # How long after its sample each command took effect (plant time, s): the live
        # loop's latency, which the in-process simulation does not have.
        self._sampled: Optional[float] = None
        self._latencies: Deque[float] = deque(maxlen=500)
        # The schedule for timing_replay: about 30 min of two fingers at 100 Hz at most.
        self._timing_path = values['timing_log']
        self._timing: Optional[Deque[Tuple[str, str, float, float, float]]] = \
            deque(maxlen=600_000) if self._timing_path else None
        self.create_timer(1.0 / rate, self._tick)
        self.create_timer(1.0, self._diagnostics)
        truths = ', '.join(f'{n}: wn={f.truth.omega_n:.3f} rad/s zeta={f.truth.damping_ratio:.2f} '
                           f'gain={f.truth.static_gain:.3e} rad/Pa '
                           f'motor lag={1e3 * f.truth.motor_time_constant:.0f} ms'
                           for n, f in zip(fingers, self.plant.fingers))
        self.get_logger().info(f'simulating {design.name} (seed {seed}) at {rate:g} Hz; {truths}')

    def _now(self) -> float:
        return time.monotonic() - self._t0

    def _on_command(self, finger: str, msg: JointState) -> None:
        self._catch_up()
        try:
            speed, stamp = pump_command_from_message(msg, finger)
            # The sample it answers, on the plant's clock (unstamped: none, so only a zero
            # command applies).
            measured_at = math.nan if stamp is None else (stamp - self._stamp_epoch) * 1e-9
            self.plant.set_command(finger, speed, measured_at)
            self.received += 1
            if self._timing is not None:
                self._timing.append(('command', finger, self.plant.time, speed,
                                     math.nan if self._sampled is None else self._sampled))
            if self._sampled is not None:
                self._latencies.append(self.plant.time - self._sampled)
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
            self._note_contact_walls()

    def _note_contact_walls(self) -> None:
        """
        Keep each first touch on this process's monotonic clock, taken when it happened.

        Plant time plus the start's epoch drifts behind the wall after a capped catch-up
        (a stall): a touch converted so read hundreds of ms early, and the live detection
        delays (live_grasp.py) came out 0.2-0.6 s over the fast simulation's at p95 with
        the same peak forces.
        """
        wall = time.monotonic()
        for i, touched in enumerate(self.plant.contact_times):
            if touched is None:
                self._contact_walls[i] = None
            elif self._contact_walls[i] is None or self._contact_walls[i][0] != touched:
                self._contact_walls[i] = (touched, wall - (self.plant.time - touched))

    def _on_lift(self, request, response):
        if self.judge is None:
            response.success, response.message = False, 'no object in the simulation'
            return response
        self.plant.lifting = bool(request.data)
        response.success = True
        response.message = 'lifting' if request.data else 'on the table'
        return response

    def _on_reset(self, request, response):
        """Fingers to rest, the object back where ``object_offset`` puts it, a fresh verdict."""
        offset = self.get_parameter('object_offset').value
        try:
            self._catch_up()
            self.plant.reset_world(offset if self.judge is not None else None)
        except ModelParameterError as err:
            response.success, response.message = False, f'not reset: {err}'
            return response
        if self.judge is not None:
            self.judge = GraspJudge(self.judge.obj, start_offset=offset)
            self._verdict = ''   # a fresh verdict is published even when it reads the same
            self._publish_verdict()
        response.success = True
        response.message = (f'reset: fingers at rest, {self.judge.obj.name} at '
                            f'{1e3 * offset:.1f} mm' if self.judge is not None
                            else 'reset: fingers at rest')
        self.get_logger().info(response.message)
        return response

    def _on_place(self, request, response):
        """Take the object away (false) or put it back at ``object_offset`` (true)."""
        if self.sim_object is None:
            response.success, response.message = False, 'no object in the simulation'
            return response
        self._catch_up()
        if not request.data:
            self.plant.place_object(None)
            self.judge = None
            response.success = True
            response.message = f'{self.sim_object.name} taken away'
            return response
        bent = [f'{n} at {math.degrees(f.state.theta):.1f} deg'
                for n, f in zip(self.plant.names, self.plant.fingers)
                if f.state.theta > PLACE_MAX_ANGLE]
        if bent:
            response.success = False
            response.message = (f'not placed: the fingers must be open (below '
                                f'{math.degrees(PLACE_MAX_ANGLE):.0f} deg): ' + ', '.join(bent))
            return response
        offset = self.get_parameter('object_offset').value
        try:
            self.plant.place_object(self.sim_object, offset)
        except ModelParameterError as err:
            response.success, response.message = False, f'not placed: {err}'
            return response
        self.judge = GraspJudge(self.sim_object, start_offset=offset)
        self._verdict = ''
        self._publish_verdict()
        response.success = True
        response.message = f'{self.sim_object.name} placed at {1e3 * offset:.1f} mm'
        self.get_logger().info(response.message)
        return response

    def _publish_verdict(self) -> None:
        verdict = self.judge.outcome()
        if verdict != self._verdict:
            self._verdict = verdict
            self.verdict_pub.publish(String(data=verdict))

    def _tick(self) -> None:
        self._catch_up()
        if self.judge is not None:
            self.judge.update(tuple(self.plant.contact_forces), self.plant.object_offset,
                              self.plant.lifting)
            self._publish_verdict()
            self._ticks += 1
            if self._ticks % TRUE_FORCE_DECIMATION == 0:
                for name, force in zip(self.plant.names, self.plant.contact_forces):
                    self.true_force_pubs[name].publish(Float64(data=float(force)))
        # Stamped by the device clock (the plant's time), like the firmware's SENSOR frames:
        # a stalled host loses wall time the plant did not live, and data recorded from
        # these stamps keeps the simulated dynamics intact.
        stamp = Time(nanoseconds=self._stamp_epoch + int(self.plant.time * 1e9)).to_msg()
        meas = self.plant.measure()
        self._sampled = self.plant.time
        if self._timing is not None:
            self._timing.append(('sample', '', self._sampled, math.nan, math.nan))
        variance = self.plant.sensors.model.pressure_noise_std ** 2
        for name, m in zip(self.plant.names, meas):
            self.pressure_pubs[name].publish(
                pressure_message(name, m.pressure, self.atmospheric, stamp, variance,
                                 self.prefix))
        self.joint_pub.publish(joint_state_message(self.plant.names, [m.theta for m in meas],
                                                   stamp, self.prefix))

    def _diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        statuses: List[DiagnosticStatus] = []
        latency = spread(self._latencies)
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
                 'late_commands_refused': self.plant.gate.counters.late_refused,
                 'expired_commands': self.plant.gate.counters.expired,
                 'command_deadline_s': self.plant.gate.deadline,
                 'pressure_interlock_pa': self.plant.pressure_limit,
                 'pressure_interlock_trips': finger.interlock_trips,
                 'command_latency_p50_s': latency[0], 'command_latency_p99_s': latency[1],
                 'command_latency_max_s': latency[2]}))
        if self.judge is not None:
            j = self.judge
            statuses.append(status(
                f'sim_plant: object {j.obj.name}', DiagnosticStatus.OK,
                'lifted' if self.plant.lifting else 'on the table',
                {'outcome': j.outcome(), 'left_force_n': self.plant.contact_forces[0],
                 'right_force_n': self.plant.contact_forces[1], 'peak_force_n': j.peak_force,
                 'slide_m': j.max_slide, 'offset_m': self.plant.object_offset,
                 'lifting': self.plant.lifting,
                 'lift_min_force_n': j.lift_min_force if j.lift_samples else -1.0,
                 'left_contact_time': self._contact_wall(0),
                 'right_contact_time': self._contact_wall(1)}))
        arr.status = statuses
        self.diag_pub.publish(stamp_hardware_id(arr, self.get_namespace()))

    def destroy_node(self) -> None:
        """Write the timing log (if asked for) before going."""
        if self._timing is not None:
            try:
                write_timing_log(Path(self._timing_path), self._epoch, list(self._timing))
                self.get_logger().info(f'timing log: {len(self._timing)} events in '
                                       f'{self._timing_path}')
            except OSError as err:
                self.get_logger().error(f'could not write the timing log: {err}')
        super().destroy_node()

    def _contact_wall(self, index: int) -> float:
        """Finger ``index``'s first touch on this process's monotonic clock (-1 when never)."""
        noted = self._contact_walls[index]
        return -1.0 if noted is None else noted[1]


def main(args: Optional[List[str]] = None) -> int:
    """Run the ``sim_plant`` node."""
    handle_help('sim_plant', __doc__.strip().splitlines()[0], SPEC, TOPICS)
    return run(SimPlant, args)


if __name__ == '__main__':
    raise SystemExit(main())
