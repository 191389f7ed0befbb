# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``coordinator``: the arm-facing gripper API, synchronized motion and grasping.

Takes ``command`` (std_msgs/Float64, rad: both fingers in sync) and the
``grasp``, ``release``, ``stop``, ``recover`` and ``calibrate`` services
(std_srvs/Trigger; grasp, release and calibrate reply when holding / open /
calibrated or failed, or at their timeout), streams the
common reference to the controllers on ``<finger>/reference``
(trajectory_msgs/JointTrajectoryPoint: positions[0] rad, velocities[0] rad/s,
accelerations[0] rad/s^2; or, in force control, no position and effort[0] =
hold gauge pressure in Pa), and publishes ``state`` (std_msgs/String,
transient_local), ``<finger>/contact_force`` (std_msgs/Float64, N: estimated
from the bending deficit, 0 without contact) and /diagnostics.

It reports STARTING, and refuses ``command`` and ``grasp``, until both
controllers say RUNNING on ``<finger>/controller_state`` and are seen
commanding their pumps (``<finger>/pump_command``); afterwards a controller
that stops running for longer than ``controller_grace`` puts the gripper in
FAULT, and ``recover`` takes it back to IDLE once the causes are gone (or says
which remain).  A request that comes during a shorter spell (a controller STALE,
a gap in the samples) waits for it to pass, up to the grace, and then runs or is
refused; a refused topic ``command`` is published on ``refusals`` (it has no
reply), and an action goal that would be refused is rejected with the reason.
The logic lives in :mod:`spa_gripper.core.grasp.coordinator`.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
import math
import os
import sys
import threading
import time
from typing import Any, Dict, List, Optional, Tuple

from control_msgs.action import GripperCommand, ParallelGripperCommand
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.core.control.trajectory import FingerReference
from spa_gripper.core.errors import InvalidReferenceError, NotReadyYet
from spa_gripper.core.grasp.actions import (
    GoalReport, GoalStatus, GoalTracker, GripperGoal, SUCCESS_MAX_AGE)
from spa_gripper.core.grasp.calibration import load_calibration, save_gains
from spa_gripper.core.grasp.coordinator import (
    Coordinator, COORDINATOR_NODE_PARAMETERS, CoordinatorConfig)
from spa_gripper.core.grasp.pairing import PairedSample, SamplePairing
from spa_gripper.core.grasp.states import ControllerState, GripperState
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.model.presets import check_prefix, PRESET_PARAMETERS
from spa_gripper.core.parameters import field_specs, NodeParameters, values_for
from spa_gripper.nodes.common import (DEFAULT_NAMESPACE, handle_help, LATCHED, LATCHED_LIVE,
                                      RECENT, RELIABLE, run, WORKER_SWITCH_INTERVAL)
from spa_gripper.nodes.messages import (
    gauge_pressure, goal_summary, GoalAction, joint_angles, joint_name, joint_state_message,
    reference_message, stamp_hardware_id, stamp_seconds, state_from_message, state_message,
    status)
from spa_gripper.nodes.parameters import declare_node, design_and_pump_of, on_set_validator
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectoryPoint

# The grasp rules are fixed at start (the core's detectors are built from them); the
# service timeouts may change at run time.
SPEC = NodeParameters('coordinator', PRESET_PARAMETERS + COORDINATOR_NODE_PARAMETERS + tuple(
    replace(s, read_only=True) for s in field_specs(CoordinatorConfig)))
"""Every parameter of the coordinator node."""

REPEAT_PERIOD = 1.0
"""s: an unchanged reference is re-sent this often (a restarted controller gets it)."""

