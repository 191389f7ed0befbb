# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``controller``: the production LQI of one finger (one process per finger).

Runs one control step per ``joint_states`` sample (the sensors clock the
loop), with the latest ``<finger>/pressure``, and publishes
``<finger>/pump_command`` (sensor_msgs/JointState: ``<finger>_pump_motor``,
velocity[0] rad/s, stamped with the sample it answers, so the plant or driver can
refuse it once that sample is older than its ``command_deadline``).  Takes a
plain setpoint on ``<finger>/setpoint`` (std_msgs/Float64, rad; a smooth move is
planned) or the coordinator's
streamed reference on ``<finger>/reference`` (trajectory_msgs/
JointTrajectoryPoint: positions[0] rad, velocities[0] rad/s,
accelerations[0] rad/s^2; or no position and effort[0] = a gauge pressure to
hold, Pa: force control).  While the coordinator's ``state`` is FAULT or
STOPPED the pump command is zero.  When measurements go stale the pump command is
zero until they return.

It reports what it does on ``<finger>/controller_state`` (std_msgs/String,
transient_local): STARTING (designing its gains, or no fresh measurement yet),
RUNNING (a pump command per fresh sample), STALE (measurements stale: pump
zero), HELD_AT_ZERO (the gripper is in FAULT or STOPPED: pump zero),
TARGET_UNREACHABLE (running, but the target lies beyond what the pressure ceiling
bends the finger to: it holds the angle it reaches, named on /diagnostics).  The
coordinator reports the gripper ready only when both controllers say RUNNING.
On shutdown (SIGINT, SIGTERM) it commands zero before it goes.

