# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""sim_plant plus two controllers, each a separate process, over DDS on loopback."""

import math
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, JointState
from spa_gripper.core.control.finger_controller import SLOW_MOTOR_MARGIN
from spa_gripper.core.model.command_gate import COMMAND_DEADLINE
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.model.presets import load_design, load_pump
from spa_gripper.core.sim.closed_loop import settling_time
from spa_gripper.nodes.messages import pump_command_message
from std_msgs.msg import Float64

from .harness import applied_after, next_domain_id, Probe, Stack, stamped_command

NS = '/spa_gripper'
DESIGN = load_design('design1')
ATM = load_pump().atmospheric_pressure


def _start_gripper(stack: Stack, seed: int = 4) -> None:
    stack.start('sim_plant', 'sim_plant', '-p', f'seed:={seed}')
    for f in FINGERS:
        stack.start(f'controller_{f}', 'controller', '-p', f'finger:={f}',
                    '-r', '__node:=' + f'controller_{f}')


class Gripper:
    """A running stack and a probe recording its topics."""

    def __init__(self, tmp_path, seed: int = 4) -> None:
        self.domain = next_domain_id()
        self.stack = Stack(self.domain, tmp_path)
        _start_gripper(self.stack, seed)
        self.probe = Probe(self.domain)
        self.joints = self.probe.record(
            JointState, f'{NS}/joint_states', qos_profile_sensor_data,
            lambda m: dict(zip(m.name, m.position)))
        self.pressure = {f: self.probe.record(FluidPressure, f'{NS}/{f}/pressure',
                                              qos_profile_sensor_data,
                                              lambda m: m.fluid_pressure - ATM)
                         for f in FINGERS}
        self.commands = {f: self.probe.record(JointState, f'{NS}/{f}/pump_command',
                                              qos_profile_sensor_data, stamped_command)
                         for f in FINGERS}
        self.diagnostics = self.probe.record(DiagnosticArray, '/diagnostics', 50)
        self.setpoints = {f: self.probe.publisher(Float64, f'{NS}/{f}/setpoint')
                          for f in FINGERS}
        self.controller_states = self.probe.controller_states()
        self.probe.wait_running(self.controller_states)

    def send(self, angle: float) -> None:
        for pub in self.setpoints.values():
            pub.publish(Float64(data=angle))

    def angles(self, finger: str, since: float):
        with self.probe.lock:
            rows = [(t, j[f'{finger}_finger_joint']) for t, j in self.joints if t >= since]
        return np.array(rows)

    def diag(self, name: str, since: float) -> list:
        with self.probe.lock:
            found = [(t, s) for t, a in self.diagnostics if t >= since
                     for s in a.status if s.name == name]
        return found

    def close(self) -> None:
        self.probe.close()
        self.stack.stop()


# Tests that start their own processes come before those of this module-scoped stack,
# which lives until the end of the module: two stacks at once load a 2-core machine.
@pytest.fixture(scope='module')
def gripper(tmp_path_factory):
    g = Gripper(tmp_path_factory.mktemp('closed_loop'))
    yield g
    g.close()


def test_killing_the_sim_stops_the_controllers_within_the_deadline(tmp_path):
    g = Gripper(tmp_path, seed=9)

    def after(f: str, t: float) -> list:
        with g.probe.lock:
            return [(arrived, c, measured) for arrived, (c, measured) in g.commands[f]
                    if arrived > t]

    try:
        g.send(math.radians(60.0))
        t_sent = time.monotonic()
        g.probe.wait_for(  # mid-move: commands are non-zero
            lambda: any(abs(c) > 0.5 for _, c, _ in after('left', t_sent)), 5.0,
            'the move to start')
        time.sleep(0.2)
        t_kill = time.monotonic()
        g.stack.kill('sim_plant', signal.SIGKILL)
        # Zeros come (a publish to the dead reader may block about 1 s first), and no
        # non-zero command could be applied past the deadline: each answers a sample from
        # before the kill, however late it arrives.
        for f in FINGERS:
            g.probe.wait_for(lambda f=f: any(c == 0.0 for _, c, _ in after(f, t_kill)), 3.0,
                             f'a zero command from the {f} controller')
        time.sleep(0.3)
        for f in FINGERS:
            rows = after(f, t_kill)
            assert not applied_after(rows, t_kill + COMMAND_DEADLINE), (f, rows)
            assert rows[-1][1] == 0.0, f'{f}: the last command after the sim died is not zero'
        # Control resumes when measurements return.
        g.stack.start('sim_plant_again', 'sim_plant', '-p', 'seed:=9')
        t_back = time.monotonic()
        g.probe.wait_for(lambda: any(c != 0.0 for _, c, _ in after('left', t_back)),
                         20.0, 'control to resume')
        for f in FINGERS:
            g.probe.wait_for(
                lambda f=f: 'control running' in g.stack.log(f'controller_{f}').split('stale')[-1],
                5.0, f'the {f} controller to log that control runs again')
    finally:
        g.close()


