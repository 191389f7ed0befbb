# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Closed-loop simulation faster than real time, and step-response metrics.

The same :class:`~spa_gripper.core.sim.plant.GripperPlant` backs ``sim_plant``; here
it runs in a plain loop with the controllers called once per sensor sample.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable, Dict, List, Sequence

import numpy as np
from spa_gripper.core.sim.plant import GripperPlant


@dataclass
class Trace:
    """Time series of one finger (SI units)."""

    time: np.ndarray
    theta: np.ndarray          # true angle, rad
    theta_measured: np.ndarray
    pressure: np.ndarray       # true gauge pressure, Pa
    command: np.ndarray        # motor speed, rad/s
    reference: np.ndarray      # setpoint in force, rad


def simulate(plant: GripperPlant, controllers: Dict[str, object], duration: float,
             setpoints: Callable[[float], float],
             command_delay: float = 0.0) -> Dict[str, Trace]:
    """
    Run ``controllers`` (one per finger name) against ``plant`` for ``duration`` s.

    Parameters
    ----------
    plant : GripperPlant
        The truth.
    controllers : dict
        Finger name to a controller with ``set_setpoint`` and ``step``.
    duration : float
        Simulated time, s.
    setpoints : callable
        ``setpoints(t)`` gives the angle setpoint (rad) at time ``t``; a new
        value is passed to every controller when it changes.
    command_delay : float
        Time from each sample to its commands taking effect, s, in [0, sample period):
        the live loop's latency (DDS, the executors; ``sim_plant`` reports it as
        ``command_latency_*`` in its diagnostics).  0 applies them at the sample.

    Returns
    -------
    dict
        Finger name to its :class:`Trace`.

    """
    dt = plant.sensors.model.sample_period
    if not (math.isfinite(command_delay) and 0.0 <= command_delay < dt):
        raise ValueError(f'command_delay must lie in [0, {dt}) s, got {command_delay}')
    n = int(round(duration / dt))
    names = list(controllers)
    idx = [plant.index(name) for name in names]
    rec = {name: np.zeros((n, 6)) for name in names}
    current = math.nan
    for k in range(n):
        t = plant.time
        sp = setpoints(t)
        if sp != current:
            current = sp
            for c in controllers.values():
                c.set_setpoint(sp, t)
        meas = plant.measure()
        for name, i in zip(names, idx):
            m = meas[i]
            cmd = controllers[name].step(m.theta, m.pressure, t)
            f = plant.fingers[i]
            rec[name][k] = (t, f.state.theta, m.theta, f.pressure, cmd, sp)
        plant.advance(command_delay)
        for name in names:
            plant.set_command(name, float(rec[name][k, 4]))
        plant.advance(dt - command_delay)
    return {name: Trace(*rec[name].T) for name in names}


@dataclass(frozen=True)
class StepMetrics:
    """
    Step-response figures of one trace.

    Attributes
    ----------
    final : float
        Mean true angle over the last 0.5 s, rad.
    rise_time : float
        10-90 % rise time, s.
    settling_time : float
        2 % settling time: from the step until the angle last enters
        ``target (1 +- 0.02)`` and stays, s.
    overshoot : float
        ``(max - target) / target``, fraction (0 if none).
    peak_pressure : float
        Highest true gauge pressure, Pa.

    """

    final: float
    rise_time: float
    settling_time: float
    overshoot: float
    peak_pressure: float


def settling_time(times: Sequence[float], values: Sequence[float], target: float,
                  band: float = 0.02) -> float:
    """
    Return the ``band`` settling time of a sampled response.

    Parameters
    ----------
    times : sequence of float
        Sample times, s, measured from the step.
    values : sequence of float
        The response, rad.
    target : float
        The step's final value, rad.
    band : float
        Relative band, 0.02 for the 2 % settling time.

    Returns
    -------
    float
        The time of the first sample after the last one outside
        ``target (1 +- band)``: 0 if none is outside, ``inf`` if the last is.

    """
    y = np.asarray(values, dtype=float)
    outside = np.nonzero(np.abs(y - target) > band * abs(target))[0]
    if len(outside) == 0:
        return 0.0
    if outside[-1] == len(y) - 1:
        return math.inf
    return float(np.asarray(times, dtype=float)[outside[-1] + 1])


def step_metrics(trace: Trace, target: float, t_step: float = 0.0,
                 band: float = 0.02) -> StepMetrics:
    """Compute :class:`StepMetrics` of a step to ``target`` (rad) applied at ``t_step``."""
    sel = trace.time >= t_step
    t = trace.time[sel] - t_step
    y = trace.theta[sel]
    last = t >= t[-1] - 0.5
    final = float(np.mean(y[last]))

    def first_cross(level: float) -> float:
        hits = np.nonzero(y >= level)[0]
        return float(t[hits[0]]) if len(hits) else math.inf

    rise = first_cross(0.9 * target) - first_cross(0.1 * target)
    settling = settling_time(t, y, target, band)
    overshoot = max(0.0, (float(np.max(y)) - target) / target)
    return StepMetrics(final, rise, settling, overshoot, float(np.max(trace.pressure[sel])))


def mean_and_std(values: Sequence[float]) -> List[float]:
    """Return [mean, std] of finite values (nan when none)."""
    arr = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return [math.nan, math.nan]
    return [float(arr.mean()), float(arr.std())]