At start (and on every accepted parameter change) the robust-stability test
``||W_T T||_inf < 1`` runs for the loop as built against the W_T in
``robustness.weight_*`` (the design preset's, or what ``identify`` wrote);
``robustness.on_failure`` says whether a failing loop refuses to start or warns.
"""

from __future__ import annotations

import collections
from concurrent.futures import Future, ThreadPoolExecutor
import copy
import math
import sys
import time
from typing import Any, Deque, Dict, List, Optional, Tuple

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.core.control.finger_controller import (
    controller_config_from_values, CONTROLLER_NODE_PARAMETERS, CONTROLLER_PARAMETERS,
    ControllerConfig, FingerController)
from spa_gripper.core.control.gain_cache import robust_check_cached
from spa_gripper.core.control.retune import CalibratedDamping
from spa_gripper.core.control.robustness import (
    OnFailure, RobustCheck, ROBUSTNESS_PARAMETERS, RobustnessWeight, weight_from_parameters)
from spa_gripper.core.errors import ControllerDesignError, InvalidReferenceError
from spa_gripper.core.grasp.states import ControllerState, GripperState
from spa_gripper.core.grasp.supervision import CheckVerdict, LoopSupervisor, SampleAction
from spa_gripper.core.model.presets import check_prefix, PRESET_PARAMETERS
from spa_gripper.core.model.units import python_control
from spa_gripper.core.parameters import NodeParameters
from spa_gripper.nodes.common import (
    DEFAULT_NAMESPACE, handle_help, LATCHED, RELIABLE, run, STATE_REPEAT_PERIOD,
    WORKER_SWITCH_INTERVAL)
from spa_gripper.nodes.messages import (
    gauge_pressure, joint_angles, pump_command_message, reference_from_message, spread,
    stamp_hardware_id, state_from_message, state_message, status)
from spa_gripper.nodes.parameters import declare_node, design_and_pump_of, on_set_validator
from std_msgs.msg import Float64, String
from trajectory_msgs.msg import JointTrajectoryPoint

SPEC = NodeParameters('controller', CONTROLLER_NODE_PARAMETERS[:1] + PRESET_PARAMETERS +
                      CONTROLLER_PARAMETERS + CONTROLLER_NODE_PARAMETERS[1:] +
                      ROBUSTNESS_PARAMETERS)
"""Every parameter of the controller node."""

TOPICS = [
    'sub joint_states (sensor_msgs/JointState), <finger>/pressure (sensor_msgs/FluidPressure)',
    'sub <finger>/setpoint (std_msgs/Float64, rad)',
    'sub <finger>/reference (trajectory_msgs/JointTrajectoryPoint, rad, rad/s, rad/s^2; '
    'or no position and effort[0] = hold gauge pressure, Pa)',
    'sub state (std_msgs/String, transient_local): FAULT or STOPPED hold the pump at zero',
    'sub <finger>/calibrated_damping_ratio (std_msgs/Float64, transient_local): the '
    "coordinator's measured damping ratio; a new one sets model_damping_ratio (retunes), 0 "
    "puts back the value the node had before the coordinator's",
    'pub <finger>/pump_command (sensor_msgs/JointState: <finger>_pump_motor, velocity rad/s, '
    'header.stamp = the joint_states sample it answers)',
    'pub <finger>/controller_state (std_msgs/String, transient_local; at each change and '
    'again every 1 s): STARTING, RUNNING, STALE, HELD_AT_ZERO, TARGET_UNREACHABLE',
    'pub /diagnostics (diagnostic_msgs/DiagnosticArray)',
]


WARM_UP_AFTER_START = 5.0
"""s: a calibration this long after the node started loads python-control ahead of its retune."""


def _stale_window(values: dict) -> float:
    """Return how long without a measurement is stale: ``stale_periods`` control periods, s."""
    return values['stale_periods'] / values['control_rate']


class ControllerNode(Node):
    """Thin node around :class:`spa_gripper.core.control.finger_controller.FingerController`."""

    def __init__(self, **node_options: Any) -> None:
        # node_options (cli_args, use_global_arguments): one node of a composed process.
        super().__init__('controller', namespace=DEFAULT_NAMESPACE, **node_options)
        self.values: Dict[str, Any] = declare_node(self, SPEC.specs[:1])
        self.finger = self.values['finger']
        # Say STARTING before the (slow) gain design, so nobody takes silence for readiness.
        self.state_pub = self.create_publisher(String, f'{self.finger}/controller_state',
                                               LATCHED)
        self.state_pub.publish(state_message(ControllerState.STARTING))
        self.get_logger().info('controller state STARTING: designing the gains')
        self.values.update(declare_node(self, SPEC.specs[1:]))
        self.supervisor = LoopSupervisor(_stale_window(self.values),
                                         self._watchdog_period(self.values))
        self.design, self.pump = design_and_pump_of(self.values)
        self.weight: Optional[RobustnessWeight] = weight_from_parameters(
            self.values['robustness.weight_numerator'],
            self.values['robustness.weight_denominator'])
        if self.weight is None:
            self.get_logger().warning('no robustness.weight_* (W_T): the robust check is '
                                      'skipped; run identify to make one')
        self.on_failure = OnFailure(self.values['robustness.on_failure'])
        self.prefix = check_prefix(self.values['prefix'])
        self.robust: Optional[RobustCheck] = None
        self.planner: Optional[ThreadPoolExecutor] = None
        if self.values['plan_off_loop']:
            self.planner = ThreadPoolExecutor(max_workers=1, thread_name_prefix='planner')
            sys.setswitchinterval(WORKER_SWITCH_INTERVAL)
        # A controller the tuner thread built, for _build to take (see _take_tuning).
        self._prebuilt: Optional[Tuple[FingerController, Optional[RobustCheck]]] = None
        self.controller = self._build(self.values, None)
        self.pressure: Optional[float] = None
        self.steps = 0
        self.rejected = 0
        self.last_reject = ''
        self._rate_window = (time.monotonic(), 0)
        self.measured_rate = 0.0
        # Step-to-step intervals over the last second (the control period as executed,
        # reported in /diagnostics) and the number of times the measurements went stale.
        self._step_intervals: Deque[float] = collections.deque(
            maxlen=max(10, int(self.values['control_rate'])))
        self._last_step = -math.inf
        self.pub = self.create_publisher(JointState, f'{self.finger}/pump_command', RELIABLE)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        # The sensor-data profile (best effort, volatile), with a queue of 20 ms of samples
        # at the control rate: depth 5 dropped samples at 1000 Hz when the executor jittered.
        sensor_qos = copy.copy(qos_profile_sensor_data)
        sensor_qos.depth = max(qos_profile_sensor_data.depth,
                               math.ceil(0.02 * self.values['control_rate']))
        self.create_subscription(JointState, 'joint_states', self._on_joints, sensor_qos)
        self.create_subscription(FluidPressure, f'{self.finger}/pressure', self._on_pressure,
                                 sensor_qos)
        self.create_subscription(Float64, f'{self.finger}/setpoint', self._on_setpoint, RELIABLE)
        self.create_subscription(JointTrajectoryPoint, f'{self.finger}/reference',
                                 self._on_reference, RELIABLE)
        self.pumps_stopped = False
        self.create_subscription(String, 'state', self._on_state, LATCHED)
        # The coordinator's calibrated damping (0: none), and the node's own to put back.
        self._damping = CalibratedDamping(self.values['model_damping_ratio'])
        # A retune on it is built on this thread (a new gain design can take 2 s: importing
        # python-control, the robust check), then taken on the loop: its future.
        self._tuner = ThreadPoolExecutor(max_workers=1, thread_name_prefix='tuner')
        self._tuning: Optional[Future] = None
        self._warmed_up = False   # python-control loaded for a retune (see _on_state)
        self._started = time.monotonic()
        self.create_subscription(Float64, f'{self.finger}/calibrated_damping_ratio',
                                 self._on_calibrated_damping, LATCHED)
        self.add_on_set_parameters_callback(
            on_set_validator(self, SPEC, self.values, self._apply_parameters))
        self._watchdog = self.create_timer(self._watchdog_period(self.values), self._check_stale)
        self.create_timer(1.0, self._diagnostics)
        # The state again each second, beside the latched change: a late joiner that missed
        # the latched sample (seen live under LOCALHOST, a restarted coordinator waited for
        # 'left controller (no report yet)' for minutes while that controller's pump commands
        # reached it) hears it within a second.
        self.create_timer(STATE_REPEAT_PERIOD, self._repeat_state)
        d = self.controller.gains
        self.get_logger().info(
            f'{self.finger} finger: {self.design.name}, {self.values["control_rate"]:g} Hz, '
            f'K={d.K.round(6).tolist()}, Ki={d.Ki:.4g}, stability margin '
            f'{d.stability_margin:.4f}')

    # -- configuration ---------------------------------------------------------------
    def _design(self, config: ControllerConfig) -> Tuple[FingerController,
                                                         Optional[RobustCheck]]:
        """Build a fresh controller on ``config`` and its robust check (pure: any thread)."""
        controller = FingerController(config, self.planner)
        check = robust_check_cached(controller.gains, self.weight) if self.weight else None
        return controller, check

    def _build(self, values: Dict[str, Any],
               current: Optional[FingerController]) -> FingerController:
        """
        Build a checked controller from validated ``values``.

        With ``current`` the new one is ``current.retuned(...)``: every state carries over.
        A controller the tuner thread built for the same config is taken as it is.
        """
        config = controller_config_from_values(self.design, self.pump, values)
        prebuilt, self._prebuilt = self._prebuilt, None
        if prebuilt is not None and prebuilt[0].config == config:
            built, result = prebuilt
        else:
            built, result = self._design(config)
        controller = built if current is None else current.retuned(config, built)
        if self.weight is not None:
            if not result.passed:
                text = f'robust check {result.summary()}'
                if self.on_failure is OnFailure.REFUSE:
                    raise ControllerDesignError(
                        f'{text}; refused (robustness.on_failure = refuse): detune the weights '
                        'or re-identify W_T')
                self.get_logger().warning(f'{text}; running anyway (robustness.on_failure = '
                                          'warn)')
            else:
                self.get_logger().info(f'robust check {result.summary()}')
            self.robust = result
        return controller

    def _apply_parameters(self, candidate: Dict[str, Any], names: Tuple[str, ...]) -> None:
        """Retune on a validated change (bumpless: FingerController.retuned); raise to refuse."""
        controller = self._build(candidate, self.controller)
        rate_changed = self._watchdog_period(candidate) != self._watchdog_period(self.values)
        self.controller = controller
        self.supervisor.stale_window = _stale_window(candidate)
        self.supervisor.check_period = self._watchdog_period(candidate)
        if rate_changed:
            self._watchdog.cancel()
            self._watchdog = self.create_timer(self._watchdog_period(candidate),
                                               self._check_stale)

    # -- inputs ------------------------------------------------------------------------
    def _now(self) -> float:
        return time.monotonic()

    def _sampled_at(self, msg: JointState, received: float) -> float:
        """
        Return when the sample was taken, on the node's monotonic clock, s.

        The control law times its periods by it (a sample delivered late or in a burst
        is still one period after the last; a lost one is made up for): the stamp's age
        on the ROS clock is taken off the time it was received.  A stamp from the future
        or older than the stale window (absent, or another clock) counts as received now.
        """
        stamp = msg.header.stamp
        age = (self.get_clock().now().nanoseconds -
               (stamp.sec * 1_000_000_000 + stamp.nanosec)) * 1e-9
        return received - age if 0.0 <= age <= _stale_window(self.values) else received

    def _reject(self, what: str, err: Exception) -> None:
        self.rejected += 1
        self.last_reject = f'{what}: {err}'
        self.get_logger().warning(f'rejected {what}: {err}', throttle_duration_sec=0.5)

    def _on_setpoint(self, msg: Float64) -> None:
        try:
            self.controller.set_setpoint(msg.data, self._now())
        except InvalidReferenceError as err:
            self._reject('setpoint', err)

    def _on_calibrated_damping(self, msg: Float64) -> None:
        """
        Retune on the coordinator's measured damping ratio (a repeat changes nothing).

        The new design is built on the tuner thread; :meth:`_take_tuning` takes it on the
        loop once it is ready, so the loop never waits for it.
        """
        if self._tuning is not None:
            return   # one retune at a time; the coordinator repeats its value every second
        try:
            target = self._damping.offer(msg.data, self.values['model_damping_ratio'])
            if target is None:
                return   # in force already, or refused once (not every second)
            config = controller_config_from_values(
                self.design, self.pump, dict(self.values, model_damping_ratio=float(target)))
        except ValueError as err:
            if self._damping.pending is not None:
                self._damping.refuse()
            self._reject('calibrated_damping_ratio', err)
            return
        self._tuning = self._tuner.submit(self._design, config)

    def _take_tuning(self) -> None:
        """Take a retune the tuner thread has built: set model_damping_ratio (validated)."""
        if self._tuning is None or not self._tuning.done():
            return
        future, self._tuning = self._tuning, None
        try:
            self._prebuilt = future.result()
        except Exception as err:  # noqa: B902 - a failed design refuses, the loop runs on
            self._damping.refuse()
            self._reject('calibrated_damping_ratio', err)
            return
        target = self._prebuilt[0].config.model_damping_ratio
        result = self.set_parameters([Parameter('model_damping_ratio', Parameter.Type.DOUBLE,
                                                float(target))])[0]
        self._prebuilt = None
        if not result.successful:
            self._damping.refuse()
            self._reject('calibrated_damping_ratio', ValueError(result.reason))
            return
        value = self._damping.took()
        self.get_logger().info(
            f'model_damping_ratio {target:g} (' + ("the coordinator's calibration" if value
                                                   else 'the coordinator has none') + ')')

    def _repeat_state(self) -> None:
        self.state_pub.publish(state_message(self.supervisor.state))

    def _set_state(self, state: ControllerState, why: str) -> None:
        """Publish ``state`` on ``controller_state`` when it changes, and log why."""
        if not self.supervisor.enter(state):
            return
        self.state_pub.publish(state_message(state))
        # Two call sites: rclpy refuses one call site logging at two severities (it raised
        # inside the sample callback and took the controller down, seen live).
        if state == ControllerState.TARGET_UNREACHABLE:
            self.get_logger().warning(f'controller state {state.value}: {why}')
        else:
            self.get_logger().info(f'controller state {state.value}: {why}')

    def _command(self, speed: float, stamp: Optional[TimeMsg] = None) -> None:
        """Publish a pump command answering the sample stamped ``stamp`` (zero: any)."""
        self.pub.publish(pump_command_message(self.finger, speed, stamp))

    def _on_state(self, msg: String) -> None:
        try:
            gripper = state_from_message(GripperState, msg)
        except ValueError as err:
            self._reject('state', err)
            return
        if gripper == GripperState.CALIBRATING and not self._warmed_up and \
                time.monotonic() - self._started > WARM_UP_AFTER_START:
            # A calibration ends in a retune on its damping: load python-control now (about
            # 2 s, the most of a new design), on the tuner thread while the fingers move.
            # Not in a calibrate_on_start right after start-up (a busy machine then).
            self._warmed_up = True
            self._tuner.submit(python_control)
        stopped = gripper.pumps_stopped
        if stopped and not self.pumps_stopped:
            self.get_logger().warning(f'coordinator state {msg.data}: pump command zero')
            self._command(0.0)
        elif self.pumps_stopped and not stopped:
            self.get_logger().info(f'coordinator state {msg.data}: control running')
            self.controller.reset()
        self.pumps_stopped = stopped

    def _on_reference(self, msg: JointTrajectoryPoint) -> None:
        try:
            self.controller.follow(reference_from_message(msg), self._now())
        except InvalidReferenceError as err:
            self._reject('reference', err)

    def _on_pressure(self, msg: FluidPressure) -> None:
        try:
            self.pressure = gauge_pressure(msg, self.pump.atmospheric_pressure)
        except ValueError as err:
            self._reject('pressure', err)
            return
        self.supervisor.pressure(self._now())

    def _on_joints(self, msg: JointState) -> None:
        if self._tuning is not None:
            self._take_tuning()
        theta = joint_angles(msg, (self.finger,), self.prefix).get(self.finger)
        if theta is None:
            return  # a joint_states message without this finger
        now = self._now()
        if not math.isfinite(theta):
            self._reject('joint_states', ValueError(f'non-finite angle {theta}'))
            return
        if self.pressure is None:
            return
        verdict = self.supervisor.sample(now, self.pumps_stopped)
        if verdict.action is SampleAction.WAIT:
            return
        if verdict.resumed:
            self.get_logger().info('measurements fresh: control running')
            self._last_step = -math.inf  # the gap while stale is not a control period
            self.controller.reset()
        if verdict.action is SampleAction.HOLD_AT_ZERO:
            self._command(0.0, msg.header.stamp)
            self._set_state(ControllerState.HELD_AT_ZERO, 'the gripper holds the pumps at zero')
            return
        sampled = self._sampled_at(msg, now)
        command = self.controller.step(theta, self.pressure, sampled, late=now - sampled)
        reach = self.controller.unreachable
        self._command(command, msg.header.stamp)
        state = self.supervisor.stepped(reach is not None)
        self._set_state(state, 'gains built, measurements fresh' if reach is None else
                        self.controller.unreachable_text())
        self.steps += 1
        if math.isfinite(self._last_step):
            self._step_intervals.append(now - self._last_step)
        self._last_step = now
        start, count = self._rate_window
        if now - start >= 1.0:
            self.measured_rate = (self.steps - count) / (now - start)
            self._rate_window = (now, self.steps)

    @staticmethod
    def _watchdog_period(values: dict) -> float:
        """
        Return the stale check's period: half the stale window, s.

        Checking at every control period would wake the node as often as the sensors
        do (a third of its CPU at 100 Hz) for a decision that needs only the window.
        """
        return 0.5 * _stale_window(values)

    def _check_stale(self) -> None:
        if self._tuning is not None:   # also without samples (then no sample takes it)
            self._take_tuning()
        verdict = self.supervisor.check(self._now())
        if verdict in (CheckVerdict.FRESH, CheckVerdict.DEFERRED):
            return
        if verdict is CheckVerdict.WENT_STALE:
            self.get_logger().warning('measurements stale: pump command zero')
        self._command(0.0)
        if self.supervisor.state != ControllerState.STARTING:
            self._set_state(ControllerState.STALE, 'measurements stale: pump command zero')

    def destroy_node(self) -> None:
        """Command zero and say so before going (the context is still up: see common.run)."""
        try:
            self._command(0.0)
            self._set_state(ControllerState.HELD_AT_ZERO, 'shutting down: pump command zero')
            # Reliable subscribers (a driver, a recorder) get the zero before we vanish.
            self.pub.wait_for_all_acked(Duration(seconds=0.3))
        except Exception as err:  # noqa: B902 - a dead context must not hide the teardown
            self.get_logger().warning(f'could not send the final zero command: {err}')
        if self.planner is not None:
            self.planner.shutdown(wait=False, cancel_futures=True)
        self._tuner.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()

    def _diagnostics(self) -> None:
        c = self.controller
        watch = self.supervisor
        age = self._now() - watch.measure_time
        reach = c.unreachable
        if watch.stale:
            level, message = DiagnosticStatus.ERROR, 'measurements stale: pump stopped'
        elif reach is not None:
            level, message = DiagnosticStatus.WARN, c.unreachable_text()
        elif c.saturated:
            level, message = DiagnosticStatus.WARN, 'command saturated'
        else:
            level, message = DiagnosticStatus.OK, 'tracking'
        ref = c.reference
        x = c.estimate
        periods = spread(self._step_intervals)
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status(f'controller: {self.finger} finger', level, message, {
            'controller_state': watch.state.value,
            'measurement_age_s': age if math.isfinite(age) else -1.0,
            'loop_rate_hz': self.measured_rate, 'steps': self.steps,
            'reference_rad': ref.position, 'theta_estimate_rad': float(x[0]),
            'theta_dot_estimate_rad_s': float(x[1]), 'pressure_estimate_pa': float(x[2]),
            'integral_rad_s': c.integral, 'command_rad_s': c.last_command,
            'static_gain_ratio': c.gain_ratio,
            'model_damping_ratio': c.bending.damping_ratio,
            'motor_lag_estimate_s': c.lag_estimate.lag,
            'motor_lag_estimate_std_s': c.lag_estimate.spread,
            'feedforward_lead_s': c.feedforward_lead,
            'late_commands': c.late_commands, 'missed_periods': c.missed_periods,
            'estimation_restarts': c.estimation_restarts,
            'plans_off_loop': c.plans_off_loop, 'plan_wait_max_s': c.plan_wait,
            'plan_failures': c.plan_failures, 'last_plan_failure': c.last_plan_failure,
            'plunger_estimate_m': c.governor.plunger, 'saturated': c.saturated,
            'rejected_inputs': self.rejected, 'last_rejection': self.last_reject,
            'own_stalls': watch.own_stalls, 'stale_events': watch.stale_events,
            'unreachable': reach is not None,
            'reachable_angle_rad': reach if reach is not None else -1.0,
            'step_period_p50_s': periods[0], 'step_period_p99_s': periods[1],
            'step_period_max_s': periods[2],
            'robust_check': self.robust.summary() if self.robust else 'skipped (no W_T)',
            'robust_peak': self.robust.peak if self.robust else -1.0})]
        self.diag_pub.publish(stamp_hardware_id(arr, self.get_namespace()))


def main(args: Optional[List[str]] = None) -> int:
    """Run the ``controller`` node."""
    handle_help('controller', __doc__.strip().splitlines()[0], SPEC, TOPICS)
    return run(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