def test_sim_plant_writes_its_timing_log_on_shutdown(tmp_path):
    # The schedule timing_replay runs the in-process twin on: every sample's plant time and
    # every pump command received, with the sample it followed.
    from spa_gripper.core.sim.timing_replay import read_timing_log
    stack = Stack(next_domain_id(), tmp_path)
    probe = Probe(stack.domain_id, 'timing_probe')
    path = tmp_path / 'timing.csv'
    try:
        stack.start('sim_plant', 'sim_plant', '-p', f'timing_log:={path}')
        pub = probe.publisher(JointState, '/spa_gripper/left/pump_command')
        samples = probe.record(JointState, '/spa_gripper/joint_states', qos_profile_sensor_data)
        started = time.monotonic()
        # Until the plant has published 100 samples (on a busy machine that takes longer
        # than 1 s: the plant does not jump ahead after a stall), and at least 50 commands.
        sent = 0
        while sent < 50 or len(samples) < 100:
            assert time.monotonic() - started < 20.0, (sent, len(samples))
            # Stamped now: the sample it answers is fresh on the plant's clock.
            now = probe.node.get_clock().now().to_msg()
            pub.publish(pump_command_message('left', 20.0, now))
            sent += 1
            time.sleep(0.02)
    finally:
        probe.close()
        stack.stop()
    assert stack.procs['sim_plant'].returncode == 0, stack.log('sim_plant')
    log = read_timing_log(path)
    assert abs(log.epoch - started) < 30.0   # this machine's monotonic clock
    assert log.samples.size >= 80 and np.all(np.diff(log.samples) > 0.0)
    # About one sample per 10 ms: the plant's clock is the wall clock's.
    assert np.median(np.diff(log.samples)) == pytest.approx(0.01, abs=0.002)
    followed = sorted(log.arrivals['left'])
    assert len(followed) >= 20
    latencies = [log.latency('left', s) for s in followed]
    # Each after its sample; typically within a period (a stalled process may hold one).
    assert min(latencies) >= 0.0 and float(np.median(latencies)) < 0.01, latencies
    assert all(log.command('left', s) == 20.0 for s in followed)
    assert 'right' not in log.arrivals


@pytest.mark.parametrize('args,message', [
    (('-p', 'finger:=middle'), 'finger must be one of'),
    (('-p', 'design.length:=94.0'), '94 mm is 0.094 m'),
    (('-p', 'control_rate:=5.0'), 'control_rate'),
    (('-p', 'motor_lag:=0.5'), 'motor_lag'),
])
def test_controller_refuses_bad_parameters_at_start(tmp_path, args, message):
    stack = Stack(next_domain_id(), tmp_path)
    proc = stack.start('controller', 'controller', *args)
    assert proc.wait(timeout=60) == 1
    assert message in stack.log('controller')


def test_step_to_90_degrees_settles_on_both_fingers(gripper):
    target = math.pi / 2
    t0 = time.monotonic()
    gripper.send(target)
    time.sleep(6.0)
    for f in FINGERS:
        rows = gripper.angles(f, t0)
        settle = settling_time(rows[:, 0] - t0, rows[:, 1], target)
        final = rows[rows[:, 0] > rows[-1, 0] - 0.5, 1].mean()
        with gripper.probe.lock:
            peak = max(p for t, p in gripper.pressure[f] if t >= t0)
        assert settle < 4.0, f'{f}: 2 % settling {settle:.2f} s'
        assert abs(math.degrees(final - target)) < 1.0, f'{f}: final {math.degrees(final):.2f}'
        assert peak < DESIGN.safe_pressure, f'{f}: peak pressure {peak:.0f} Pa'
    # sim_plant reports how long after its sample each command took effect: the live
    # loop's latency (positive, and well inside a control period on a machine like this).
    reports = gripper.diag('sim_plant: left finger', t0)
    assert reports, 'no diagnostics from sim_plant'
    values = {kv.key: float(kv.value) for kv in reports[-1][1].values
              if kv.key.startswith('command_latency')}
    assert 0.0 < values['command_latency_p50_s'] <= values['command_latency_p99_s'] <= \
        values['command_latency_max_s'] < 0.1, values
    # The motors are the identified 10 ms ones: the controllers must not read a slow
    # motor, even from the commands their own planning held back (counted, and left out
    # of the estimate), and they say how sure they are.
    for f in FINGERS:
        reports = gripper.diag(f'controller: {f} finger', t0)
        assert reports, f'no diagnostics from the {f} controller'
        loop = {kv.key: kv.value for kv in reports[-1][1].values}
        lag, spread = float(loop['motor_lag_estimate_s']), float(loop['motor_lag_estimate_std_s'])
        assert 0.0 < lag < 0.01 + SLOW_MOTOR_MARGIN, loop
        assert 0.0 < spread < 0.02, loop
        assert int(loop['late_commands']) >= 0 and int(loop['missed_periods']) >= 0