TOPICS = [
    'sub command (std_msgs/Float64, rad), joint_commands (sensor_msgs/JointState: a position '
    'per actuated joint, as the actions; a repeat of the last position changes nothing); '
    'services grasp, release, stop, recover, calibrate '
    '(std_srvs/Trigger); actions gripper_cmd (control_msgs/GripperCommand), '
    'parallel_gripper_cmd (control_msgs/ParallelGripperCommand)',
    'sub joint_states, <finger>/pressure, <finger>/controller_state, <finger>/pump_command',
    'pub <finger>/reference (trajectory_msgs/JointTrajectoryPoint)',
    'pub state (std_msgs/String, transient_local, liveliness automatic, lease 1 s): STARTING, '
    'IDLE, MOVING, CLOSING, HOLDING, OPENING, CALIBRATING, NO_OBJECT, FAULT, STOPPED',
    'pub <finger>/contact_force (std_msgs/Float64, N), /diagnostics',
    'pub <finger>/calibrated_damping_ratio (std_msgs/Float64, transient_local, again every '
    "1 s): the finger's damping ratio measured by calibrate (or read from calibration_file), "
    '0 without one; its controller is tuned on it',
    'pub refusals (std_msgs/String, transient local, last 10): each refused topic command and '
    'rejected action goal, with its reason',
]


