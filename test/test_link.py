# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Host link, device model and calibration, without ROS or a port."""

import math
import re

import numpy as np
import pytest
from spa_gripper.core.errors import ConfigError
from spa_gripper.core.hardware.calibration import fit_flex, FlexCalibration, PressureCalibration
from spa_gripper.core.hardware.link import DeviceClock, HostLink, LinkState
from spa_gripper.core.hardware.protocol import (
    decode_pump, decode_sensor, encode_frame, encode_pump, encode_sensor, ErrorCode, FrameDecoder,
    FrameType, SensorSample, StatusFlag)
from spa_gripper.core.sim.firmware import DeviceModel
from spa_gripper.core.sim.plant import GripperPlant, SensorModel, Sensors
from spa_gripper.tools.calibrate_flex import main as calibrate_main
import yaml


def _link(**kw) -> HostLink:
    return HostLink([FlexCalibration()] * 2, [PressureCalibration()] * 2, 100.0, **kw)


def _device(designs, pump, seed: int = 0, **kw) -> DeviceModel:
    """A device that sends STATUS only in reply to HELLO (the frames below stay SENSOR only)."""
    return DeviceModel(GripperPlant(designs['design1'], pump, seed=seed), status_period=math.inf,
                       **kw)


def _session(link: HostLink, device: DeviceModel, now: float = 0.0) -> None:
    """Open, HELLO, and the device's VERSION and STATUS back: the host may stream."""
    link.restart()
    link.receive(b''.join(device.receive(link.hello_frame(now), now)), now)


def _speeds(pump_frame: bytes) -> tuple:
    """Return the speeds (rad/s) of one encoded PUMP frame."""
    return decode_pump(FrameDecoder().feed(pump_frame)[0].payload)


def _sensor(device: DeviceModel, now: float, dt: float = 0.01) -> bytes:
    return b''.join(device.sample(now, dt))


def test_default_calibrations_invert_the_simulated_sensors():
    sensors = Sensors(SensorModel(), np.random.default_rng(0))
    flex, pressure = FlexCalibration(), PressureCalibration()
    for counts in (0, 100, 460, 1023):
        assert flex.angle(counts) == pytest.approx(sensors.flex_angle(counts))
        assert pressure.gauge(counts) == pytest.approx(sensors.pressure_gauge(counts))
    with pytest.raises(ValueError):
        flex.angle(2000)


def test_flex_fit_recovers_a_polynomial_and_reports_residuals():
    counts = np.linspace(100, 700, 25)
    truth = (-0.3, 3.5e-3, 1.0e-6)
    angles = np.polynomial.polynomial.polyval(counts, truth)
    fit = fit_flex(counts, angles, degree=2)
    np.testing.assert_allclose(fit.calibration.coefficients, truth, rtol=1e-6, atol=1e-9)
    assert fit.rms < 1e-9
    with pytest.raises(ConfigError):
        fit_flex([1, 2], [0.1, 0.2], degree=1)
    with pytest.raises(ConfigError):
        fit_flex([5, 5, 5, 5], [0.1, 0.2, 0.3, 0.4])


def test_calibrate_flex_writes_the_driver_params(tmp_path, capsys):
    csv = tmp_path / 'pairs.csv'
    rows = ['counts,angle_deg'] + [f'{c},{(c - 100) * 0.25 + 0.1 * (-1) ** k}'
                                   for k, c in enumerate(range(100, 500, 40))]
    csv.write_text('\n'.join(rows) + '\n')
    out = tmp_path / 'driver.yaml'
    out.write_text(yaml.safe_dump({'sensor_driver': {'ros__parameters': {'port': '/dev/x'}}}))
    assert calibrate_main([str(csv), '--finger', 'left', '--output', str(out)]) == 0
    params = yaml.safe_load(out.read_text())['sensor_driver']['ros__parameters']
    assert params['port'] == '/dev/x'
    c0, c1 = params['left']['flex_coefficients']
    assert c1 == pytest.approx(math.radians(0.25), rel=1e-3)
    rms = float(re.search(r'residuals: rms ([0-9.]+) deg', capsys.readouterr().out).group(1))
    assert 0.05 < rms <= 0.1  # the +-0.1 deg alternation, less what a line absorbs
    bad = tmp_path / 'bad.csv'
    bad.write_text('x,y\n1,2\n')
    assert calibrate_main([str(bad), '--finger', 'left', '--output', str(out)]) == 2


