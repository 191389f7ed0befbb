# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The gripper's nodes built inside the test process, on the test's own executors.

The rest of this directory starts the installed executables as separate processes; here
the same node classes, from the same command lines as bringup's, run in this process (as
gripper_container builds them), so a test can look inside them while an arm talks to them
over DDS: what a controller's core does while the public state says HOLDING, and that a
parameter refused on a live node leaves its core as it was.
"""

import math
import threading
import time
from typing import Iterator, List, Tuple

import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from spa_gripper.core.control.finger_controller import ControlMode
from spa_gripper.core.grasp.states import GripperState
from spa_gripper.nodes.common import make_executor
from spa_gripper.tools.bringup import commands
from spa_gripper.tools.gripper_container import NODE_CLASSES

from .harness import next_domain_id
from .test_gripper import Arm


class InProcessGripper:
    """The simulated gripper's nodes, built in this process on a context of their own."""

    def __init__(self, domain: int, obj: str = '') -> None:
        import importlib

        self.domain = domain
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.nodes: dict = {}
        self.helpers: List[Node] = []
        self.executors = [make_executor(context=self.context)]
        self.stop = threading.Event()
        self.errors: List[BaseException] = []
        """What the nodes' callbacks raised (a spin thread ends on it, as a process would)."""
        self.threads: List[threading.Thread] = []
        plan = commands(True, 'design1', '', '/spa_gripper', 7, obj)
        for label, command in plan.items():
            module_name, class_name, helpers_name = NODE_CLASSES[command[0].rsplit('/', 1)[-1]]
            module = importlib.import_module(module_name)
            node = getattr(module, class_name)(cli_args=command[1:], use_global_arguments=False,
                                               context=self.context)
            self.nodes[label] = node
            self.executors[0].add_node(node)
            for helper in (getattr(module, helpers_name)(node) if helpers_name else ()):
                executor = getattr(helper, 'EXECUTOR', rclpy.executors.SingleThreadedExecutor)(
                    context=self.context)
                executor.add_node(helper)
                self.helpers.append(helper)
                self.executors.append(executor)
        for executor in self.executors:
            self.threads.append(threading.Thread(target=self._spin, args=(executor,),
                                                 daemon=True))
            self.threads[-1].start()

    def _spin(self, executor) -> None:
        try:
            while not self.stop.is_set() and self.context.ok():
                executor.spin_once(timeout_sec=0.05)
        except Exception as err:   # noqa: B902 (a node's callback raised: the test fails on it)
            self.errors.append(err)
            raise

    def close(self) -> None:
        self.stop.set()
        for thread in self.threads:
            thread.join(timeout=5.0)
        for helper in reversed(self.helpers):
            helper.destroy_node()
        for node in reversed(list(self.nodes.values())):
            node.destroy_node()
        for executor in self.executors:
            executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def gripper_with_arm() -> Iterator[Tuple[InProcessGripper, Arm]]:
    gripper = InProcessGripper(next_domain_id(), obj='tomato')
    arm = None
    try:
        arm = Arm(gripper.domain)
        yield gripper, arm
    finally:
        if arm is not None:
            arm.close()
        gripper.close()
    assert not gripper.errors, f'a node callback raised: {gripper.errors!r}'