def test_nan_and_out_of_range_setpoints_change_nothing(gripper):
    target = math.pi / 2
    gripper.send(target)
    time.sleep(1.0)
    t0 = time.monotonic()
    for bad in (math.nan, math.inf, -0.5, 10.0):
        gripper.send(bad)
    time.sleep(2.5)
    for f in FINGERS:
        rows = gripper.angles(f, t0)
        assert np.all(np.abs(np.degrees(rows[:, 1] - target)) < 2.0), f
        reports = gripper.diag(f'controller: {f} finger', t0 + 1.2)
        assert reports, f'no diagnostics from the {f} controller'
        values = {kv.key: kv.value for kv in reports[-1][1].values}
        assert float(values['reference_rad']) == pytest.approx(target, abs=1e-4)
        assert int(values['rejected_inputs']) >= 4
        assert 'setpoint' in values['last_rejection']
    log = gripper.stack.log('controller_left')
    assert 'rejected setpoint' in log and 'must be finite' in log


def test_square_wave_is_tracked(gripper):
    # 0 <-> 60 deg, 4 s period.  Closing is pump-driven and must arrive; opening is
    # the finger's own elastic return (the syringe cannot pull below ambient from its
    # rest position and the sensor cannot read vacuum), whose 2 % time for design1 is
    # about 2.5 s, so an opening edge must be well on its way, monotonically.
    low, high = 0.0, math.radians(60.0)
    half = 2.0
    closing, opening = [], []
    for k in range(4):
        value = high if k % 2 == 0 else low
        start = time.monotonic()
        gripper.send(value)
        time.sleep(half)
        for f in FINGERS:
            # The half period's end: a closing edge that starts from a finger still
            # falling settles in about 1.65 s in-process, so the last 0.15 s are the
            # margin a live loop on a shared machine needs (0.3 s left 0.05 s: one CI run
            # caught an edge 3.5 deg short at 1.7 s).
            end = gripper.angles(f, start + half - 0.15)
            error = float(np.max(np.abs(np.degrees(end[:, 1] - value))))
            if value == high:
                closing.append(error)
            else:
                opening.append(error)
                rows = gripper.angles(f, start + 0.3)
                smooth = np.convolve(rows[:, 1], np.ones(10) / 10, mode='valid')
                assert np.all(np.diff(smooth) < math.radians(0.5)), f'{f}: opening not monotonic'
    assert max(closing) < 2.0, f'closing edges: end-of-half-period errors {closing} deg'
    assert max(opening) < 0.25 * 60.0, f'opening edges: end-of-half-period errors {opening} deg'


def test_parameters_are_validated_on_set(gripper):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, SetParameters

    client = gripper.probe.node.create_client(SetParameters,
                                              f'{NS}/controller_left/set_parameters')
    assert client.wait_for_service(timeout_sec=10.0)

    def set_double(name: str, value: float):
        req = SetParameters.Request(parameters=[Parameter(
            name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                            double_value=value))])
        future = client.call_async(req)
        gripper.probe.wait_for(future.done, 10.0, f'set {name}')
        return future.result().results[0]

    # The spec's range is the descriptor's: rclpy refuses before the node sees it.
    bad = set_double('weights.angle', -1.0)
    assert not bad.successful and 'weights.angle' in bad.reason and 'range' in bad.reason
    fixed = set_double('design.length', 0.2)
    assert not fixed.successful and 'read-only' in fixed.reason
    describe = gripper.probe.node.create_client(
        DescribeParameters, f'{NS}/controller_left/describe_parameters')
    assert describe.wait_for_service(timeout_sec=10.0)
    future = describe.call_async(DescribeParameters.Request(
        names=['weights.angle', 'finger', 'design.length']))
    gripper.probe.wait_for(future.done, 10.0, 'describe_parameters')
    angle, finger, length = future.result().descriptors
    assert 'angle error' in angle.description and '[rad]' in angle.description
    assert angle.floating_point_range[0].from_value == pytest.approx(1.0e-4)
    assert not angle.read_only and finger.read_only and length.read_only
    assert 'left, right' in finger.additional_constraints
    good = set_double('weights.angle', math.radians(0.8))
    assert good.successful, good.reason
    # The loop keeps running after a good change.
    t0 = time.monotonic()
    time.sleep(0.5)
    with gripper.probe.lock:
        assert sum(1 for t, _ in gripper.commands['left'] if t > t0) > 20