class CoordinatorNode(Node):
    """Thin node around :class:`spa_gripper.core.grasp.coordinator.Coordinator`."""

    def __init__(self, **node_options: Any) -> None:
        # node_options (cli_args, use_global_arguments): one node of a composed process.
        super().__init__('coordinator', namespace=DEFAULT_NAMESPACE, **node_options)
        values = declare_node(self, SPEC)
        design, pump = design_and_pump_of(values)
        self.prefix = check_prefix(values['prefix'])
        rate = values['control_rate']
        self.grasp_timeout = values['grasp_timeout']
        self.release_timeout = values['release_timeout']
        self.calibration_timeout = values['calibration_timeout']
        self.allow_stalling = values['allow_stalling']
        self.action_timeout = values['action_timeout']
        self.parallel_sum = values['gripper_cmd_parallel']
        config = CoordinatorConfig(design, pump, **values_for(CoordinatorConfig, values))
        self.add_on_set_parameters_callback(
            on_set_validator(self, SPEC, values, self._apply_parameters))
        # The calibration's damping fit (20-40 ms a finger) runs on this thread, not the loop.
        self.fitter = ThreadPoolExecutor(max_workers=1, thread_name_prefix='damping_fit')
        sys.setswitchinterval(WORKER_SWITCH_INTERVAL)
        self.core = Coordinator(config, 1.0 / rate, self.fitter)
        self.calibration_file = values['calibration_file']
        self._calibrate_pending = values['calibrate_on_start']
        self._saved_result = None
        if self.calibration_file and os.path.exists(self.calibration_file):
            try:
                gains, damping = load_calibration(self.calibration_file, design.name)
                self.core.use_static_gains(gains)
                self.core.use_damping_ratios(damping)
                self.get_logger().info(f'static gains from {self.calibration_file}: ' + ', '.join(
                    f'{f} {k * 1e6:.2f} urad/Pa' for f, k in self.core.static_gains.items()) +
                    ''.join(f', {f} damping {z:.3f}' for f, z in damping.items()))
            except ValueError as err:
                self.get_logger().warning(f'{self.calibration_file} not used ({err}): the '
                                          "design's static gains until a calibration")
        for f in FINGERS:
            self.core.reference_listeners(f, 0)   # until the transport says otherwise
        self.period = 1.0 / rate
        # The core is shared with the service node's thread: every access holds this.
        self.changed = threading.Condition()
        self._last_refs: Dict[str, Tuple[FingerReference, float]] = {}
        self.rejected = 0
        self.last_state = None
        self.last_message = ''
        self.ref_pubs = {f: self.create_publisher(JointTrajectoryPoint, f'{f}/reference',
                                                  RELIABLE) for f in FINGERS}
        self.state_pub = self.create_publisher(String, 'state', LATCHED_LIVE)
        self.refusal_pub = self.create_publisher(String, 'refusals', RECENT)
        self.force_pubs = {f: self.create_publisher(Float64, f'{f}/contact_force', RELIABLE)
                           for f in FINGERS}
        self._last_forces: Dict[str, Tuple[float, float]] = {}
        self.damping_pubs = {f: self.create_publisher(Float64, f'{f}/calibrated_damping_ratio',
                                                      LATCHED) for f in FINGERS}
        self._last_damping: Dict[str, Tuple[float, float]] = {}
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        self.create_subscription(JointState, 'joint_states', self._on_joints,
                                 qos_profile_sensor_data)
        for f in FINGERS:
            self.create_subscription(FluidPressure, f'{f}/pressure',
                                     lambda m, f=f: self._on_pressure(f, m),
                                     qos_profile_sensor_data)
        self.create_subscription(Float64, 'command', self._on_command, RELIABLE)
        # Here, not beside grasp and release: their waiting callbacks would queue a stop.
        self.create_service(Trigger, 'stop', self._on_stop)
        self.create_service(Trigger, 'recover', self._on_recover)
        self.create_subscription(JointState, 'joint_commands', self._on_joint_commands, RELIABLE)
        self.actions: Optional['CoordinatorActions'] = None   # set by the actions helper
        self._joint_goal: Optional[float] = None    # the last joint_commands position started
        for f in FINGERS:
            self.create_subscription(String, f'{f}/controller_state',
                                     lambda m, f=f: self._on_controller_state(f, m), LATCHED)
            self.create_subscription(JointState, f'{f}/pump_command',
                                     lambda m, f=f: self._on_pump_command(f),
                                     qos_profile_sensor_data)
        # Each angle with the pressure of its own sample (stamp), whichever topic is read first.
        self.pairing = SamplePairing(FINGERS)
        self.create_timer(self.period, self._tick)
        self.create_timer(1.0, self._diagnostics)
        self._publish_state()
        self.get_logger().info(f'coordinator up ({design.name}), state {self.core.state}')

    def destroy_node(self) -> None:
        """Drop a damping fit under way (the calibration it belonged to is over)."""
        self.fitter.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()

    def _apply_parameters(self, candidate: dict, names: tuple) -> None:
        """Take new service timeouts (the only parameters that change at run time)."""
        with self.changed:
            self.grasp_timeout = candidate['grasp_timeout']
            self.release_timeout = candidate['release_timeout']
            self.calibration_timeout = candidate['calibration_timeout']
            self.allow_stalling = candidate['allow_stalling']
            self.action_timeout = candidate['action_timeout']

    # -- inputs --------------------------------------------------------------------------
    def _on_pressure(self, finger: str, msg: FluidPressure) -> None:
        try:
            pressure = gauge_pressure(msg, self.core.config.pump.atmospheric_pressure)
        except ValueError:
            return  # an invalid reading is no measurement; the controllers count them
        self._measure(self.pairing.pressure(finger, pressure, stamp_seconds(msg)))

    def _on_joints(self, msg: JointState) -> None:
        sampled = stamp_seconds(msg)
        for f, theta in joint_angles(msg, FINGERS, self.prefix).items():
            if math.isfinite(theta):
                self._measure(self.pairing.angle(f, theta, sampled))

    def _measure(self, samples: List[PairedSample]) -> None:
        """Give the core each angle with the pressure of its own sample (SamplePairing)."""
        now = time.monotonic()
        for s in samples:
            with self.changed:
                self.core.measure(s.finger, s.theta, s.pressure, now, s.stamp)

    def _on_controller_state(self, finger: str, msg: String) -> None:
        try:
            state = state_from_message(ControllerState, msg)
        except ValueError as err:
            self.get_logger().warning(f'{finger} controller_state ignored: {err}')
            return
        with self.changed:
            self.core.controller_report(finger, state, time.monotonic())

    def _on_pump_command(self, finger: str) -> None:
        # Only the fact matters: the controller is alive and acting on samples.
        with self.changed:   # every access to the core holds the lock (services, actions)
            self.core.controller_output(finger, time.monotonic())

    def _on_stop(self, request, response):
        with self.changed:
            self.core.stop(time.monotonic())
            response.success, response.message = True, self.core.message
            self.changed.notify_all()
        return response

    def _on_recover(self, request, response):
        with self.changed:
            try:
                self.core.recover(time.monotonic())
                response.success, response.message = True, self.core.message
            except InvalidReferenceError as err:
                response.success, response.message = False, str(err)
            self.changed.notify_all()
        return response

    def _on_command(self, msg: Float64) -> None:
        # A short spell (a controller STALE, a sample gap) defers the command: the loop
        # starts it once the spell passes, or refuses it then (core.refusals).
        try:
            with self.changed:
                self.core.command(msg.data, time.monotonic(), wait=True)
        except InvalidReferenceError as err:
            self._refuse(msg.data, str(err))

    def _on_joint_commands(self, msg: JointState) -> None:
        """
        Take a position per actuated joint (topic_based_ros2_control) as an action goal.

        Such an interface repeats its command every cycle, so only a new position (beyond
        the goal tolerance from the last one started) starts a goal; a refused one is
        published on ``refusals`` and tried again when it comes again.
        """
        joints = [joint_name(f, self.prefix) for f in FINGERS]
        try:
            goal = GripperGoal.from_joint_command(
                msg.name, msg.position, msg.effort, joints, self.core.config.design.max_angle,
                self.core.config.goal_tolerance)
        except InvalidReferenceError as err:
            self._refuse_joints(msg, str(err))
            return
        if self._joint_goal is not None and \
                abs(goal.position - self._joint_goal) <= self.core.config.goal_tolerance:
            return
        with self.changed:
            try:
                GoalTracker(goal, self.core, time.monotonic(), self.action_timeout,
                            self.allow_stalling)
            except InvalidReferenceError as err:   # not ready (NotReadyYet too): next time
                self._joint_goal = None
                self._refuse_joints(msg, str(err))
                return
            self._joint_goal = goal.position
            if self.actions is not None and self.actions.active is not None:
                self.actions.active.preempt()
            self.changed.notify_all()
        self.get_logger().info(f'joint_commands goal: {math.degrees(goal.position):.1f} deg, '
                               f'max effort {goal.max_effort:g} N')

    def _refuse_joints(self, msg: JointState, reason: str) -> None:
        self.rejected += 1
        self.get_logger().warning(f'rejected joint_commands: {reason}', throttle_duration_sec=1.0)
        positions = ', '.join(repr(float(v)) for v in msg.position)
        self.refusal_pub.publish(String(data=f'joint_commands name=[{", ".join(msg.name)}] '
                                             f'position=[{positions}] refused: {reason}'))

    def _refuse(self, angle: float, reason: str) -> None:
        """Log a refused topic command and publish it on ``refusals`` (it has no reply)."""
        self.rejected += 1
        self.get_logger().warning(f'rejected command: {reason}')
        self.refusal_pub.publish(String(data=f'command {angle!r} rad refused: {reason}'))

    def start_when_ready(self, start, what: str):
        """
        Call ``start(now)`` under the lock; through a short spell, wait and try again.

        Call with ``self.changed`` held.  A spell within the grace (NotReadyYet) is waited
        out on the loop's notifications up to its ``until``; then the refusal stands.
        """
        while True:
            try:
                return start(time.monotonic())
            except NotReadyYet as err:
                left = err.until - time.monotonic()
                if left <= 0.0:
                    raise
                self.get_logger().info(f'{what} waits up to {left:.2f} s: {err}',
                                       throttle_duration_sec=1.0)
                self.changed.wait(timeout=min(left, 0.05))

    # -- services ------------------------------------------------------------------------
    # -- the loop ------------------------------------------------------------------------
    def _tick(self) -> None:
        """Run one control period: step the core, stream the references, wake the services."""
        with self.changed:
            now = time.monotonic()
            if self.core.state == GripperState.STARTING:
                # Ready needs each controller matched to its reference (a graph query: only
                # while starting).
                for f in FINGERS:
                    self.core.reference_listeners(f, self.ref_pubs[f].get_subscription_count())
            refs = self.core.step(now)
            if self._calibrate_pending and self.core.state == GripperState.IDLE:
                # Before IDLE is ever published: an arm program that waits for IDLE gets a
                # calibrated gripper (STARTING, CALIBRATING, then IDLE).
                self._calibrate_pending = False
                try:
                    self.core.calibrate(now)
                except InvalidReferenceError as err:
                    self.get_logger().warning(f'calibrate_on_start refused: {err}')
            self._keep_calibration()
            while self.core.refusals:
                self._refuse(*self.core.refusals.popleft())
            self._stream(refs, now)
            self._publish_forces(now)
            self._publish_damping(now)
            self._publish_state()
            self.changed.notify_all()

    def _keep_calibration(self) -> None:
        """Log a calibration's verdict once, and write accepted gains to the file."""
        result = self.core.calibration_result
        if result is None or result is self._saved_result or \
                self.core.state == GripperState.CALIBRATING:
            return
        self._saved_result = result
        log = self.get_logger()
        if result.detail:
            log.info(f'calibration levels: {result.detail}')
        if not result.accepted:
            log.warning(self.core.message)
            return
        log.info(self.core.message)
        if self.calibration_file:
            try:
                save_gains(self.calibration_file, self.core.config.design.name, result.gains,
                           result.damping_ratios)
            except OSError as err:
                log.error(f'calibrated gains not saved to {self.calibration_file}: {err}')

    def _publish_forces(self, now: float) -> None:
        """Publish each finger's contact-force estimate (an unchanged one once a second)."""
        for f in FINGERS:
            force = round(self.core.contact_force(f), 3)
            last = self._last_forces.get(f)
            if last is not None and last[0] == force and now - last[1] < REPEAT_PERIOD:
                continue
            self.force_pubs[f].publish(Float64(data=force))
            self._last_forces[f] = (force, now)

    def _publish_damping(self, now: float) -> None:
        """Publish each finger's measured damping ratio (0: none) at a change and each second."""
        for f in FINGERS:
            zeta = self.core.damping_ratios.get(f, 0.0)
            last = self._last_damping.get(f)
            if last is not None and last[0] == zeta and now - last[1] < REPEAT_PERIOD:
                continue
            self.damping_pubs[f].publish(Float64(data=float(zeta)))
            self._last_damping[f] = (zeta, now)

    def _stream(self, refs: dict, now: float) -> None:
        """Publish each finger's reference (an unchanged one once a second)."""
        for f, ref in refs.items():
            last = self._last_refs.get(f)
            # A reference that did not change is re-sent once a second, not every period
            # (at rest that halves the controllers' wake-ups); a changing one every period.
            if last is not None and last[0] == ref and now - last[1] < REPEAT_PERIOD:
                continue
            self.ref_pubs[f].publish(reference_message(ref))
            self._last_refs[f] = (ref, now)

    def _publish_state(self) -> None:
        state = self.core.state
        if state == GripperState.STARTING and self.core.message != self.last_message:
            # Not ready yet: say what it is waiting for, each time that changes.
            self.last_message = self.core.message
            self.get_logger().info(f'state STARTING: {self.core.message}')
        if state != self.last_state:
            self.last_state = state
            self.state_pub.publish(state_message(state))
            text = f'state {state.value}: {self.core.message}'
            # rclpy fixes a call site's severity: one call site per severity.
            if state == GripperState.FAULT:
                self.get_logger().error(text)
            else:
                self.get_logger().info(text)

    def _diagnostics(self) -> None:
        with self.changed:   # a consistent snapshot: the services' threads write the core too
            arr = self._diagnostics_snapshot()
        self.diag_pub.publish(stamp_hardware_id(arr, self.get_namespace()))

    def _diagnostics_snapshot(self) -> DiagnosticArray:
        c = self.core
        if c.state == GripperState.FAULT:
            level = DiagnosticStatus.ERROR
        elif c.state == GripperState.STARTING:
            level = DiagnosticStatus.WARN
        else:
            level = DiagnosticStatus.OK
        values = {'state': c.state.value,
                  'measurements_fresh': c.measurements_fresh(time.monotonic()),
                  'sync_error_rad': c.sync_error,
                  'peak_sync_error_rad': c.peak_sync_error, 'rejected_commands': self.rejected,
                  # Angles read before their own sample's pressure (waited for it), and
                  # those whose pressure never came (lost, or a source stamping apart).
                  'angles_waited_for_pressure': self.pairing.waited,
                  'angles_without_own_pressure': self.pairing.unmatched,
                  'loop_stalls': c.stalls, 'longest_stall_s': c.longest_stall}
        for f, w in c.watch.items():
            values[f'{f}_contact'] = w.contact
            values[f'{f}_contact_time'] = w.contact_time if w.contact_time is not None else -1.0
            values[f'{f}_contact_declared_time'] = \
                w.contact_declared if w.contact_declared is not None else -1.0
            values[f'{f}_contact_angle_rad'] = w.contact_angle if w.contact_angle else -1.0
            values[f'{f}_contact_force_n'] = c.contact_force(f)
            values[f'{f}_deficit_rad'] = c.detectors[f].deficit
            values[f'{f}_static_gain_rad_per_pa'] = c.detectors[f].static_gain
            values[f'{f}_calibrated'] = c.detectors[f].calibrated
            values[f'{f}_damping_ratio'] = c.damping_ratios.get(f, 0.0)
            reported = c.health.fingers[f].controller
            values[f'{f}_controller'] = reported.value if reported else 'none'
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status('coordinator', level, c.message, values)]
        return arr