def _wait(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        time.sleep(0.02)


def test_a_grasp_the_arm_sees_as_holding_is_a_pressure_hold_inside_both_controllers(
        gripper_with_arm):
    gripper, arm = gripper_with_arm
    coordinator = gripper.nodes['coordinator']
    controllers = [gripper.nodes[f'controller_{f}'] for f in ('left', 'right')]
    reply = arm.call('grasp')
    assert reply.success, reply.message
    _wait(lambda: arm.state() == 'HOLDING', 5.0, 'HOLDING on the public state')
    # What the arm was told is what the cores do: the coordinator holds, each controller
    # holds a pressure the coordinator chose (no position loop pushing on the object).
    with coordinator.changed:
        assert coordinator.core.state is GripperState.HOLDING

    def holds_the_coordinators(f, node):
        # The balance moves the held pressures every period (a few kPa just after HOLDING)
        # and the controller follows a message later: compare the two at one instant.
        with coordinator.changed:
            held = coordinator.core.sequence.held[f]
        return node.controller.mode is ControlMode.PRESSURE_HOLD and \
            0.0 < held <= coordinator.core.config.ceiling_pressure and \
            abs(node.controller.hold_pressure - held) <= max(500.0, 0.05 * held)

    for f, node in zip(('left', 'right'), controllers):
        _wait(lambda f=f, node=node: holds_the_coordinators(f, node), 2.0,
              f"{f} controller in pressure hold at the coordinator's pressure")
    reply = arm.call('release')
    assert reply.success, reply.message
    _wait(lambda: arm.state() == 'IDLE', 5.0, 'IDLE after the release')
    for node in controllers:
        assert node.controller.mode is not ControlMode.PRESSURE_HOLD


def test_a_parameter_refused_on_a_live_controller_leaves_its_law_as_it_was(gripper_with_arm):
    gripper, arm = gripper_with_arm
    node = gripper.nodes['controller_left']
    before = node.controller
    for name, value in (('weights.angle', math.nan), ('plan_rate_fraction', 2.0),
                        ('control_rate', -1.0)):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, (name, value)
        assert result.reason, (name, value)
        assert node.controller is before, (name, value)
    assert node.get_parameter('weights.angle').value == pytest.approx(before.config.weights.angle)
    # An accepted change retunes the law and keeps its state (bumpless).
    result = node.set_parameters([Parameter('weights.angle', value=0.02)])[0]
    assert result.successful, result.reason
    assert node.controller is not before
    assert node.controller.config.weights.angle == pytest.approx(0.02)
    assert node.controller.estimator.initialised
    # The gripper stays ready through it, as the arm sees.
    time.sleep(0.5)
    assert arm.state() == 'IDLE'


def test_the_coordinators_damping_retunes_a_live_controller_off_its_loop(gripper_with_arm):
    from spa_gripper.nodes.common import LATCHED
    from std_msgs.msg import Float64
    gripper, arm = gripper_with_arm
    coordinator = gripper.nodes['coordinator']
    node = gripper.nodes['controller_left']
    design_zeta = node.controller.bending.damping_ratio
    with coordinator.changed:
        coordinator.core.use_damping_ratios({'left': 0.55})
    # rclpy stores a parameter after its on-set callback has swapped the controller in: from
    # another thread the two are seen one after the other, so wait for both (the arm sees
    # the parameter).
    _wait(lambda: node.controller.bending.damping_ratio == 0.55 and
          node.get_parameter('model_damping_ratio').value == 0.55, 5.0, 'the retune on 0.55')
    assert gripper.nodes['controller_right'].controller.bending.damping_ratio == design_zeta
    # A ratio the controller cannot take is refused once, however often it comes; the
    # coordinator's repeats of 0.55 change nothing.
    rejected = node.rejected
    bad = arm.probe.node.create_publisher(Float64, '/spa_gripper/left/calibrated_damping_ratio',
                                          LATCHED)   # as the coordinator's (its reader's QoS)
    _wait(lambda: bad.get_subscription_count() >= 1, 10.0, 'the controller matched')
    for _ in range(3):
        bad.publish(Float64(data=0.05))
        time.sleep(0.3)
    _wait(lambda: node.rejected == rejected + 1, 2.0, 'the refusal of 0.05')
    time.sleep(1.5)
    assert node.rejected == rejected + 1
    assert node.controller.bending.damping_ratio == 0.55
    # The coordinator without one (0): the controller goes back to its own (the design's).
    with coordinator.changed:
        coordinator.core.use_damping_ratios({})
    _wait(lambda: node.controller.bending.damping_ratio == design_zeta and
          node.get_parameter('model_damping_ratio').value == 0.0, 5.0, 'the way back')
    assert arm.state() == 'IDLE'
