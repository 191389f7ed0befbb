# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``record``: run open-loop pressure-step experiments on one finger and log them.

Works on a running gripper, simulated (``sim_plant``) or real (``sensor_driver``):
it drives ``<finger>/pump_command`` itself with a pressure servo (the paper's
open-loop step), so the finger's controller must not be running; ``record``
refuses to start while another node publishes that topic.  Each run is written as
CSV (``<output_dir>/<run_prefix>N.csv``) and, with ``write_bag``, as a rosbag2 bag of
the same samples (``<output_dir>/<prefix>N_bag``), both ready for ``identify``.
Exits 0 when every run is recorded, 1 on a refusal or a safety abort.
"""

from __future__ import annotations

from pathlib import Path
import shutil
from typing import Any, List, Optional

from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.core.control.finger_controller import ControllerConfig
from spa_gripper.core.identification.bags import align_streams, write_bag
from spa_gripper.core.identification.records import save_csv
from spa_gripper.core.identification.step_protocol import (
    ABORTED, DONE, RECORD_PARAMETERS, StepProtocol, StepProtocolConfig, VENTED_PRESSURE)
from spa_gripper.core.identification.synthetic import default_step_duration, default_step_pressure
from spa_gripper.core.model.presets import check_prefix, PRESET_PARAMETERS
from spa_gripper.core.parameters import NodeParameters
from spa_gripper.nodes.common import DEFAULT_NAMESPACE, handle_help, RELIABLE, run
from spa_gripper.nodes.messages import gauge_pressure, joint_angles, pump_command_message
from spa_gripper.nodes.parameters import declare_node, design_and_pump_of

SPEC = NodeParameters('record', RECORD_PARAMETERS[:1] + PRESET_PARAMETERS + RECORD_PARAMETERS[1:])
"""Every parameter of the record node."""

TOPICS = [
    'sub joint_states (sensor_msgs/JointState), <finger>/pressure (sensor_msgs/FluidPressure)',
    'pub <finger>/pump_command (sensor_msgs/JointState, rad/s, stamped with the sample it '
    'answers): only when no one else publishes it',
]

VENT_TIMEOUT = 5.0
"""s: the longest the tool vents before it leaves the pump stopped."""

DISCOVERY_TIME = 1.0
"""s: how long to listen for other pump_command publishers before taking the pump."""

PROGRESS_PERIOD = 5.0
"""s: how often a progress line is logged while the runs are recorded."""


class RecordNode(Node):
    """Moves messages between the topics and the core's step protocol (``StepProtocol``)."""

    def __init__(self, **node_options: Any) -> None:
        # node_options (cli_args, use_global_arguments): one node of a composed process.
        super().__init__('record', namespace=DEFAULT_NAMESPACE, **node_options)
        values = declare_node(self, SPEC)
        self.finger = values['finger']
        self.prefix = check_prefix(values['prefix'])
        self.design, self.pump = design_and_pump_of(values)
        step, settle = values['step_pressure'], values['settle_time']
        duration = values['step_duration']
        natural_frequency = self.design.identified_natural_frequency
        config = StepProtocolConfig(
            step_pressure=step if step > 0.0 else default_step_pressure(self.design),
            pre_time=values['pre_time'],
            step_duration=duration if duration > 0.0 else default_step_duration(self.design),
            rest_time=values['rest_time'],
            settle_time=settle if settle > 0.0 else 5.0 / (
                self.design.damping_ratio * natural_frequency),
            repeats=values['repeats'])
        self.output_dir = Path(values['output_dir'])
        self.run_prefix = values['run_prefix']
        self.write_bag = values['write_bag']
        self.wait_timeout = values['wait_timeout']
        self.protocol = StepProtocol(config, ControllerConfig(self.design, self.pump),
                                     self.pump.atmospheric_pressure, self.run_prefix)
        self.topic = f'{self.finger}/pump_command'
        self.pressure: Optional[float] = None
        self.first_measurement: Optional[float] = None
        self.started = self._now()
        self.pub = None
        self.vent_start: Optional[float] = None
        self.done = False
        self.exit_code = 1   # until every run is recorded (an interrupted run fails)
        self.create_subscription(JointState, 'joint_states', self._on_joints,
                                 qos_profile_sensor_data)
        self.create_subscription(FluidPressure, f'{self.finger}/pressure', self._on_pressure,
                                 qos_profile_sensor_data)
        self.create_timer(0.1, self._supervise)
        self.get_logger().info(
            f'{self.finger} finger: {config.repeats} run(s) of a {config.step_pressure / 1e3:.1f} '
            f'kPa step, {config.pre_time:g} s + {config.step_duration:g} s, into '
            f'{self.output_dir}')

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _fail(self, message: str) -> None:
        self.get_logger().error(message)
        if self.pub is not None:
            self.pub.publish(pump_command_message(self.finger, 0.0, None))
        self.exit_code = 1
        self.done = True

    def _supervise(self) -> None:
        if self.done:
            return
        now = self._now()
        if self.first_measurement is None:
            if now - self.started > self.wait_timeout:
                self._fail(f'no joint_states/{self.finger}/pressure within '
                           f'{self.wait_timeout:g} s: is sim_plant or sensor_driver running?')
            return
        others = self.count_publishers(self.topic) - (1 if self.pub is not None else 0)
        if others > 0:
            self._fail(f'{others} other publisher(s) on {self.topic}: stop the {self.finger} '
                       'controller first (the experiment drives the pump open loop)')
            return
        if self.pub is None and now - self.first_measurement >= DISCOVERY_TIME:
            self.pub = self.create_publisher(JointState, self.topic, RELIABLE)
            self.get_logger().info(f'taking {self.topic}: experiment starts')
        elif self.pub is not None and self.vent_start is None:
            # A progress line: a whole record lasts minutes.
            self.get_logger().info(
                f'{self.protocol.message} ({now - self.first_measurement:.0f} s in)',
                throttle_duration_sec=PROGRESS_PERIOD)

    def _on_pressure(self, msg: FluidPressure) -> None:
        try:
            self.pressure = gauge_pressure(msg, self.pump.atmospheric_pressure)
        except ValueError:
            pass  # an invalid reading is no measurement

    def _on_joints(self, msg: JointState) -> None:
        if self.done or self.pressure is None:
            return
        theta = joint_angles(msg, (self.finger,), self.prefix).get(self.finger)
        if theta is None:
            return
        if self.first_measurement is None:
            self.first_measurement = self._now()
        if self.pub is None:
            return
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        command = self.protocol.sample(stamp, theta, self.pressure)
        self.pub.publish(pump_command_message(self.finger, command, msg.header.stamp))
        if self.protocol.phase not in (DONE, ABORTED):
            return
        if self.vent_start is None:
            # Write the files once, then vent the finger to ambient before leaving.
            self.vent_start = self._now()
            self._save()
            self.get_logger().info(f'{self.protocol.message}; venting')
        if self.pressure < VENTED_PRESSURE or self._now() - self.vent_start > VENT_TIMEOUT:
            self.pub.publish(pump_command_message(self.finger, 0.0, None))
            if self.protocol.phase == ABORTED:
                self._fail(f'experiment {self.protocol.message}')
            else:
                self.exit_code = 0
                self.done = True

    def destroy_node(self) -> None:
        """Leave the pump stopped, then destroy the node."""
        if self.pub is not None:
            self.pub.publish(pump_command_message(self.finger, 0.0, None))
        super().destroy_node()

    def _save(self) -> None:
        for record in self.protocol.finished:
            experiment = align_streams(record.name, record.joints, record.pressures,
                                       record.commands, self.pump.atmospheric_pressure)
            path = save_csv(experiment, self.output_dir / f'{record.name}.csv')
            self.get_logger().info(f'wrote {path} ({experiment.time.size} samples)')
            if self.write_bag:
                bag = self.output_dir / f'{record.name}_bag'
                if bag.exists():
                    shutil.rmtree(bag)
                write_bag(bag, self.finger, record.joints, record.pressures, record.commands,
                          namespace=self.get_namespace())
                self.get_logger().info(f'wrote {bag}')


def main(args: Optional[List[str]] = None) -> int:
    """Run the ``record`` node until its runs are recorded."""
    handle_help('record', __doc__.strip().splitlines()[0], SPEC, TOPICS)
    return run(RecordNode, args, until=lambda node: node.done)


if __name__ == '__main__':
    raise SystemExit(main())