class CoordinatorServices(Node):
    """
    The grasp, release and calibrate services, on a node and an executor thread of their own.

    They answer when the operation is over, so their callbacks wait; waiting in the
    control node's executor would stall its measurements and loop, and rclpy's
    MultiThreadedExecutor costs most of a core.  Two single-threaded executors, one per
    node, cost little; they share the core under one lock.  ``stop`` and ``recover``
    answer at once and live on the control node: here a waiting grasp would hold a stop
    back until it ended.
    """

    def __init__(self, control: CoordinatorNode) -> None:
        super().__init__('coordinator_services', namespace=control.get_namespace(),
                         context=control.context)
        self.control = control
        self.create_service(Trigger, 'grasp', self._grasp)
        self.create_service(Trigger, 'release', self._release)
        self.create_service(Trigger, 'calibrate', self._calibrate)

    def _run_until_done(self, start, busy: tuple, timeout: float, response):
        """Start an operation and answer when it has left ``busy`` (or at the timeout)."""
        control = self.control
        with control.changed:
            try:
                control.start_when_ready(start, 'the request')
            except InvalidReferenceError as err:
                response.success, response.message = False, str(err)
                return response
            deadline = time.monotonic() + timeout

            def pending() -> Optional[Tuple[str, float]]:
                # Still busy; or done, but the answer stands on fresh measurements only (as
                # a goal's verdict does).
                state = control.core.state
                if state in busy:
                    return f'in {state}', 0.1          # a state change notifies
                if state != GripperState.FAULT and \
                        not control.core.measured_within(time.monotonic(), SUCCESS_MAX_AGE):
                    return f'waiting for fresh measurements in {state}', 0.02
                return None
            while (waiting := pending()) is not None:
                why, period = waiting
                left = deadline - time.monotonic()
                if left <= 0.0:
                    response.success = False
                    response.message = f'timed out after {timeout:g} s {why}'
                    return response
                control.changed.wait(timeout=min(left, period))
            outcome = control.core.outcome
            ok, message = (outcome.success, outcome.text()) if outcome else \
                (False, control.core.message)
            response.success = ok
            response.message = f'{control.core.state.value}: {message}'
        return response

    def _grasp(self, request, response):
        c = self.control
        return self._run_until_done(c.core.grasp, (GripperState.CLOSING,), c.grasp_timeout,
                                    response)

    def _release(self, request, response):
        c = self.control
        return self._run_until_done(c.core.release, (GripperState.OPENING,), c.release_timeout,
                                    response)

    def _calibrate(self, request, response):
        c = self.control
        with c.changed:
            before = c.core.calibration_result
        response = self._run_until_done(c.core.calibrate, (GripperState.CALIBRATING,),
                                        c.calibration_timeout, response)
        with c.changed:
            result = c.core.calibration_result
            if response.success and (result is before or not result.accepted):
                # Ended by something else (a stop, a command): no gains were measured.
                response.success = False
                response.message = f'calibration did not finish: {response.message}'
        return response