def test_host_and_device_talk(designs, pump):
    plant = GripperPlant(designs['design1'], pump, seed=3)
    device = DeviceModel(plant)
    link = _link()
    replies = device.receive(link.hello_frame(), 0.0)
    link.receive(b''.join(replies), 0.0)
    assert link.version is not None and link.version.fingers == 2
    link.set_command(0, 30.0, 0.0)
    device.receive(link.pump_frame(0.0), 0.0)
    assert device.applied_speeds(0.05) == [30.0, 0.0]
    readings = link.receive(b''.join(device.sample(0.05, 0.01)), 0.05)
    assert len(readings) == 1 and len(readings[0].angles) == 2
    assert readings[0].healthy() == (0, 1) and readings[0].stamp == 0.05
    assert link.device_status is not None and link.counters.status_frames == 1


def test_device_watchdog_stops_the_pumps_unless_broken(designs, pump):
    plant = GripperPlant(designs['design1'], pump)
    device = DeviceModel(plant, watchdog=0.2)
    link = _link()
    _session(link, device)
    link.set_command(0, 20.0, 0.0)
    device.receive(link.pump_frame(0.0), 0.0)
    assert device.applied_speeds(0.19) == [20.0, 0.0]
    assert device.applied_speeds(0.21) == [0.0, 0.0]
    assert device.counters.watchdog_trips == 1
    frames = FrameDecoder().feed(b''.join(device.sample(0.21, 0.01)))
    sensor = [f for f in frames if f.frame_type == FrameType.SENSOR][0]
    assert decode_sensor(sensor.payload).status & StatusFlag.WATCHDOG
    broken = DeviceModel(GripperPlant(designs['design1'], pump), ignore_watchdog=True)
    link.set_command(0, 20.0, 0.0)
    broken.receive(link.pump_frame(0.0), 0.0)
    assert broken.applied_speeds(5.0)[0] == 20.0


def test_host_zeroes_stale_commands_and_a_stale_link():
    link = _link(command_timeout=0.2)
    assert link.set_command(0, 500.0, 0.0) == 100.0   # clipped to the motor limit
    with pytest.raises(ValueError):
        link.set_command(0, math.nan, 0.0)
    with pytest.raises(ValueError):
        link.set_command(5, 1.0, 0.0)
    assert link.commands(0.1) == [100.0, 0.0]
    assert link.commands(0.3) == [0.0, 0.0]
    frame = FrameDecoder().feed(link.pump_frame(0.1, link_timeout=0.1))[0]
    assert frame.frame_type == FrameType.PUMP and frame.payload == b'\x00' * 4  # no SENSOR yet


def test_sequence_gaps_count_lost_frames(designs, pump):
    device = _device(designs, pump)
    link = _link()
    frames = [_sensor(device, 0.01 * k) for k in range(10)]
    link.receive(b''.join(f for k, f in enumerate(frames) if k not in (3, 4, 7)), 1.0)
    assert link.counters.lost_frames == 3
    assert link.counters.sensor_frames == 7


def test_frames_cross_a_pyserial_url_port(designs, pump):
    import serial
    port = serial.serial_for_url('loop://', timeout=0.5)
    device = _device(designs, pump, seed=1)
    link = _link()
    _session(link, device)
    port.write(b'\x00garbage' + _sensor(device, 0.0) + _sensor(device, 0.01))
    readings = link.receive(port.read(200), 0.02)
    assert len(readings) == 2
    assert link.counters.discarded_bytes + link.decoder.stats.discarded_bytes == 8
    port.close()


def test_duplicate_frames_are_dropped_and_counted(designs, pump):
    device = _device(designs, pump)
    link = _link()
    _session(link, device)
    a, b = _sensor(device, 0.0), _sensor(device, 0.01)
    readings = link.receive(a * 10 + b * 3, 0.02)
    assert len(readings) == 2
    assert link.counters.duplicate_frames == 11
    assert link.counters.lost_frames == 0


