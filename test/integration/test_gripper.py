# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The whole gripper as processes: bringup, the arm-facing API, faults."""

import math
import re
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from spa_gripper.core.model.command_gate import COMMAND_DEADLINE
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

from .harness import applied_after, next_domain_id, Probe, Stack, stamped_command

NS = '/spa_gripper'


def _latched():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _recent():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Arm:
    """What an arm program has: topics and services of one gripper."""

    def __init__(self, domain: int, wait_ready: bool = True) -> None:
        self.probe = Probe(domain, 'arm')
        self.joints = self.probe.record(JointState, f'{NS}/joint_states',
                                        qos_profile_sensor_data,
                                        lambda m: dict(zip(m.name, m.position)))
        self.states = self.probe.record(String, f'{NS}/state', _latched(), lambda m: m.data)
        # Transient local: a refusal sent before this subscription matched still arrives.
        self.refusals = self.probe.record(String, f'{NS}/refusals', _recent(), lambda m: m.data)
        self.commands = {f: self.probe.record(JointState, f'{NS}/{f}/pump_command',
                                              qos_profile_sensor_data, stamped_command)
                         for f in ('left', 'right')}
        self.forces = {f: self.probe.record(Float64, f'{NS}/{f}/contact_force', 50,
                                            lambda m: m.data) for f in ('left', 'right')}
        self.controller_states = self.probe.controller_states(NS)
        self.diagnostics = self.probe.record(DiagnosticArray, '/diagnostics', 50)
        node = self.probe.node
        self.clients = {n: node.create_client(Trigger, f'{NS}/{n}')
                        for n in ('grasp', 'release', 'stop', 'recover')}
        self.lift = node.create_client(SetBool, f'{NS}/sim/lift')
        self.verdicts = self.probe.record(String, f'{NS}/sim/verdict', _latched(),
                                          lambda m: m.data)
        self.command = None
        for c in self.clients.values():
            assert c.wait_for_service(timeout_sec=30.0)
        if wait_ready:
            self.wait_ready()

    def wait_ready(self, timeout: float = 60.0) -> None:
        """Wait for what an arm program can see: the public state IDLE."""
        self.probe.wait_for(lambda: self.states and self.state() == 'IDLE', timeout,
                            'state IDLE')

    def coordinator_status(self, since: float = -math.inf) -> dict:
        with self.probe.lock:
            found = [s for t, a in self.diagnostics if t > since for s in a.status
                     if s.name == 'coordinator']
        return {kv.key: kv.value for kv in found[-1].values} if found else {}

    def controller_status(self, finger: str) -> dict:
        with self.probe.lock:
            found = [s for t, a in self.diagnostics for s in a.status
                     if s.name == f'controller: {finger} finger']
        return {kv.key: kv.value for kv in found[-1].values} if found else {}

    def call(self, name: str, timeout: float = 30.0):
        client = self.clients[name] if name in self.clients else self.lift
        req = SetBool.Request(data=name == 'lift') if client is self.lift else Trigger.Request()
        future = client.call_async(req)
        self.probe.wait_for(future.done, timeout, f'{name} to answer')
        return future.result()

    def state(self) -> str:
        with self.probe.lock:
            return self.states[-1][1]

    def angles(self, since: float) -> np.ndarray:
        with self.probe.lock:
            return np.array([(t, j['left_finger_joint'], j['right_finger_joint'])
                             for t, j in self.joints if t >= since])

    def object_status(self, since: float) -> dict:
        with self.probe.lock:
            found = [s for t, a in self.diagnostics if t >= since for s in a.status
                     if s.name.startswith('sim_plant: object')]
        return {kv.key: kv.value for kv in found[-1].values} if found else {}

    def close(self) -> None:
        self.probe.close()


