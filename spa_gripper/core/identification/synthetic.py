# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Synthetic step experiments on fingers drawn from a design's family (simulated P1-P7)."""

from __future__ import annotations

import math
from typing import List, Optional, Tuple

import numpy as np
from spa_gripper.core.errors import IdentificationError
from spa_gripper.core.identification.records import StepExperiment


# -- synthetic experiments -----------------------------------------------------------------
STEP_ANGLE = math.radians(60.0)
"""Nominal angle of the default identification step, rad (mid-range: linear, no end stop)."""


def default_step_duration(design) -> float:
    """
    Length of the default step record, s: at least 8 s and ten time constants 1 / (zeta wn).

    A record that ends before the response settles leaves the static gain and the
    damping trading against each other (slow Design 2 needs about 15 s).
    """
    wn = design.identified_natural_frequency
    return max(8.0, 10.0 / (design.damping_ratio * wn))


def default_step_pressure(design) -> float:
    """
    Gauge pressure of the default step, Pa: 60 deg on the nominal gain, at most 70 % of safe.

    (The paper stepped 0.06 MPa; on Design 1's assumed gain that bends past the
    finger's 120 deg range, so the step is set by angle instead.)
    """
    return min(STEP_ANGLE / design.static_gain, 0.7 * design.safe_pressure)


def simulate_step_experiments(design, pump, count: int = 7, seed: int = 0,
                              step_pressure: Optional[float] = None, pre_time: float = 0.5,
                              duration: Optional[float] = None, sensor_model=None
                              ) -> Tuple[List[StepExperiment], list]:
    """
    Open-loop pressure-step runs of fingers drawn from the design's family (the paper's P1-P7).

    Each run draws a new finger truth (wn, zeta, gain) and new sensor noise, holds
    the pump at rest for ``pre_time`` and then servoes the pressure to
    ``step_pressure`` (default: :func:`default_step_pressure`) with the open-loop
    pressure servo for ``duration`` (default: :func:`default_step_duration`), recording
    at the sensor rate.

    Returns
    -------
    tuple
        (experiments, truths): the runs and the :class:`~spa_gripper.core.sim.plant.FingerTruth`
        behind each.

    """
    from spa_gripper.core.control.baselines import OpenLoopController
    from spa_gripper.core.control.finger_controller import ControllerConfig
    from spa_gripper.core.sim.plant import FingerTruth, GripperPlant, SensorModel

    if count < 1:
        raise IdentificationError(f'count must be >= 1, got {count}')
    if step_pressure is None:
        step_pressure = default_step_pressure(design)
    if duration is None:
        duration = default_step_duration(design)
    if not 0.0 < step_pressure <= 0.95 * design.safe_pressure:
        raise IdentificationError(f'step pressure {step_pressure} Pa must lie in (0, 95 % of '
                                  f'the safe {design.safe_pressure} Pa]')
    sensors = sensor_model or SensorModel()
    dt = sensors.sample_period
    config = ControllerConfig(design, pump)
    rng = np.random.default_rng(seed)
    experiments, truths = [], []
    for k in range(count):
        truth = FingerTruth.draw(design, rng)
        plant = GripperPlant(design, pump, ('finger',), seed=int(rng.integers(2 ** 31)),
                             truths=[truth], sensor_model=sensors)
        servo = OpenLoopController(config)
        n = int(round((pre_time + duration) / dt))
        rows = np.empty((n, 4))
        for i in range(n):
            t = i * dt
            m = plant.measure()[0]
            servo.target_pressure = step_pressure if t >= pre_time else 0.0
            cmd = servo.step(m.theta, m.pressure, t)
            plant.set_command('finger', cmd)
            rows[i] = (t, cmd, m.theta, m.pressure)
            plant.advance(dt)
        experiments.append(StepExperiment(f'P{k + 1}', rows[:, 0], rows[:, 1], rows[:, 2],
                                          rows[:, 3], 'motor_speed'))
        truths.append(truth)
    return experiments, truths