class CoordinatorActions(Node):
    """
    The standard gripper actions: ``gripper_cmd`` and ``parallel_gripper_cmd``.

    control_msgs/action/GripperCommand and ParallelGripperCommand with the semantics of
    :mod:`spa_gripper.core.grasp.actions`.  An execute callback waits for its goal's
    verdict while the control node's loop runs the coordinator, and a newer goal or a
    cancel must get through meanwhile: this node alone spins on a MultiThreadedExecutor
    (idle, it only waits on its action entities; the 100 Hz loop stays single-threaded).
    """

    EXECUTOR = MultiThreadedExecutor
    FEEDBACK_PERIOD = 0.05
    """s: feedback at 20 Hz."""

    def __init__(self, control: CoordinatorNode) -> None:
        super().__init__('coordinator_actions', namespace=control.get_namespace(),
                         context=control.context)
        self.control = control
        control.actions = self
        self.joints = [joint_name(f, control.prefix) for f in FINGERS]
        self.active: Optional[GoalTracker] = None
        group = ReentrantCallbackGroup()
        self.servers = [
            ActionServer(self, GripperCommand, GoalAction.GRIPPER.value,
                         execute_callback=lambda g: self._execute(g, GoalAction.GRIPPER),
                         goal_callback=lambda r: self._on_goal(r, GoalAction.GRIPPER),
                         cancel_callback=lambda g: CancelResponse.ACCEPT,
                         callback_group=group),
            ActionServer(self, ParallelGripperCommand, GoalAction.PARALLEL.value,
                         execute_callback=lambda g: self._execute(g, GoalAction.PARALLEL),
                         goal_callback=lambda r: self._on_goal(r, GoalAction.PARALLEL),
                         cancel_callback=lambda g: CancelResponse.ACCEPT,
                         callback_group=group)]

    def _goal(self, request, action: GoalAction) -> GripperGoal:
        c = self.control
        max_angle = c.core.config.design.max_angle
        if action is GoalAction.GRIPPER:
            return GripperGoal.from_gripper_command(
                request.command.position, request.command.max_effort, max_angle,
                c.parallel_sum)
        command = request.command
        return GripperGoal.from_joint_command(
            command.name, command.position, command.effort, self.joints, max_angle,
            c.core.config.goal_tolerance)

    def _on_goal(self, request, action: GoalAction) -> GoalResponse:
        """Refuse invalid goals and any goal while the gripper is not ready, saying why."""
        try:
            goal = self._goal(request, action)
        except InvalidReferenceError as err:
            return self._reject(request, action, str(err))
        with self.control.changed:
            why = self.control.core.readiness(time.monotonic())
        if why:
            return self._reject(request, action, why)
        self.get_logger().info(f'{action} goal accepted: {math.degrees(goal.position):.1f} deg, '
                               f'max effort {goal.max_effort:g} N')
        return GoalResponse.ACCEPT

    def _reject(self, request, action: GoalAction, reason: str) -> GoalResponse:
        """Log a refused goal and publish it on ``refusals`` (the action's reply has no text)."""
        self.get_logger().warning(f'{action} goal rejected: {reason}')
        self.control.refusal_pub.publish(String(data=f'{goal_summary(request, action)} refused: '
                                                     f'{reason}'))
        return GoalResponse.REJECT

    def _execute(self, goal_handle, action: GoalAction):
        c = self.control
        goal = self._goal(goal_handle.request, action)
        with c.changed:
            if self.active is not None:
                self.active.preempt()
            try:
                tracker = c.start_when_ready(
                    lambda now: GoalTracker(goal, c.core, now, c.action_timeout,
                                            c.allow_stalling), f'the {action} goal')
            except InvalidReferenceError as err:
                goal_handle.abort()
                return self._result(action, None, str(err))
            self.active = tracker
            c.changed.notify_all()
            next_feedback = 0.0
            while True:
                now = time.monotonic()
                if goal_handle.is_cancel_requested:
                    report = tracker.cancel(now)
                else:
                    report = tracker.poll(now)
                if report is not None:
                    break
                if now >= next_feedback:
                    goal_handle.publish_feedback(
                        self._feedback(action, tracker.report(GoalStatus.ACTIVE)))
                    next_feedback = now + self.FEEDBACK_PERIOD
                c.changed.wait(timeout=self.FEEDBACK_PERIOD)
            if self.active is tracker:
                self.active = None
        {GoalStatus.SUCCEEDED: goal_handle.succeed, GoalStatus.CANCELED: goal_handle.canceled}.get(
            report.status, goal_handle.abort)()
        self.get_logger().info(f'{action} goal {report.status.value}: {report.message}')
        return self._result(action, report)

    def _state(self, report: GoalReport) -> JointState:
        return joint_state_message(FINGERS, report.angles, prefix=self.control.prefix) \
            if report is not None else \
            JointState()

    def _feedback(self, action: GoalAction, report: GoalReport):
        if action is GoalAction.GRIPPER:
            return GripperCommand.Feedback(position=self._position(report), effort=report.effort,
                                           stalled=report.stalled,
                                           reached_goal=report.reached_goal)
        state = self._state(report)
        state.effort = [float(f) for f in report.forces]
        return ParallelGripperCommand.Feedback(state=state)

    def _position(self, report: GoalReport) -> float:
        return report.position * (2.0 if self.control.parallel_sum else 1.0)

    def _result(self, action: GoalAction, report: Optional[GoalReport], message: str = ''):
        if action is GoalAction.GRIPPER:
            if report is None:
                return GripperCommand.Result()
            return GripperCommand.Result(position=self._position(report), effort=report.effort,
                                         stalled=report.stalled,
                                         reached_goal=report.reached_goal)
        state = self._state(report)
        if report is None:
            return ParallelGripperCommand.Result(state=state)
        state.effort = [float(f) for f in report.forces]
        return ParallelGripperCommand.Result(state=state, stalled=report.stalled,
                                             reached_goal=report.reached_goal)


def main(args: Optional[List[str]] = None) -> int:
    """Run the ``coordinator`` (init, spin in try, destroy and try_shutdown in finally)."""
    handle_help('coordinator', __doc__.strip().splitlines()[0], SPEC, TOPICS)
    return run(CoordinatorNode, args, helpers=helper_nodes)


def helper_nodes(control: CoordinatorNode) -> List[Node]:
    """Return the coordinator's service and action nodes (each spun on an executor of its own)."""
    return [CoordinatorServices(control), CoordinatorActions(control)]


if __name__ == '__main__':
    raise SystemExit(main())
