# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""A live run's timing, recorded and replayed in the core simulation."""

import math

import numpy as np
import pytest
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.sim.closed_loop import simulate
from spa_gripper.core.sim.plant import GripperPlant
from spa_gripper.core.sim.timing_replay import (
    read_timing_log, replay, TimingLog, write_timing_log)

DT = 0.01


def _schedule(n: int, latency) -> TimingLog:
    """Samples every period; each finger's command ``latency(k)`` s after sample k."""
    samples = np.arange(n) * DT
    arrivals = {f: {round(float(s), 9): (float(s) + latency(k), math.nan)
                    for k, s in enumerate(samples)} for f in FINGERS}
    return TimingLog(0.0, samples, arrivals)


def _controllers(design, pump):
    return {f: FingerController(ControllerConfig(design, pump)) for f in FINGERS}


def test_a_regular_schedule_replays_as_the_delayed_simulation(designs, pump):
    # Samples on the period and every command 2.5 ms late: what simulate(command_delay)
    # does (the same seeded plant, sensor draws and controllers), to rounding: the sample
    # times are k dt here and summed periods there.
    design = designs['design4']
    target = math.radians(60.0)
    ref = simulate(GripperPlant(design, pump, seed=3), _controllers(design, pump), 1.5,
                   lambda t: 0.0 if t < 0.2 - 1e-9 else target, command_delay=0.0025)
    out = replay(GripperPlant(design, pump, seed=3), _controllers(design, pump),
                 _schedule(150, lambda k: 0.0025), [(0.0, 0.0), (0.2 - 1e-9, target)])
    for f in FINGERS:
        np.testing.assert_allclose(out[f].theta, ref[f].theta, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(out[f].command, ref[f].command, rtol=1e-9, atol=1e-9)


def test_late_commands_land_after_the_next_sample_and_are_told_late(designs, pump):
    # Commands 25 ms late from the setpoint on for three periods (the planning live):
    # they arrive in order after the samples that follow, and the controller counts them.
    design = designs['design4']
    late = {20: 0.025, 21: 0.016, 22: 0.007}
    controllers = _controllers(design, pump)
    out = replay(GripperPlant(design, pump, seed=3), controllers,
                 _schedule(60, lambda k: late.get(k, 0.002)), [(0.2 - 1e-9, math.radians(60.0))])
    assert all(c.late_commands == 3 for c in controllers.values())   # all over 5 ms
    on_time = replay(GripperPlant(design, pump, seed=3), _controllers(design, pump),
                     _schedule(60, lambda k: 0.002), [(0.2 - 1e-9, math.radians(60.0))])
    for f in FINGERS:
        assert out[f].time.size == 60
        # The move's first commands waited: the finger is behind the on-time one.
        assert out[f].theta[35] < on_time[f].theta[35]


def test_the_log_round_trips_and_bad_files_are_refused(tmp_path):
    events = [('sample', '', 0.0, math.nan, math.nan),
              ('command', 'left', 0.0023, 12.5, 0.0),
              ('command', 'left', 0.0051, 13.0, 0.0),      # a second one: the first counts
              ('sample', '', 0.0100002, math.nan, math.nan),
              ('command', 'right', 0.0131, -4.0, 0.0100002)]
    path = tmp_path / 'timing.csv'
    write_timing_log(path, 123.25, events)
    log = read_timing_log(path)
    assert log.epoch == 123.25
    np.testing.assert_array_equal(log.samples, [0.0, 0.0100002])
    assert log.latency('left', 0.0) == pytest.approx(0.0023)
    assert log.command('left', 0.0) == 12.5
    assert log.latency('right', 0.0100002) == pytest.approx(0.0030998)
    assert log.latency('right', 0.0) is None and math.isnan(log.command('right', 0.0))
    for text in ('event,finger\n', '# epoch_monotonic=1.0\nwrong,header\n',
                 '# epoch_monotonic=1.0\nevent,finger,plant_time_s,command_rad_s,'
                 'after_sample_s\nbogus,,1.0,,\n'):
        bad = tmp_path / 'bad.csv'
        bad.write_text(text)
        with pytest.raises(ValueError, match='timing log|unknown event'):
            read_timing_log(bad)
