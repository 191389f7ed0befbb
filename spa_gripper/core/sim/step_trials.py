# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's single-actuator tests in simulation: Table III's step trials and Fig. 9's square wave.

Shared by ``benchmarks/step_response.py`` and ``reproduce_paper``.  Each trial draws
one finger from the design's family (true wn and spread, zeta 0.6 +- 0.1, static
gain +- 15 %) and drives the same finger with each controller; beside it the
time-optimal 2 % settling time of that finger under the pump's real limits.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from spa_gripper.core.control.baselines import OpenLoopController, PaperLqrController
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.control.time_optimal import PumpLimits, time_optimal_step, TimeOptimalStep
from spa_gripper.core.model.finger import ActuatorDesign, BendingModel
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.sim.closed_loop import (
    mean_and_std, settling_time, simulate, step_metrics, StepMetrics, Trace)
from spa_gripper.core.sim.plant import FingerPlant, FingerTruth, GripperPlant

STEP_TIME = 0.5
"""When the step is commanded, s."""
STEP_DURATION = 7.0
"""Length of a step trial, s."""
STEP_TARGET = math.pi / 2
"""The paper's step: 90 deg, rad."""
SQUARE_HIGH = math.radians(60.0)
"""The square wave's upper level (Fig. 9: 0-60 deg), rad."""
SQUARE_HALF_PERIOD = 2.0
"""Half its period (4 s), s."""
PRODUCTION = 'production LQI'
PRODUCTION_SMOOTH = 'production, smooth'
PRODUCTION_SLOW_MOTOR = 'production, rate 0.75'
"""The production LQI planning at ``slow_motor_rate_fraction`` from the start (what it does
on a motor found slower than identified): the cost of the slow motor's headroom."""
OPEN_LOOP = 'open loop'


def paper_lqr_label(p: float) -> str:
    """Return the label of the paper's LQR with weight ``p``."""
    return f'paper LQR (p={p:g})'


def controller_factories(config: ControllerConfig, p: float) -> Dict[str, Callable[[], object]]:
    """
    Return label -> factory of the controllers compared.

    Open loop, the paper's LQR, the production LQI as configured (shaped moves by default),
    the same with smooth (polynomial) moves, and the same planning at its
    ``slow_motor_rate_fraction`` of the pump's rate (:data:`PRODUCTION_SLOW_MOTOR`).
    """
    smooth = replace(config, reference_profile='smooth')
    slow = replace(config, plan_rate_fraction=config.slow_motor_rate_fraction)
    return {
        OPEN_LOOP: lambda: OpenLoopController(config),
        paper_lqr_label(p): lambda: PaperLqrController(config, p),
        PRODUCTION: lambda: FingerController(config),
        PRODUCTION_SMOOTH: lambda: FingerController(smooth),
        PRODUCTION_SLOW_MOTOR: lambda: FingerController(slow),
    }


@dataclass
class DesignTrials:
    """
    The step trials of one design.

    Attributes
    ----------
    name : str
        Design name.
    metrics : dict
        Controller label -> one :class:`StepMetrics` per trial.
    bounds : list of TimeOptimalStep
        The time-optimal step of each trial's finger.
    replayed : list of float
        Each bound's motor speeds replayed open loop on the plant: its 2 % settling, s.
    examples : dict
        Controller label -> the first trial's trace.

    """

    name: str
    metrics: Dict[str, List[StepMetrics]] = field(default_factory=dict)
    bounds: List[TimeOptimalStep] = field(default_factory=list)
    replayed: List[float] = field(default_factory=list)
    examples: Dict[str, Trace] = field(default_factory=dict)

    def summary(self, label: str) -> Dict[str, float]:
        """
        Figures of one controller over the trials.

        Returns
        -------
        dict
            ``final_mean``/``final_std`` (deg), ``error_mean``/``error_std`` (|final -
            90|, deg), ``rise_mean``/``rise_std``, ``settling_mean``/``settling_std`` (s,
            over the trials that settled), ``unsettled`` (count), ``overshoot_max``
            (fraction), ``peak_pressure_max`` (Pa), ``ratio_mean`` (settling / bound).

        """
        ms = self.metrics[label]
        finals = [math.degrees(m.final) for m in ms]
        settle = [m.settling_time for m in ms]
        bounds = [b.settling_time for b in self.bounds]
        out = {}
        out['final_mean'], out['final_std'] = mean_and_std(finals)
        out['error_mean'], out['error_std'] = mean_and_std(
            [abs(f - math.degrees(STEP_TARGET)) for f in finals])
        out['rise_mean'], out['rise_std'] = mean_and_std([m.rise_time for m in ms])
        out['settling_mean'], out['settling_std'] = mean_and_std(settle)
        out['unsettled'] = float(sum(1 for s in settle if not math.isfinite(s)))
        out['overshoot_max'] = max(m.overshoot for m in ms)
        out['peak_pressure_max'] = max(m.peak_pressure for m in ms)
        out['ratio_mean'] = mean_and_std([s / b for s, b in zip(settle, bounds)])[0] \
            if bounds else math.nan
        return out