def test_nothing_is_published_before_a_compatible_version(designs, pump):
    device = _device(designs, pump)
    link = _link()
    assert link.receive(_sensor(device, 0.0), 0.0) == []      # streaming before HELLO
    assert link.last_reading is not None and not link.compatible
    for claim, problem in (((1, 2), 'device speaks protocol 1, this host 2'),
                           ((2, 3), 'device has 3 fingers, 2 configured')):
        device.claimed_version = claim
        _session(link, device)
        assert link.version_problem == problem and not link.compatible
        assert link.receive(_sensor(device, 0.01), 0.01) == []
    device.claimed_version = None
    _session(link, device)
    assert link.compatible and len(link.receive(_sensor(device, 0.02), 0.02)) == 1
    link.disconnect()
    assert link.version is None and link.device_status is None and not link.compatible


def test_hello_is_repeated_until_version_arrives(designs, pump):
    device = _device(designs, pump)
    device.deaf_hellos = 2          # the bootloader after the port opened
    link = _link(hello_interval=0.5)
    assert link.hello_due(0.0)
    sent = 0
    for k in range(40):
        now = 0.05 * k
        if link.hello_due(now):
            sent += 1
            link.receive(b''.join(device.receive(link.hello_frame(now), now)), now)
    assert link.compatible and sent == 3 and link.counters.hellos_sent == 3
    assert not link.hello_due(10.0)


def test_a_pressure_reading_below_the_sensor_floor_is_a_fault_not_atmospheric(designs, pump):
    calibration = PressureCalibration()
    assert calibration.fault(102) == '' and calibration.gauge(102) == 0.0   # 0.5 V: zero
    assert calibration.fault(85) == '' and calibration.gauge(85) == 0.0     # within 2 %
    assert 'floor: open wire' in calibration.fault(80)                      # 0.39 V
    assert 'ceiling' in calibration.fault(945) and calibration.fault(940) == ''
    device = _device(designs, pump)
    link = _link()
    _session(link, device)
    device.stuck_pressure[0] = 0    # the left sensor's wire is open
    replies = device.sample(0.0, 0.01)
    readings = link.receive(b''.join(replies), 0.0)
    assert len(readings) == 1 and readings[0].healthy() == (1,)
    assert 'open wire' in readings[0].faults[0] and link.counters.sensor_faults == 1
    assert readings[0].status & StatusFlag.PRESSURE_RANGE
    assert link.last_device_error.code == ErrorCode.PRESSURE_SENSOR
    assert link.last_device_error.detail == 0
    assert 'flex reading 1023 at a rail' in FlexCalibration().fault(1023)


def test_status_frames_carry_the_device_counters(designs, pump):
    device = _device(designs, pump)
    good = encode_frame(FrameType.HEARTBEAT, 1)
    bad_crc = good[:-1] + bytes([good[-1] ^ 0xFF])
    oversize = b'\xa5\x5a\x02\x20\x02\x00\x50' + b'\x00' * 10
    wrong_length = encode_frame(FrameType.PUMP, 3, b'\x00' * 6)
    unknown = encode_frame(0x42, 4)
    errors = device.receive(bad_crc + oversize + wrong_length + unknown, 0.0)
    link = _link()
    _session(link, device, 0.5)
    status = link.device_status
    assert (status.bad_crc, status.bad_length, status.bad_payload, status.unknown_type) == \
        (1, 1, 1, 1)
    codes = [FrameDecoder().feed(e)[0].payload[0] for e in errors]
    assert codes == [ErrorCode.BAD_PAYLOAD, ErrorCode.UNKNOWN_TYPE]


def test_samples_buffered_during_a_host_stall_are_dropped_not_restamped(designs, pump):
    device = _device(designs, pump)
    link = _link()
    _session(link, device)
    assert len(link.receive(_sensor(device, 0.0), 0.0, max_age=0.1)) == 1
    backlog = b''.join(_sensor(device, 0.01 * k) for k in range(1, 41))  # 0.01 .. 0.40 s
    kept = link.receive(backlog, 0.45, max_age=0.1)
    # Judged by the device clock against the newest sample: its last 0.1 s is kept.
    assert link.counters.stale_dropped + len(kept) == 40 and 10 <= len(kept) <= 11
    assert all(0.40 - r.stamp <= 0.1 + 1e-9 for r in kept)
    assert kept[-1].stamp == pytest.approx(0.40, abs=1e-4)