@pytest.fixture(scope='module')
def gripper(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('gripper')
    domain = next_domain_id()
    stack = Stack(domain, tmp)
    # Where the coordinator keeps its calibrated gains (the calibrate test reads it back).
    params = tmp / 'coordinator.yaml'
    params.write_text(f'/spa_gripper/coordinator:\n  ros__parameters:\n'
                      f'    calibration_file: {tmp / "gains.json"}\n')
    # The sponge: live runs with the tomato have slipped on a loaded machine (the hold
    # force came out ~20 % below the fast simulation's); see the issue 5 note.
    stack.start_plain('bringup', 'bringup', '--object', 'sponge', '--object-offset', '0.0005',
                      '--seed', '2', '--params-file', str(params))
    arm = Arm(domain)
    arm.gains_file = tmp / 'gains.json'
    yield stack, arm
    arm.close()
    stack.stop()


# The tests that start their own processes come first: the module-scoped stack above lives
# until the end of the module, and its four processes beside another stack once stalled a
# 2-core machine for 0.3 s (a grasp ended in FAULT at the device's pressure interlock).


def _start_controller(stack: Stack, finger: str) -> None:
    stack.start(f'controller_{finger}', 'controller', '-p', f'finger:={finger}', '-r',
                f'__node:=controller_{finger}')


def _start_gripper(stack: Stack, seed: int, controllers: bool = True,
                   plant_args: tuple = ()) -> None:
    """sim_plant (given ``plant_args``), the controllers (unless told not to), the coordinator."""
    stack.start('sim_plant', 'sim_plant', '-p', f'seed:={seed}', *plant_args)
    if controllers:
        for f in ('left', 'right'):
            _start_controller(stack, f)
    stack.start('coordinator', 'coordinator')


def _last(records, since: float = -math.inf):
    return [v for t, v in records if t >= since]


def _wait_started(stack: Stack, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while len(re.findall(r'started \w+ \(pid \d+', stack.log('bringup'))) < 4:
        assert time.monotonic() < deadline, stack.log('bringup')
        time.sleep(0.1)


def test_bringup_stops_everything_on_ctrl_c(tmp_path):
    stack = Stack(next_domain_id(), tmp_path)
    proc = stack.start_plain('bringup', 'bringup')
    _wait_started(stack)
    deadline = time.monotonic() + 60.0
    while 'gripper ready' not in stack.log('bringup'):
        assert time.monotonic() < deadline, stack.log('bringup')
        time.sleep(0.1)
    pids = [int(p) for p in re.findall(r'pid (\d+)', stack.log('bringup'))]
    assert len(pids) == 4
    # Twice, as a terminal and a launcher both would.
    proc.send_signal(signal.SIGINT)
    time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 0
    log = stack.log('bringup')
    assert 'Traceback' not in log and 'did not stop' not in log, log
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            import os
            os.kill(pid, 0)


def test_bringup_stops_everything_when_one_dies(tmp_path):
    import os
    stack = Stack(next_domain_id(), tmp_path)
    proc = stack.start_plain('bringup', 'bringup')
    _wait_started(stack)
    time.sleep(2.0)
    found = dict(re.findall(r'started (\w+) \(pid (\d+)', stack.log('bringup')))
    os.kill(int(found['coordinator']), signal.SIGKILL)
    assert proc.wait(timeout=30) == 1
    assert 'coordinator exited' in stack.log('bringup')
    for label, pid in found.items():
        with pytest.raises(ProcessLookupError):
            os.kill(int(pid), 0)


def test_no_object_and_sensor_loss(tmp_path):
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    _start_gripper(stack, seed=6)
    arm = Arm(domain)
    try:
        reply = arm.call('grasp')
        assert not reply.success and 'NO_OBJECT' in reply.message, reply.message
        # Nothing was touched, and the reply says so for each finger.
        assert 'without contact' in reply.message and 'touched' not in reply.message, \
            reply.message
        assert reply.message.count('no contact') == 2, reply.message
        arm.probe.wait_for(lambda: arm.state() == 'NO_OBJECT', 2.0, 'state NO_OBJECT')
        assert arm.call('release').success
        # Sensor loss during a grasp: FAULT, and the pumps stop.
        future = arm.clients['grasp'].call_async(Trigger.Request())
        time.sleep(0.8)
        t_kill = time.monotonic()
        stack.kill('sim_plant')
        arm.probe.wait_for(future.done, 10.0, 'the grasp to answer')
        reply = future.result()
        assert not reply.success and 'FAULT' in reply.message, reply.message
        arm.probe.wait_for(lambda: arm.state() == 'FAULT', 2.0, 'state FAULT')

        def after(f: str, t: float) -> list:
            with arm.probe.lock:
                return [(arrived, c, measured) for arrived, (c, measured) in arm.commands[f]
                        if arrived > t]

        # A controller's publish to the killed plant's reader can block (Fast DDS's
        # shared-memory port check, about 1 s), so a non-zero command computed before the
        # kill may arrive a second late.  What must hold is that no consumer could apply
        # it: every command answers a sample taken before the kill, so under the deadline
        # rule (the plant's and the driver's, PumpCommandGate) nothing non-zero acts from
        # the kill + the deadline on, however late it arrives; and zeros come.
        arm.probe.wait_for(lambda: any(c == 0.0 for _, c, _ in after('left', t_kill)) and
                           any(c == 0.0 for _, c, _ in after('right', t_kill)), 3.0,
                           'zero commands from both controllers')
        time.sleep(0.3)
        for f in ('left', 'right'):
            rows = after(f, t_kill)
            applied = applied_after(rows, t_kill + COMMAND_DEADLINE)
            assert not applied, (f, applied)
            answered = [measured - t_kill for _, c, measured in rows if c != 0.0]
            assert all(m < 0.05 for m in answered), (f, answered)
        assert stack.alive() == ['controller_left', 'controller_right', 'coordinator']
    finally:
        arm.close()
        stack.stop()


def test_a_plant_frozen_while_closing_on_nothing_is_no_contact(tmp_path):
    # A sim_plant held up (a busy machine, a transport stall: 0.3 s) loses that time: its
    # catch-up is capped, so its clock falls behind the wall's.  The contact detector must
    # run its free-bending prediction on the samples' own clock: on arrival times the
    # prediction ran 0.2 s ahead of a finger that never stopped, read a deficit and
    # declared contact on both fingers at once (a composed CI run: HOLDING on nothing).
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    _start_gripper(stack, seed=6)
    arm = Arm(domain)
    try:
        for pause in (0.3, 0.35, 0.25):
            future = arm.clients['grasp'].call_async(Trigger.Request())
            arm.probe.wait_for(lambda: arm.state() == 'CLOSING', 5.0, 'CLOSING')
            time.sleep(0.9)   # near the approach's top speed
            plant = stack.procs['sim_plant']
            plant.send_signal(signal.SIGSTOP)
            time.sleep(pause)
            plant.send_signal(signal.SIGCONT)
            arm.probe.wait_for(future.done, 20.0, 'the grasp to answer')
            reply = future.result()
            assert not reply.success, reply.message
            assert 'HOLDING' not in reply.message and 'contact at' not in reply.message, \
                reply.message
            assert arm.call('release').success
            arm.probe.wait_for(lambda: arm.state() == 'IDLE', 5.0, 'IDLE after the release')
    finally:
        arm.close()
        stack.stop()


def test_not_ready_until_the_controllers_run_and_a_dead_controller_faults(tmp_path):
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    _start_gripper(stack, seed=3, controllers=False)
    arm = Arm(domain, wait_ready=False)
    try:
        arm.probe.wait_for(lambda: arm.states and arm.state() == 'STARTING', 20.0,
                           'state STARTING')
        # No controllers: the gripper is not ready, and says what it waits for.
        reply = arm.call('grasp')
        assert not reply.success and 'STARTING' in reply.message, reply.message
        assert 'left controller' in reply.message and 'right controller' in reply.message
        pub = arm.probe.publisher(Float64, f'{NS}/command')
        pub.publish(Float64(data=0.5))
        arm.probe.wait_for(lambda: 'rejected command: not ready' in stack.log('coordinator'),
                           5.0, 'the command to be rejected')
        # The arm sees the refusal and its reason (a topic command has no reply).
        arm.probe.wait_for(lambda: any('command 0.5 rad refused: not ready (STARTING' in r
                                       for _, r in arm.refusals), 5.0, 'the refusal published')
        assert arm.state() == 'STARTING'
        for f in ('left', 'right'):
            _start_controller(stack, f)
        arm.wait_ready()
        # (Latched: it arrives once this probe has discovered the new controllers.)
        arm.probe.wait_running(arm.controller_states, 5.0)
        with arm.probe.lock:
            seen = [s for _, s in arm.states]
        assert seen[-2:] == ['STARTING', 'IDLE'], seen
        # A controller that dies while the fingers move takes the gripper to FAULT within
        # 0.5 s; the other controller then holds its pump at zero.
        time.sleep(0.5)
        pub.publish(Float64(data=1.2))
        arm.probe.wait_for(lambda: arm.state() == 'MOVING', 5.0, 'state MOVING')
        delay = _fault_delay_after_killing_the_left_controller(stack, arm, 0)
        assert 0.0 < delay <= 0.5, f'FAULT {delay:.3f} s after the kill'
        arm.probe.wait_for(lambda: arm.controller_states['right'][-1][1] == 'HELD_AT_ZERO',
                           2.0, 'the right controller to hold its pump at zero')
        # Refused while the left controller is gone; accepted once it is back.
        reply = arm.call('release')
        assert not reply.success and 'left controller' in reply.message, reply.message
        _start_controller(stack, 'left')
        arm.probe.wait_for(lambda: arm.controller_states['left'][-1][1] == 'HELD_AT_ZERO',
                           30.0, 'the new left controller to report')
        # Its state (latched) can arrive before the coordinator has matched its pump
        # commands, which readiness also needs: until then the coordinator refuses and says
        # so (the left controller); it accepts within 3 s of the report.
        deadline = time.monotonic() + 3.0
        reply = arm.call('release')
        while not reply.success and time.monotonic() < deadline:
            assert 'left controller' in reply.message, reply.message
            time.sleep(0.1)
            reply = arm.call('release')
        assert reply.success, reply.message
        arm.probe.wait_for(lambda: arm.state() == 'IDLE', 5.0, 'state IDLE')
        arm.probe.wait_running(arm.controller_states, 5.0)
        # At rest a silence is a FAULT only after rest_grace (1.5 s: a publisher held up by
        # a joining participant is as silent as a dead one, and nothing moves meanwhile).
        time.sleep(0.5)
        delay = _fault_delay_after_killing_the_left_controller(stack, arm, 1)
        assert 1.4 < delay <= 2.0, f'FAULT {delay:.3f} s after the kill at rest'
    finally:
        arm.close()
        stack.stop()


def _fault_delay_after_killing_the_left_controller(stack: Stack, arm: Arm, seen: int) -> float:
    """SIGKILL the left controller; return when the coordinator said FAULT after it, s.

    When the coordinator decided (its log's wall-clock stamp), not when this probe got
    round to reading the state: the arm's own executor lag is not the gripper's.  ``seen``
    FAULT lines of this kind are in the log already.
    """
    wall_kill = time.time()
    stack.kill('controller_left')
    arm.probe.wait_for(lambda: arm.state() == 'FAULT', 4.0, 'state FAULT')
    # (The state is published before it is logged: wait for the line.)
    pattern = (r'\[ERROR\] \[([\d.]+)\] \[spa_gripper.coordinator\]: state FAULT: '
               r'left controller not responding')
    arm.probe.wait_for(lambda: len(re.findall(pattern, stack.log('coordinator'))) > seen,
                       2.0, "the coordinator's log to say FAULT")
    delay = float(re.findall(pattern, stack.log('coordinator'))[seen]) - wall_kill
    print(f'FAULT {delay:.3f} s after the kill')
    return delay


def test_a_controller_frozen_while_releasing_leaves_the_next_grasp_alone(tmp_path):
    # chaos.py trials 18, 54 and 89: a controller SIGSTOPped while the fingers opened came
    # back with its integrator charged at 0 Pa (the syringe could vent no further), and the
    # next grasp faulted, "no progress for 1 s".  Recovered, the next grasp must hold.
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    _start_gripper(stack, seed=1, plant_args=('-p', 'object:=tomato'))
    arm = Arm(domain)
    frozen = stack.procs['controller_left']
    try:
        reply = arm.call('grasp')
        assert reply.success, reply.message
        arm.call('lift')
        time.sleep(0.5)
        arm.lift.call_async(SetBool.Request(data=False))
        time.sleep(0.2)
        since = time.monotonic()
        release = arm.clients['release'].call_async(Trigger.Request())
        arm.probe.wait_for(lambda: 'OPENING' in _last(arm.states, since), 5.0, 'OPENING')
        time.sleep(0.1)
        frozen.send_signal(signal.SIGSTOP)
        time.sleep(3.0)
        frozen.send_signal(signal.SIGCONT)
        arm.probe.wait_for(release.done, 10.0, 'the release to answer')
        assert 'FAULT' in _last(arm.states, since)   # no pump command from the frozen one
        deadline = time.monotonic() + 10.0
        while arm.state() == 'FAULT':
            assert time.monotonic() < deadline, stack.log('coordinator')
            arm.call('recover')
            time.sleep(0.2)
        reply = arm.call('release')
        assert reply.success, reply.message
        reply = arm.call('grasp')
        assert reply.success and reply.message.startswith('HOLDING'), \
            reply.message + '\n' + stack.log('coordinator')[-3000:]
    finally:
        arm.close()
        stack.stop()


def test_a_frozen_or_dead_coordinator_is_seen_within_its_liveliness_lease(tmp_path):
    from spa_gripper.client import GripperClient, STATE_LIVELINESS_LEASE, UNREACHABLE
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    _start_gripper(stack, seed=5)
    probe = Probe(domain, 'arm')
    client = GripperClient(NS, 'arm_client', context=probe.context)
    try:
        assert client.wait_until_ready(60.0), client.state
        # Frozen (SIGSTOP): its last word, IDLE, no longer stands once the lease runs out.
        stack.procs['coordinator'].send_signal(signal.SIGSTOP)
        t_stop = time.monotonic()
        while client.state != UNREACHABLE:
            assert time.monotonic() - t_stop < STATE_LIVELINESS_LEASE + 1.0, client.state
            time.sleep(0.02)
        assert time.monotonic() - t_stop > 0.5 * STATE_LIVELINESS_LEASE
        assert not client.wait_until_ready(0.5)
        # Thawed: alive again, with the state it had.
        stack.procs['coordinator'].send_signal(signal.SIGCONT)
        assert client.wait_until_ready(10.0), client.state
        # Killed: unreachable within the lease, not after the participant's 10 s.
        stack.kill('coordinator')
        t_kill = time.monotonic()
        while client.state != UNREACHABLE:
            assert time.monotonic() - t_kill < STATE_LIVELINESS_LEASE + 1.0, client.state
            time.sleep(0.02)
    finally:
        client.destroy_node()
        probe.close()
        stack.stop()


def test_a_double_sigint_ends_every_node_cleanly_with_the_pumps_at_zero(tmp_path):
    # ros2 launch and a terminal both deliver SIGINT: every node sees it twice.
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    _start_gripper(stack, seed=1)
    arm = Arm(domain)
    reliable = {f: arm.probe.record(JointState, f'{NS}/{f}/pump_command', 50,
                                    lambda m: m.velocity[0])
                for f in ('left', 'right')}
    try:
        pub = arm.probe.publisher(Float64, f'{NS}/command')
        pub.publish(Float64(data=math.radians(30.0)))
        # Mid-move, the pumps are running when the signals come.
        arm.probe.wait_for(lambda: arm.state() == 'MOVING', 5.0, 'state MOVING')
        arm.probe.wait_for(lambda: all(len(r) > 10 for r in reliable.values()), 10.0,
                           'pump commands on the reliable subscriptions')
        order = ['controller_left', 'controller_right', 'coordinator', 'sim_plant']
        for label in order:
            stack.procs[label].send_signal(signal.SIGINT)
        time.sleep(0.02)
        for label in order:
            stack.procs[label].send_signal(signal.SIGINT)
        for label in order:
            assert stack.procs[label].wait(timeout=15) == 0, (label, stack.log(label))
            log = stack.log(label)
            assert 'Traceback' not in log and 'KeyboardInterrupt' not in log, (label, log)
        with arm.probe.lock:
            for f in ('left', 'right'):
                assert reliable[f] and reliable[f][-1][1] == 0.0, (f, reliable[f][-3:])
    finally:
        arm.close()
        stack.stop()


def test_the_coordinator_starts_with_the_gains_kept_in_its_calibration_file(tmp_path):
    from spa_gripper.core.grasp.calibration import save_gains
    from spa_gripper.core.model.presets import load_design
    nominal = load_design('design1').static_gain
    kept = {'left': 0.9 * nominal, 'right': 1.1 * nominal}
    save_gains(str(tmp_path / 'gains.json'), 'design1', kept, {'left': 0.52})
    save_gains(str(tmp_path / 'other.json'), 'design2', kept)
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    probe = Probe(domain, 'diagnostics')
    diagnostics = probe.record(DiagnosticArray, '/diagnostics', 50)
    try:
        stack.start('coordinator', 'coordinator', '-p',
                    f'calibration_file:={tmp_path / "gains.json"}')
        # A file of another design is not used, and says so.
        stack.start('coordinator_other', 'coordinator', '-r', '__ns:=/other', '-p',
                    f'calibration_file:={tmp_path / "other.json"}')

        def status(hw: str) -> dict:
            with probe.lock:
                found = [st for _, a in diagnostics for st in a.status
                         if st.name == 'coordinator' and st.hardware_id == hw]
            return {kv.key: kv.value for kv in found[-1].values} if found else {}
        probe.wait_for(lambda: status(NS) and status('/other'), 20.0, 'both diagnostics')
        for f, gain in kept.items():
            shown = float(status(NS)[f'{f}_static_gain_rad_per_pa'])
            assert shown == pytest.approx(gain, rel=1e-5)
            assert status(NS)[f'{f}_calibrated'] == 'True'
            assert float(status('/other')[f'{f}_static_gain_rad_per_pa']) == \
                pytest.approx(nominal)
        probe.wait_for(lambda: "holds design 'design2'" in stack.log('coordinator_other'),
                       5.0, 'the warning about the other design')
        # The kept damping reaches the left controller (latched, repeated each second), and
        # again after the controller is killed and started anew; the right one has none.
        assert float(status(NS)['left_damping_ratio']) == 0.52
        assert float(status(NS)['right_damping_ratio']) == 0.0

        def controller_damping(since: float) -> float:
            with probe.lock:
                found = [st for t, a in diagnostics if t > since for st in a.status
                         if st.name == 'controller: left finger' and st.hardware_id == NS]
            values = {kv.key: kv.value for kv in found[-1].values} if found else {}
            return float(values.get('model_damping_ratio', -1.0))
        for attempt in ('first', 'restarted'):
            since = time.monotonic()
            _start_controller(stack, 'left')
            probe.wait_for(lambda: controller_damping(since) == 0.52, 20.0,
                           f'the {attempt} left controller on the kept damping 0.52')
            assert "model_damping_ratio 0.52 (the coordinator's calibration)" in \
                stack.log('controller_left')
            stack.kill('controller_left')
    finally:
        probe.close()
        stack.stop()


def test_calibrate_on_start_calibrates_before_the_first_idle(tmp_path):
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    probe = Probe(domain, 'arm')
    states = probe.record(String, f'{NS}/state', _latched(), lambda m: m.data)
    diagnostics = probe.record(DiagnosticArray, '/diagnostics', 50)
    try:
        stack.start('sim_plant', 'sim_plant', '-p', 'seed:=4')
        for f in ('left', 'right'):
            _start_controller(stack, f)
        stack.start('coordinator', 'coordinator', '-p', 'calibrate_on_start:=true')
        probe.wait_for(lambda: 'IDLE' in _last(states), 60.0, 'state IDLE')
        seen = [s for s in _last(states) if s != 'STARTING']
        # Never IDLE before the calibration: an arm that waits for IDLE gets it calibrated.
        assert seen[:2] == ['CALIBRATING', 'IDLE'], seen
        t0 = time.monotonic()

        def calibrated() -> bool:
            with probe.lock:
                found = [st for t, a in diagnostics if t > t0 for st in a.status
                         if st.name == 'coordinator']
            values = {kv.key: kv.value for kv in found[-1].values} if found else {}
            return values.get('left_calibrated') == 'True' and \
                values.get('right_calibrated') == 'True'
        probe.wait_for(calibrated, 3.0, 'both fingers calibrated on /diagnostics')
        assert 'calibrated: left' in stack.log('coordinator')
    finally:
        probe.close()
        stack.stop()


def test_arms_that_join_a_ready_gripper_are_served_at_once_and_nothing_faults(tmp_path):
    # A participant that joins after IDLE (an arm program, a `ros2 topic echo`) can hold a
    # publisher that first sends to it for 0.3-1 s (Fast DDS shared memory under LOCALHOST,
    # docs/arm_integration.md): a controller may then go STALE for that long.  At rest the
    # gripper waits such a spell out (rest_grace): each new arm's first request is served,
    # and the public state never says FAULT.
    stack = Stack(next_domain_id(), tmp_path)
    stack.start_plain('bringup', 'bringup', '--object', 'tomato', '--seed', '4')
    watcher = Arm(stack.domain_id)
    try:
        for _ in range(3):
            late = Arm(stack.domain_id, wait_ready=False)
            try:
                for request in ('grasp', 'release'):
                    reply = late.call(request)
                    assert reply.success, (request, reply.message, stack.log('bringup'))
            finally:
                late.close()
        with watcher.probe.lock:
            states = [s for _, s in watcher.states]
        assert states[-1] == 'IDLE' and 'FAULT' not in states, states
    finally:
        watcher.close()
        stack.stop()


def test_grasp_holds_the_object_and_release_opens(gripper):
    stack, arm = gripper
    # What the operator reads: bringup says ready once it has seen IDLE on the public state
    # (the fixture does not wait; bringup's line may follow the arm's view by a spin).
    arm.probe.wait_for(lambda: 'gripper ready: state IDLE' in stack.log('bringup'), 60.0,
                       'bringup to report the gripper ready')
    arm.probe.wait_for(lambda: bool(arm.states) and arm.state() == 'IDLE', 10.0,
                       'the arm to read IDLE')
    arm.probe.wait_running(arm.controller_states, 5.0)
    reply = arm.call('grasp')
    assert reply.success and 'holding' in reply.message, reply.message
    # The reply carries the evidence: per-finger contact angle, deficit and force.
    for f in ('left', 'right'):
        assert re.search(rf'{f}: contact at [\d.]+ deg, .* deficit [\d.]+ deg, force [\d.]+ N',
                         reply.message), reply.message
    arm.probe.wait_for(lambda: arm.state() == 'HOLDING', 2.0, 'state HOLDING')
    # contact_force: the estimate, from the bending deficit, on both fingers.
    arm.probe.wait_for(lambda: all(_last(arm.forces[f]) and _last(arm.forces[f])[-1] > 0.2
                                   for f in ('left', 'right')), 2.0, 'contact forces > 0.2 N')
    t0 = time.monotonic()
    future = arm.lift.call_async(SetBool.Request(data=True))
    arm.probe.wait_for(future.done, 10.0, 'lift')
    time.sleep(1.0)
    # The simulated plant judges the hold rule while lifted (diagnostics at 1 Hz).
    arm.probe.wait_for(lambda: arm.object_status(t0 + 0.5).get('lifting') == 'True', 5.0,
                       'a diagnostics report while lifted')
    status = arm.object_status(t0 + 0.5)
    assert status['outcome'] == 'held', status
    # The same verdict on its own latched topic.
    assert _last(arm.verdicts) and _last(arm.verdicts)[-1] == 'held', arm.verdicts
    future = arm.lift.call_async(SetBool.Request(data=False))
    arm.probe.wait_for(future.done, 10.0, 'put down')
    t_release = time.monotonic()
    reply = arm.call('release')
    assert reply.success, reply.message
    # Opening does not free the object at once: its force is still reported at first
    # (the fingers press it until they have opened past it), then falls to 0.
    for f in ('left', 'right'):
        early = _last(arm.forces[f], t_release)[:5]
        assert early and early[0] > 0.2, (f, early)
    # Open = both within the goal tolerance (2 deg) when release answers; after a hard
    # squeeze the fingers have been seen to rest up to ~3 deg (issue 5 note).
    time.sleep(0.8)
    rows = arm.angles(time.monotonic() - 0.3)
    assert np.all(np.degrees(np.abs(rows[:, 1:])) < 4.0)
    arm.probe.wait_for(lambda: arm.state() == 'IDLE', 2.0, 'state IDLE')
    # Free again: no contact, no force.
    arm.probe.wait_for(lambda: all(_last(arm.forces[f])[-1] == 0.0 for f in ('left', 'right')),
                       2.0, 'contact forces back to 0')


def test_a_repeated_grasp_keeps_the_hold_instead_of_squeezing_again(gripper):
    _, arm = gripper
    reply = arm.call('grasp')
    assert reply.success and 'holding' in reply.message, reply.message
    time.sleep(0.5)
    t0 = time.monotonic()
    again = arm.call('grasp')
    assert again.success and 'already holding' in again.message, again.message
    assert time.monotonic() - t0 < 1.0
    time.sleep(1.0)
    # Each re-grasp used to close again and add a squeeze to the last one (contact at
    # 36 -> 59 -> 75 deg on three grasps): now the hold stays, never CLOSING again.
    assert _last(arm.states, t0) in ([], ['HOLDING']), arm.states
    assert arm.state() == 'HOLDING'
    assert arm.call('release').success


def test_sim_reset_puts_the_fingers_and_the_object_back(gripper):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    _, arm = gripper
    node = arm.probe.node
    reset = node.create_client(Trigger, f'{NS}/sim/reset')
    assert reset.wait_for_service(timeout_sec=10.0)

    def call_reset():
        future = reset.call_async(Trigger.Request())
        arm.probe.wait_for(future.done, 10.0, 'sim/reset')
        return future.result()

    reply = arm.call('grasp')
    assert reply.success and 'holding' in reply.message, reply.message
    assert arm.call('release').success
    t0 = time.monotonic()
    answer = call_reset()
    assert answer.success and 'sponge at 0.5 mm' in answer.message, answer.message
    # A fresh verdict (nothing lifted since), and the fingers straight.  The controllers
    # see their fingers jump to rest and answer that with a short pressure pulse (a
    # finger nearly 1 deg up in-process, back within 1.5 s at Design 1's own pace):
    # straight within 3 s, for 0.3 s on end.
    arm.probe.wait_for(lambda: _last(arm.verdicts, t0) == ['not_lifted'], 5.0,
                       'the verdict after the reset')

    def straight() -> bool:
        rows = arm.angles(time.monotonic() - 0.3)
        return rows.shape[0] > 10 and bool(np.all(np.degrees(np.abs(rows[:, 1:])) < 1.0))
    arm.probe.wait_for(straight, 3.0, 'both fingers within 1 deg of straight for 0.3 s')
    # Somewhere the sponge does not fit: refused, and the world stays as it is.
    params = node.create_client(SetParameters, f'{NS}/sim_plant/set_parameters')
    assert params.wait_for_service(timeout_sec=10.0)
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.02)
    future = params.call_async(SetParameters.Request(
        parameters=[Parameter(name='object_offset', value=value)]))
    arm.probe.wait_for(future.done, 10.0, 'set object_offset')
    assert future.result().results[0].successful
    answer = call_reset()
    assert not answer.success and 'does not fit' in answer.message, answer.message
    # Every node's diagnostics name the gripper they belong to.
    with arm.probe.lock:
        ids = {(st.name.split(':')[0], st.hardware_id)
               for _, a in arm.diagnostics for st in a.status}
    assert {name for name, _ in ids} >= {'coordinator', 'controller', 'sim_plant'}, ids
    assert {hw for _, hw in ids} == {NS}, ids
    value.double_value = 0.0005
    future = params.call_async(SetParameters.Request(
        parameters=[Parameter(name='object_offset', value=value)]))
    arm.probe.wait_for(future.done, 10.0, 'set object_offset back')
    assert arm.state() == 'IDLE'


def test_calibrate_refuses_with_the_sponge_between_and_measures_the_free_fingers(gripper):
    from spa_gripper.core.grasp.calibration import load_calibration
    from spa_gripper.core.model.presets import load_design, load_pump
    from spa_gripper.core.sim.plant import GripperPlant
    _, arm = gripper
    assert not arm.gains_file.exists()   # nothing accepted yet
    node = arm.probe.node
    calibrate = node.create_client(Trigger, f'{NS}/calibrate')
    place = node.create_client(SetBool, f'{NS}/sim/place')
    assert calibrate.wait_for_service(timeout_sec=10.0) and place.wait_for_service(10.0)

    def call(client, request, timeout=30.0):
        future = client.call_async(request)
        arm.probe.wait_for(future.done, timeout, client.srv_name)
        return future.result()

    arm.wait_ready()
    design = load_design('design1')
    fingers = dict(zip(('left', 'right'), GripperPlant(design, load_pump(), seed=2).fingers))
    truth = {f: p.truth.static_gain for f, p in fingers.items()}
    reply = call(calibrate, Trigger.Request())
    assert not reply.success and 'calibration refused' in reply.message, reply.message
    assert 'something' in reply.message, reply.message
    assert not arm.gains_file.exists()
    assert arm.state() == 'IDLE'
    t0 = time.monotonic()
    arm.probe.wait_for(lambda: arm.coordinator_status() and arm.diagnostics and
                       arm.diagnostics[-1][0] > t0 + 0.1, 3.0, 'diagnostics')
    status = arm.coordinator_status()
    assert status['left_calibrated'] == 'False' and status['right_calibrated'] == 'False'
    # A stop in the middle ends it: the call fails, no gains.
    future = calibrate.call_async(Trigger.Request())
    arm.probe.wait_for(lambda: arm.state() == 'CALIBRATING', 5.0, 'state CALIBRATING')
    asked = time.monotonic()
    assert arm.call('stop').success
    # At once, while the calibrate call still waits (on the service node's executor, a
    # stop used to queue behind it and answer only when the calibration had ended).
    assert time.monotonic() - asked < 1.0
    arm.probe.wait_for(future.done, 10.0, 'the interrupted calibrate to answer')
    reply = future.result()
    assert not reply.success and 'did not finish' in reply.message, reply.message
    assert arm.call('release').success
    # The sponge taken away: the free fingers are measured, within 5 % of the plant's truth.
    assert call(place, SetBool.Request(data=False)).success
    began = time.monotonic()
    reply = call(calibrate, Trigger.Request())
    took = time.monotonic() - began
    assert reply.success and 'IDLE: calibrated: left' in reply.message, reply.message
    assert took < 15.0, took
    t1 = time.monotonic()
    # A coordinator report sent after the reply (one from the opening already has the gains
    # but not the damping, which the fit delivers as the gripper goes IDLE).
    arm.probe.wait_for(lambda: arm.coordinator_status(t1 + 0.1).get('left_calibrated') ==
                       'True', 3.0, 'the calibrated gains on /diagnostics')
    status = arm.coordinator_status(t1 + 0.1)
    kept, kept_damping = load_calibration(str(arm.gains_file), 'design1')   # once accepted
    for f in ('left', 'right'):
        measured = float(status[f'{f}_static_gain_rad_per_pa'])
        assert measured == pytest.approx(truth[f], rel=0.05), (f, measured, truth[f])
        assert kept[f] == pytest.approx(measured, rel=1e-5)
        # The damping fitted on the same record, near the plant's truth, kept on file ...
        zeta = float(status[f'{f}_damping_ratio'])
        assert zeta == pytest.approx(fingers[f].truth.damping_ratio, abs=0.03), (f, zeta)
        assert kept_damping[f] == pytest.approx(zeta, abs=1e-9)

    def tuned() -> bool:   # ... and each controller retuned on it (its /diagnostics)
        return all(float(arm.controller_status(f).get('model_damping_ratio', -1.0)) ==
                   pytest.approx(float(status[f'{f}_damping_ratio'])) for f in ('left', 'right'))
    arm.probe.wait_for(tuned, 4.0, "the controllers on the coordinator's damping ratios")
    assert call(place, SetBool.Request(data=True)).success
    reply = arm.call('grasp')
    assert reply.success and 'holding' in reply.message, reply.message
    assert arm.call('release').success


def test_nan_and_out_of_range_commands_change_nothing(gripper):
    stack, arm = gripper
    pub = arm.probe.publisher(Float64, f'{NS}/command')
    time.sleep(1.0)
    t0 = time.monotonic()
    for bad in (math.nan, math.inf, -1.0, 10.0):
        pub.publish(Float64(data=bad))
    time.sleep(1.0)
    assert arm.state() == 'IDLE'
    # Nothing was accepted: the state never left IDLE...
    with arm.probe.lock:
        assert [s for t, s in arm.states if t >= t0] in ([], ['IDLE']), arm.states[-3:]
    # ...and nothing moved. The spread allows the sensor's quantization (0.25 deg) and the
    # last degree of the elastic return after the previous test's release (seen 1.5 deg
    # under two CPU hogs); an accepted command would move the fingers tens of degrees.
    rows = arm.angles(t0)
    assert np.all(np.degrees(np.abs(rows[:, 1:])) < 4.0)
    assert np.all(np.ptp(np.degrees(rows[:, 1:]), axis=0) < 3.0)
    assert stack.log('bringup').count('rejected command') >= 4


def test_each_controller_repeats_its_state_for_a_reader_that_missed_the_latched_one(gripper):
    # A volatile reader gets no latched history: what it hears is the repeat, each second
    # (a restarted coordinator once never got a controller's latched state, under LOCALHOST).
    stack, arm = gripper
    arm.probe.wait_for(lambda: bool(arm.states) and arm.state() == 'IDLE', 60.0, 'IDLE')
    volatile = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    heard = {f: arm.probe.record(String, f'{NS}/{f}/controller_state', volatile,
                                 lambda m: m.data) for f in ('left', 'right')}
    arm.probe.wait_for(lambda: all(len(heard[f]) >= 2 for f in heard), 5.0,
                       'two repeats of each controller state')
    with arm.probe.lock:
        assert all(s == 'RUNNING' for f in heard for _, s in heard[f]), heard
        gaps = [b - a for f in heard for (a, _), (b, _) in zip(heard[f], heard[f][1:])]
    assert all(0.5 < g < 1.5 for g in gaps), gaps


def test_command_moves_both_fingers_in_sync_and_stop_holds_at_once(gripper):
    stack, arm = gripper
    arm.call('release')  # the sponge is still there: open and stay clear of it
    pub = arm.probe.publisher(Float64, f'{NS}/command')
    seen = len(arm.states)
    pub.publish(Float64(data=math.radians(12.0)))

    def moved_and_done() -> bool:
        with arm.probe.lock:
            later = [state for _, state in arm.states[seen:]]
        return 'MOVING' in later and later[-1] == 'IDLE'

    arm.probe.wait_for(moved_and_done, 15.0, 'MOVING, then IDLE')
    # IDLE means both within the goal tolerance (2 deg); the hold then settles.
    time.sleep(0.5)
    rows = arm.angles(time.monotonic() - 0.3)
    assert np.all(np.abs(np.degrees(rows[:, 1:]) - 12.0) < 2.5)
    seen = len(arm.states)
    pub.publish(Float64(data=0.0))
    arm.probe.wait_for(lambda: 'MOVING' in [s for _, s in arm.states[seen:]], 5.0,
                       'the move back to start')
    time.sleep(0.3)
    t_stop = time.monotonic()
    reply = arm.call('stop')
    assert reply.success
    arm.probe.wait_for(lambda: arm.state() == 'STOPPED', 2.0, 'state STOPPED')
    time.sleep(0.5)
    assert arm.state() == 'STOPPED'
    for f in ('left', 'right'):
        with arm.probe.lock:
            after = [c for t, (c, _) in arm.commands[f] if t > t_stop + 0.1]
        assert after and all(c == 0.0 for c in after), (f, after[:5])


def test_a_target_out_of_reach_is_reported_live(tmp_path):
    # The live twin of the in-process test: a left finger 40 % weaker than its design.
    # 110 deg needs more than the ceiling: the left controller says TARGET_UNREACHABLE on
    # its controller_state, the move ends with the angle reached, the gripper is IDLE.
    domain = next_domain_id()
    stack = Stack(domain, tmp_path)
    stack.start('sim_plant', 'sim_plant', '-p', 'seed:=6', '-p',
                'static_gain_scale:=[0.6, 1.0]')
    for f in ('left', 'right'):
        _start_controller(stack, f)
    stack.start('coordinator', 'coordinator')
    arm = Arm(domain)
    try:
        pub = arm.probe.publisher(Float64, f'{NS}/command')
        t0 = time.monotonic()
        pub.publish(Float64(data=math.radians(110.0)))
        arm.probe.wait_for(lambda: 'TARGET_UNREACHABLE' in
                           [s for _, s in arm.controller_states['left']], 15.0,
                           'left TARGET_UNREACHABLE')
        arm.probe.wait_for(lambda: arm.state() == 'IDLE' and any(
            s == 'MOVING' for _, s in arm.states), 5.0, 'the move to end')
        elapsed = time.monotonic() - t0
        # The coordinator publishes the state before it logs the move's outcome: a reader
        # woken by IDLE can look at the log a moment too early (a fresh-clone CI run did).
        outcome = 'goal 110.0 deg unreachable under the pressure ceiling: left reaches'
        arm.probe.wait_for(lambda: outcome in stack.log('coordinator'), 2.0,
                           "the coordinator's log to say the goal was out of reach")
        log = stack.log('coordinator')
        said = float(log.split('left reaches ')[1].split(' deg')[0])
        with arm.probe.lock:
            left = arm.joints[-1][1]['left_finger_joint']
        assert said < 105.0 and abs(math.degrees(left) - said) < 3.0, (said, left)
        assert 'TARGET_UNREACHABLE' not in [s for _, s in arm.controller_states['right']]
        # Well before the move's end plus settle_timeout would have said anything.
        assert elapsed < 12.0
        # Then the left finger holds where it is, off its ceiling: back to RUNNING.
        arm.probe.wait_for(lambda: arm.controller_states['left'][-1][1] == 'RUNNING', 5.0,
                           'left RUNNING again')
    finally:
        arm.close()
        stack.stop()