def run_step_trials(design: ActuatorDesign, pump: SyringePump, trials: int, p: float = 2000.0,
                    bound_dt: float = 0.01,
                    progress: Optional[Callable[[int], None]] = None,
                    command_delay: float = 0.0) -> DesignTrials:
    """
    Run ``trials`` seeded steps to 90 deg of ``design`` with each controller.

    Parameters
    ----------
    design, pump : ActuatorDesign, SyringePump
        The finger design and its pump.
    trials : int
        Fingers drawn (seeds 1000, 1001, ...).
    p : float
        The paper LQR's weight.
    bound_dt : float
        Time step of the time-optimal program, s.
    progress : callable, optional
        Called with the trial index after each trial.
    command_delay : float
        Time from each sample to its command taking effect, s (see
        :func:`~spa_gripper.core.sim.closed_loop.simulate`; 0: at the sample).

    Returns
    -------
    DesignTrials
        Metrics, bounds and the first trial's traces.

    """
    config = ControllerConfig(design, pump)
    limits = PumpLimits(pump, design.chamber_volume, design.safe_pressure)
    result = DesignTrials(design.name)
    factories = controller_factories(config, p)
    for label in factories:
        result.metrics[label] = []
    for trial in range(trials):
        plant = None
        for label, make in factories.items():
            plant = GripperPlant(design, pump, ('left',), seed=1000 + trial)
            trace = simulate(plant, {'left': make()}, STEP_DURATION,
                             lambda t: 0.0 if t < STEP_TIME else STEP_TARGET,
                             command_delay)['left']
            result.metrics[label].append(step_metrics(trace, STEP_TARGET, STEP_TIME))
            if trial == 0:
                result.examples[label] = trace
        truth = plant.fingers[0].truth
        bending = BendingModel(truth.omega_n, truth.damping_ratio, truth.static_gain)
        bound = time_optimal_step(bending, STEP_TARGET, limits, dt=bound_dt)
        result.bounds.append(bound)
        result.replayed.append(replay_on_plant(bound, bending, limits, STEP_TARGET))
        if progress is not None:
            progress(trial)
    return result


def replay_on_plant(step: TimeOptimalStep, model: BendingModel, limits: PumpLimits,
                    target: float, motor_lag: float = 1e-4, band: float = 0.02) -> float:
    """
    Run a time-optimal step's motor speeds open loop on the simulated finger.

    The plant integrates its own isothermal gas, stroke and speed clip at 1 ms; the
    motor lag is near zero as in the program (with the plant's 10 ms an open-loop
    replay of an optimum that rides the band's edge drifts off it).

    Returns
    -------
    float
        The replay's 2 % settling time, s (inf if it ends outside the band).

    """
    if not step.motor_speed.size:
        return math.inf
    truth = FingerTruth(model.omega_n, model.damping_ratio, model.static_gain,
                        limits.chamber_volume, leak_time_constant=1e9,
                        motor_time_constant=motor_lag)
    plant = FingerPlant(truth, limits.pump)
    dt = float(step.time[1] - step.time[0])
    angles = [0.0]
    for speed in step.motor_speed:
        plant.advance(dt, float(speed))
        angles.append(plant.state.theta)
    return settling_time(step.time, angles, target, band)


def square_wave(t: float) -> float:
    """Fig. 9's setpoint: 60 deg for the first half period, 0 for the second, rad."""
    return SQUARE_HIGH if (t // SQUARE_HALF_PERIOD) % 2 == 0 else 0.0


@dataclass(frozen=True)
class EdgeFigures:
    """A square-wave edge: settling (s, inf if never), overshoot (of the span), end error (rad)."""

    settling_time: float
    overshoot: float
    end_error: float


def run_square_wave(design: ActuatorDesign, pump: SyringePump, make: Callable[[], object],
                    edges: int = 6, seed: int = 1000,
                    command_delay: float = 0.0) -> Tuple[Trace, List[EdgeFigures]]:
    """
    Drive one finger of ``design`` through ``edges`` half periods of the square wave.

    Per edge: the 2 % settling time (into the new level +- 2 % of the 60 deg span,
    within the half period), the overshoot past the new level as a fraction of the
    span and the tracking error at the end of the half period.

    Returns
    -------
    tuple
        The trace and one :class:`EdgeFigures` per edge.

    """
    plant = GripperPlant(design, pump, ('left',), seed=seed)
    trace = simulate(plant, {'left': make()}, edges * SQUARE_HALF_PERIOD, square_wave,
                     command_delay)['left']
    band = 0.02 * SQUARE_HIGH
    out = []
    for k in range(edges):
        t0 = k * SQUARE_HALF_PERIOD
        sel = (trace.time >= t0) & (trace.time < t0 + SQUARE_HALF_PERIOD)
        t, y = trace.time[sel] - t0, trace.theta[sel]
        level = square_wave(t0)
        outside = np.nonzero(np.abs(y - level) > band)[0]
        settle = 0.0 if not outside.size else (
            float(t[outside[-1] + 1]) if outside[-1] + 1 < t.size else math.inf)
        past = (np.max(y) - level) if level > 0.0 else (level - np.min(y))
        out.append(EdgeFigures(settle, max(0.0, float(past)) / SQUARE_HIGH,
                               float(np.mean(y[-10:])) - level))
    return trace, out