@pytest.mark.parametrize('rate', [0.7, 0.995, 1.0, 1.005, 1.3])
def test_a_device_clock_slower_or_faster_than_the_host_is_followed(rate):
    # A resonator 0.5 % off, or a simulated device running behind real time (simavr on a
    # loaded host ran at about 0.8): every sample stays publishable, stamped within a few
    # ms of when it was taken, for a minute.
    rng = np.random.default_rng(1)
    clock = DeviceClock()
    errors = []
    for k in range(6000):
        taken = 0.01 * k / rate + 5.0                  # host time of the device's k-th sample
        received = taken + 0.0005 + rng.exponential(0.002)
        errors.append(clock.stamp(10_000 * k, received) - taken)
    errors = np.abs(errors[300:])                      # after the first 3 s
    assert errors.max() < 0.015 and np.median(errors) < 0.003, (errors.max(), np.median(errors))


def test_after_a_host_stall_on_a_slow_device_clock_the_backlog_is_dropped_and_the_rest_kept():
    clock = DeviceClock()
    rate = 0.8
    for k in range(300):                               # 3.75 s of a device at 0.8x
        clock.stamp(10_000 * k, 0.01 * k / rate + 0.001)
    # The host stalls 0.5 s, then reads the backlog in one burst.
    burst_at = 0.01 * 340 / rate + 0.001
    ages = [burst_at - clock.stamp(10_000 * k, burst_at) for k in range(300, 341)]
    assert ages[0] > 0.45 and ages[-1] < 0.01, (ages[0], ages[-1])
    assert all(a > b for a, b in zip(ages, ages[1:]))


def test_a_device_that_restarts_on_the_open_port_streams_again_with_a_fresh_clock(designs, pump):
    device = _device(designs, pump)
    link = _link()
    _session(link, device)
    for k in range(300):
        assert len(link.receive(_sensor(device, 0.01 * k), 0.01 * k + 0.001, 0.1)) == 1
    # A brown-out at 3 s: sequence from 1 and clock from 0 (the host's alignment is wrong).
    device.reset(3.0)
    now = 3.0
    published = []
    while now < 4.0 and not published:
        now += 0.01
        published = link.receive(_sensor(device, now), now + 0.001, 0.1)
        if link.hello_due(now):
            link.receive(b''.join(device.receive(link.hello_frame(now), now)), now + 0.001)
    assert published and now < 3.0 + 0.5
    assert link.counters.device_restarts == 1 and link.counters.stale_dropped == 0
    assert abs(published[0].stamp - now) < 0.01
    assert link.state(now + 0.001, 0.1) == LinkState.STREAMING


def test_a_device_restart_holds_the_pumps_at_zero_until_it_says_version_again(designs, pump):
    device = _device(designs, pump)
    link = _link()
    _session(link, device)
    link.receive(_sensor(device, 0.0), 0.001, 0.1)
    link.set_command(0, 20.0, 0.005)
    assert _speeds(link.pump_frame(0.006))[0] == 20.0
    device.reset(0.01)
    link.receive(_sensor(device, 0.02), 0.021, 0.1)
    link.set_command(0, 20.0, 0.022)
    assert _speeds(link.pump_frame(0.023)) == (0.0, 0.0)


def test_an_incompatible_device_is_sent_only_zero_speeds(designs, pump):
    device = _device(designs, pump)
    device.claimed_version = (3, 2)
    link = _link()
    _session(link, device)
    assert link.version_problem
    for k in range(20):
        now = 0.01 * k
        link.receive(_sensor(device, now), now + 0.001, 0.1)
        link.set_command(0, 30.0, now + 0.002)
        assert _speeds(link.pump_frame(now + 0.003, 0.1)) == (0.0, 0.0)
    assert link.state(0.2, 0.1) == LinkState.INCOMPATIBLE


def test_a_host_that_reads_in_late_bursts_publishes_only_each_bursts_fresh_tail(
        designs, pump):
    device = _device(designs, pump)
    link = _link()
    _session(link, device)
    assert len(link.receive(_sensor(device, 0.0), 0.001, 0.1)) == 1
    kept = []
    for burst in range(1, 6):                          # the host reads every 0.3 s
        first = 30 * burst - 29
        backlog = b''.join(_sensor(device, 0.01 * k) for k in range(first, first + 30))
        kept.append(len(link.receive(backlog, 0.3 * burst + 0.001, 0.1)))
        assert link.state(0.3 * burst + 0.002, 0.1) == LinkState.STREAMING
    # Each burst's last 0.1 s of samples (10 or 11, as the float times round) are kept.
    assert all(10 <= k <= 11 for k in kept) and link.counters.stale_dropped == 150 - sum(kept)


