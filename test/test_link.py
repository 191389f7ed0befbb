# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Host link, device model and calibration, without ROS or a port."""

import math
import re

import numpy as np
import pytest
from spa_gripper.core.errors import ConfigError
from spa_gripper.core.hardware.calibration import fit_flex, FlexCalibration, PressureCalibration
from spa_gripper.core.hardware.link import HostLink
from spa_gripper.core.hardware.protocol import decode_sensor, FrameDecoder, FrameType
from spa_gripper.core.sim.firmware import DeviceModel, STATUS_WATCHDOG
from spa_gripper.core.sim.plant import GripperPlant, SensorModel, Sensors
from spa_gripper.tools.calibrate_flex import main as calibrate_main
import yaml


def _link(**kw) -> HostLink:
    return HostLink([FlexCalibration()] * 2, [PressureCalibration()] * 2, 100.0, **kw)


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
    readings = link.receive(device.sample(0.05, 0.01), 0.05)
    assert len(readings) == 1 and len(readings[0].angles) == 2


def test_device_watchdog_stops_the_pumps_unless_broken(designs, pump):
    plant = GripperPlant(designs['design1'], pump)
    device = DeviceModel(plant, watchdog=0.2)
    link = _link()
    link.set_command(0, 20.0, 0.0)
    device.receive(link.pump_frame(0.0), 0.0)
    assert device.applied_speeds(0.19) == [20.0, 0.0]
    assert device.applied_speeds(0.21) == [0.0, 0.0]
    assert device.counters.watchdog_trips == 1
    frame = FrameDecoder().feed(device.sample(0.21, 0.01))[0]
    assert decode_sensor(frame.payload).status & STATUS_WATCHDOG
    broken = DeviceModel(GripperPlant(designs['design1'], pump), ignore_watchdog=True)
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
    device = DeviceModel(GripperPlant(designs['design1'], pump))
    link = _link()
    frames = [device.sample(0.01 * k, 0.01) for k in range(10)]
    link.receive(b''.join(f for k, f in enumerate(frames) if k not in (3, 4, 7)), 1.0)
    assert link.counters.lost_frames == 3
    assert link.counters.sensor_frames == 7


def test_frames_cross_a_pyserial_url_port(designs, pump):
    import serial
    port = serial.serial_for_url('loop://', timeout=0.5)
    device = DeviceModel(GripperPlant(designs['design1'], pump, seed=1))
    port.write(b'\x00garbage' + device.sample(0.0, 0.01) + device.sample(0.01, 0.01))
    link = _link()
    readings = link.receive(port.read(200), 1.0)
    assert len(readings) == 2
    assert link.counters.discarded_bytes + link.decoder.stats.discarded_bytes == 8
    port.close()


def test_duplicate_frames_are_dropped_and_counted(designs, pump):
    device = DeviceModel(GripperPlant(designs['design1'], pump))
    link = _link()
    a, b = device.sample(0.0, 0.01), device.sample(0.01, 0.01)
    readings = link.receive(a * 10 + b * 3, 1.0)
    assert len(readings) == 2
    assert link.counters.duplicate_frames == 11
    assert link.counters.lost_frames == 0