def test_a_command_answering_an_old_sample_is_refused_and_one_in_force_expires():
    link = _link(command_deadline=0.1)
    assert link.set_command(0, 10.0, now=1.0, measured_at=0.95) == 10.0
    assert link.commands(1.04) == [10.0, 0.0]
    assert link.commands(1.06) == [0.0, 0.0]           # its sample is now 0.11 s old
    assert link.counters.expired_commands == 1
    assert link.set_command(1, 10.0, now=2.0, measured_at=1.85) == 0.0   # late on arrival
    assert link.counters.late_commands_refused == 1 and link.commands(2.0) == [0.0, 0.0]
    assert link.set_command(1, 0.0, now=2.0, measured_at=math.nan) == 0.0   # zero: always


def test_the_device_clock_is_unwrapped_and_aligned_to_the_least_delayed_sample():
    clock = DeviceClock()
    assert clock.stamp(0xFFFF0000, 100.0) == 100.0
    late = clock.stamp(0xFFFF0000 + 10000, 100.05)     # 10 ms later, read 40 ms late
    assert late == pytest.approx(100.01)
    after_wrap = clock.stamp(5000, 100.08)              # past 2^32 us
    assert after_wrap == pytest.approx(100.0 + (0x10000 + 5000) * 1e-6)


def test_a_stale_command_is_zeroed_and_counted_once():
    link = _link(command_timeout=0.2, command_deadline=1.0)
    link.set_command(0, 10.0, 0.0)
    for now in (0.3, 0.4, 0.5, 5.0):
        assert link.commands(now) == [0.0, 0.0]
    assert link.counters.stale_command_zeroed == 1


def test_rejected_frames_say_why(designs, pump):
    link = _link()
    device = _device(designs, pump)
    _session(link, device)
    three = SensorSample(0, 0, (100, 100, 100), (102, 102, 102))
    assert link.receive(encode_frame(FrameType.SENSOR, 50, encode_sensor(three)), 0.0) == []
    assert link.last_rejection == 'SENSOR payload of 17 bytes, 13 expected for 2 fingers'
    assert link.counters.bad_payloads == 1


def test_pump_speeds_round_half_away_from_zero():
    assert decode_pump(encode_pump([0.005, -0.005, 0.015, -0.0149])) == \
        pytest.approx((0.01, -0.01, 0.02, -0.01))


def test_a_device_held_up_for_a_while_is_aligned_afresh_within_a_few_slices():
    # A simulated device starved of CPU (or a clock set back): from 3 s on, its clock has
    # lost 150 ms against the host's, for good.
    clock = DeviceClock()
    errors = []
    for k in range(600):
        taken = 0.01 * k + (0.15 if k >= 300 else 0.0)
        errors.append(clock.stamp(10_000 * k, taken + 0.001) - taken)
    assert max(abs(e) for e in errors[:300]) < 0.005
    assert max(abs(e) for e in errors[340:]) < 0.005, max(abs(e) for e in errors[340:])


def test_a_restart_inside_one_read_is_not_judged_by_the_old_clock(designs, pump):
    # The old session's last frame and the new session's first in one read (seen live: every
    # later frame was dropped as 1918 s old, the old session's newest device time).
    device = _device(designs, pump)
    link = _link()
    _session(link, device)
    for k in range(300):
        assert len(link.receive(_sensor(device, 0.01 * k), 0.01 * k + 0.001, 0.1)) == 1
    last_old = _sensor(device, 3.0)
    device.reset(3.0)
    now = 3.01
    link.receive(last_old + _sensor(device, now), now + 0.001, 0.1)
    published = []
    while now < 4.0 and not published:
        now += 0.01
        published = link.receive(_sensor(device, now), now + 0.001, 0.1)
        if link.hello_due(now):
            link.receive(b''.join(device.receive(link.hello_frame(now), now)), now + 0.001)
    assert published and now < 3.0 + 0.5, link.counters
    assert link.counters.device_restarts == 1 and link.counters.stale_dropped == 0
