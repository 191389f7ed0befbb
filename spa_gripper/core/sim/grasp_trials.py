# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
One simulated grasp, faster than real time, for the three strategies of the benchmark.

* ``open_loop``: the same pressure step to both fingers (the paper's open
  loop), the pressure that bends a nominal finger to the object's nominal
  contact angle plus the squeeze;
* ``independent``: one production controller per finger, each given the same
  angle setpoint (nominal contact angle plus squeeze), no coordination;
* ``coordinated``: the :class:`~spa_gripper.core.grasp.coordinator.Coordinator`
  streaming a common reference, detecting contact and holding the squeeze.

In every case the arm lifts at ``lift_time`` (or, coordinated, once HOLDING
is reported) for ``lift_duration``; the hold rule of
:mod:`spa_gripper.core.sim.objects` judges the true forces.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
import random
from typing import Dict, List, Optional

import numpy as np
from spa_gripper.core.control.baselines import OpenLoopController
from spa_gripper.core.control.finger_controller import ControllerConfig, FingerController
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.grasp.states import ControllerState, GripperState
from spa_gripper.core.model.finger import ActuatorDesign
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.sim.objects import (
    contact_angle, GraspJudge, GraspObject, HoldOutcome, SAFETY_FACTOR)
from spa_gripper.core.sim.plant import GripperPlant


STRATEGIES = ('open_loop', 'independent', 'coordinated', 'force_limited')


@dataclass(frozen=True)
class GraspResult:
    """Figures of one grasp (times in s from the grasp command, angles in rad)."""

    strategy: str
    object_name: str
    outcome: str
    success: bool
    contact_times: tuple
    contact_time_difference: float
    peak_sync_error: float
    time_to_holding: float
    peak_pressure: float
    peak_force: float
    slide: float
    message: str = ''
    holding_forces: tuple = ()
    estimated_forces: tuple = ()
    force_error_max: float = math.nan
    """Largest |estimated - true| contact force of either finger while HOLDING, N."""
    settled_forces: tuple = ()
    """True contact forces at the end of the hold (after the lift), N."""
    settled_estimates: tuple = ()
    """The coordinator's estimates at the same moment, N."""
    calibration: str = ''
    """The calibration's verdict before the grasp ('' without one)."""
    hold_slide: float = math.nan
    """Largest object movement from where it was at HOLDING, through the hold and lift, m."""
    detection_delays: tuple = ()
    """Per finger, from the plant's true contact to the coordinator declaring it, s."""


def run_grasp(design: ActuatorDesign, pump: SyringePump, obj: Optional[GraspObject],
              strategy: str,
              seed: int, offset: float = 0.0, lift_time: float = 5.0,
              lift_duration: float = 1.5, timeout: float = 9.0,
              coordinator_config: Optional[CoordinatorConfig] = None,
              force: Optional[float] = None, calibrate: bool = False,
              gain_error: float = 0.15) -> GraspResult:
    """
    Simulate one grasp of ``obj`` with ``strategy`` on fingers drawn with ``seed``.

    Parameters
    ----------
    design, pump : ActuatorDesign, SyringePump
        The finger family (each finger drawn independently) and the pumps.
    obj : GraspObject or None
        The object (None: nothing to grasp).
    strategy : str
        One of :data:`STRATEGIES`.
    seed : int
        Seed of the finger draw and the sensor noise.
    offset : float
        Object offset toward the right finger, m.
    lift_time, lift_duration : float
        When the arm lifts (fixed strategies) and for how long, s.
    timeout : float
        Latest time the coordinated grasp may report HOLDING, s.
    coordinator_config : CoordinatorConfig, optional
        Coordinator settings (defaults otherwise).
    force : float, optional
        ``force_limited``: the contact force per finger to grasp with, N (default: the
        object's :func:`safe_grasp_force`).
    calibrate : bool
        Coordinated strategies: run :meth:`Coordinator.calibrate` on the free fingers
        first, then place the object and grasp (times stay from the grasp command).
    gain_error : float
        Half-width of the fingers' relative static-gain error (see
        :meth:`~spa_gripper.core.sim.plant.FingerTruth.draw`).

    Returns
    -------
    GraspResult
        Outcome and figures.

    """
    if strategy not in STRATEGIES:
        raise ValueError(f'strategy must be one of {STRATEGIES}, got {strategy!r}')
    plant = GripperPlant(design, pump, ('left', 'right'), seed=seed, gain_error=gain_error)
    dt = plant.sensors.model.sample_period
    cfg = coordinator_config or CoordinatorConfig(design, pump)
    if obj is None:
        nominal = [cfg.close_angle - cfg.squeeze] * 2
    else:
        nominal = [contact_angle(obj, design.length, 0.0, side) for side in (-1, 1)]
    controllers = _controllers(strategy, plant, ControllerConfig(design, pump), cfg, nominal)
    coordinator = Coordinator(cfg, dt) if strategy in ('coordinated', 'force_limited') else None
    t0, calibration = 0.0, ''
    if calibrate and coordinator is not None:
        t0 = calibrate_free(plant, coordinator, controllers)
        calibration = coordinator.outcome.message
    plant.place_object(obj, offset)
    if strategy == 'force_limited' and force is None:
        force = safe_grasp_force(obj) if obj is not None else 1.0
    grasp_force = force if strategy == 'force_limited' else None
    judge = GraspJudge(obj, start_offset=offset) if obj is not None else None
    hold = _HoldRecord(lift_start=t0 + lift_time, t0=t0)
    started = False
    declared: List[Optional[float]] = [None] * len(plant.names)
    peak_sync = 0.0
    peak_pressure = 0.0
    n = int(round((max(lift_time, timeout) + lift_duration) / dt))
    for k in range(n):
        t = t0 + k * dt
        meas = dict(zip(plant.names, plant.measure()))
        if coordinator is not None:
            started = _coordinate(coordinator, controllers, meas, t, started, grasp_force)
            hold.update(coordinator, plant, t)
            for i, f in enumerate(plant.names):
                if declared[i] is None and coordinator.watch[f].contact:
                    # When the coordinator declared it (its node reports the same live).
                    declared[i] = coordinator.watch[f].contact_declared
            if coordinator.state in (GripperState.NO_OBJECT, GripperState.FAULT) or \
                    (t - t0 > timeout and hold.t_hold == math.inf):
                break
        elif strategy == 'independent' and k == 1:
            for f, theta_c in zip(plant.names, nominal):
                controllers[f].set_setpoint(min(theta_c + cfg.squeeze, design.max_angle), t)
        for f, m in meas.items():
            cmd = 0.0 if (coordinator is not None and coordinator.pumps_stopped) else \
                controllers[f].step(m.theta, m.pressure, t)
            plant.set_command(f, cmd)
        lifting = hold.lift_start <= t < hold.lift_start + lift_duration
        plant.lifting = lifting
        thetas = [fg.state.theta for fg in plant.fingers]
        if None in plant.contact_times:
            peak_sync = max(peak_sync, abs(thetas[0] - thetas[1]))
        peak_pressure = max(peak_pressure, *(fg.pressure for fg in plant.fingers))
        if judge is not None:
            judge.update(tuple(plant.contact_forces), plant.object_offset, lifting)
        plant.advance(dt)
        if t >= hold.lift_start + lift_duration:
            break
    result = _result(strategy, obj, plant, coordinator, judge, hold, peak_sync, peak_pressure)
    delays = tuple(d - c if d is not None and c is not None else math.nan
                   for d, c in zip(declared, plant.contact_times))
    return replace(result, calibration=calibration, hold_slide=hold.hold_slide,
                   detection_delays=delays)


def calibrate_free(plant: GripperPlant, coordinator: Coordinator,
                   controllers: Dict[str, FingerController], timeout: float = 20.0) -> float:
    """
    Run the coordinator's calibration move on ``plant``'s free fingers, then let them open.

    Then each controller in ``controllers`` is replaced by itself retuned on its finger's
    fitted damping, as a controller node does on ``<finger>/calibrated_damping_ratio``.

    Returns
    -------
    float
        The time the gripper is IDLE again, s.

    Raises
    ------
    RuntimeError
        If the calibration does not end within ``timeout`` s.

    """
    t = plant.time
    started = False
    while t < timeout:
        if not started and coordinator.state == GripperState.IDLE:
            coordinator.calibrate(t)
            started = True
        elif started and coordinator.state != GripperState.CALIBRATING:
            for f, zeta in coordinator.damping_ratios.items():
                law = controllers[f]
                if isinstance(law, FingerController):
                    controllers[f] = law.retuned(replace(law.config, model_damping_ratio=zeta))
            return t
        t = coordinated_period(plant, coordinator, controllers, t)
    raise RuntimeError(f'calibration did not end within {timeout:g} s '
                       f'({coordinator.state.name}: {coordinator.message})')


def _controllers(strategy: str, plant: GripperPlant, config: ControllerConfig,
                 cfg: CoordinatorConfig, nominal: List[float]) -> Dict[str, object]:
    """Return each finger's control law for ``strategy``."""
    if strategy != 'open_loop':
        return {f: FingerController(config) for f in plant.names}
    controllers = {f: OpenLoopController(config) for f in plant.names}
    for f, theta_c in zip(plant.names, nominal):
        controllers[f].target_pressure = min(
            (theta_c + cfg.squeeze) / config.design.static_gain, config.pressure_ceiling)
    return controllers


def controller_state(coordinator: Coordinator, controller: FingerController) -> ControllerState:
    """Return the state a controller node in this situation reports (fresh measurements)."""
    if coordinator.pumps_stopped:
        return ControllerState.HELD_AT_ZERO
    if controller.unreachable is not None:
        return ControllerState.TARGET_UNREACHABLE
    return ControllerState.RUNNING


def coordinated_period(plant: GripperPlant, coordinator: Coordinator,
                       controllers: Dict[str, FingerController], t: float) -> float:
    """
    Run one sensor period of the gripper as the nodes do: measure, coordinate, control, advance.

    The coordinator gets the measurements and the controller states a controller node would
    report, its references go to the controllers, their commands to the plant.

    Returns
    -------
    float
        The time after the period, s.

    """
    dt = plant.sensors.model.sample_period
    measurements = plant.measure()
    for f, m in zip(plant.names, measurements):
        coordinator.measure(f, m.theta, m.pressure, t)
        coordinator.controller_report(f, controller_state(coordinator, controllers[f]), t)
        coordinator.controller_output(f, t)
    for f, ref in coordinator.step(t).items():
        controllers[f].follow(ref, t)
    for f, m in zip(plant.names, measurements):
        plant.set_command(f, controllers[f].step(m.theta, m.pressure, t))
    plant.advance(dt)
    return t + dt


def _coordinate(coordinator: Coordinator, controllers: Dict[str, FingerController],
                meas: dict, t: float, started: bool, force: Optional[float] = None) -> bool:
    """
    Run one coordinator period: measurements in, references out.

    The grasp is started at the first IDLE; returns whether it has been started.
    """
    for f, m in meas.items():
        coordinator.measure(f, m.theta, m.pressure, t)
        # The controllers run in this loop: they report what the controller node would.
        coordinator.controller_report(f, controller_state(coordinator, controllers[f]), t)
        coordinator.controller_output(f, t)
    if not started and coordinator.state == GripperState.IDLE:
        coordinator.grasp(t, force=force)
        started = True
    for f, ref in coordinator.step(t).items():
        controllers[f].follow(ref, t)
    return started


@dataclass
class _HoldRecord:
    """When HOLDING came and the true and estimated forces then and at the end."""

    lift_start: float
    t0: float = 0.0
    """When the grasp command came, s (times in the result are from it)."""
    t_hold: float = math.inf
    holding_forces: tuple = ()
    estimated_forces: tuple = ()
    force_error: float = math.nan
    settled_forces: tuple = ()
    settled_estimates: tuple = ()
    hold_offset: float = math.nan   # m: the object's offset at HOLDING
    hold_slide: float = math.nan    # m

    def update(self, coordinator: Coordinator, plant: GripperPlant, t: float) -> None:
        if coordinator.state != GripperState.HOLDING:
            return
        if math.isnan(self.hold_offset):
            self.hold_offset, self.hold_slide = plant.object_offset, 0.0
        self.hold_slide = max(self.hold_slide, abs(plant.object_offset - self.hold_offset))
        estimate = tuple(coordinator.contact_force(f) for f in plant.names)
        error = max(abs(e - f) for e, f in zip(estimate, plant.contact_forces))
        self.force_error = error if math.isnan(self.force_error) else max(self.force_error,
                                                                          error)
        self.settled_forces, self.settled_estimates = tuple(plant.contact_forces), estimate
        if self.t_hold == math.inf:
            self.t_hold = t
            self.lift_start = t + 0.3
            self.holding_forces = tuple(plant.contact_forces)
            self.estimated_forces = estimate


def _result(strategy: str, obj: Optional[GraspObject], plant: GripperPlant,
            coordinator: Optional[Coordinator], judge: Optional[GraspJudge],
            hold: _HoldRecord, peak_sync: float, peak_pressure: float) -> GraspResult:
    times = tuple(plant.contact_times)
    diff = abs(times[0] - times[1]) if None not in times else math.inf
    # The text (a HoldOutcome's, or the coordinator's end state): one vocabulary for reports.
    outcome = str(judge.outcome()) if judge is not None else 'no_object_placed'
    if coordinator is not None and coordinator.state in (GripperState.NO_OBJECT,
                                                         GripperState.FAULT):
        outcome = coordinator.state.lower()
    message = coordinator.outcome.text() if coordinator is not None and \
        coordinator.outcome is not None else ''
    return GraspResult(strategy, obj.name if obj else 'none', outcome,
                       outcome == HoldOutcome.HELD, times,
                       diff, peak_sync, hold.t_hold - hold.t0, peak_pressure,
                       judge.peak_force if judge else 0.0, judge.max_slide if judge else 0.0,
                       message, hold.holding_forces, hold.estimated_forces, hold.force_error,
                       hold.settled_forces, hold.settled_estimates)


def seeded_trials(objects: List[GraspObject], count: int, first_seed: int,
                  offset_mm: float) -> List[tuple]:
    """
    Return ``count`` benchmark trials (object, seed, offset m): the objects in turn.

    Trial k has seed ``first_seed + k`` and an offset uniform within +-``offset_mm`` mm
    drawn from ``random.Random(seed)``: the same trials in every benchmark that asks.
    """
    trials = []
    for k in range(count):
        rng = random.Random(first_seed + k)
        trials.append((objects[k % len(objects)], first_seed + k,
                       rng.uniform(-offset_mm, offset_mm) * 1e-3))
    return trials


def safe_grasp_force(obj: GraspObject) -> float:
    """
    Return a contact force per finger that holds ``obj`` without crushing it, N.

    The geometric mean of what friction needs to carry the weight (with the hold
    rule's safety factor) and the crush force, capped at 3 N (a soft finger's
    comfortable range): the margin is the same ratio on both sides.
    """
    needed = SAFETY_FACTOR * obj.weight / (2.0 * obj.friction)
    if not math.isfinite(obj.crush_force):
        return min(3.0, 4.0 * needed)
    return min(3.0, math.sqrt(needed * obj.crush_force))


def percentile(values, q: float) -> float:
    """Return the ``q`` percentile of the finite ``values`` (nan when none)."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    return float(np.percentile(arr, q)) if arr.size else math.nan


def summarize_grasps(results) -> Dict[str, float]:
    """Success rate and timing figures of a list of :class:`GraspResult`."""
    results = list(results)
    return {
        'success': sum(r.success for r in results) / max(1, len(results)),
        'contact_dt_p50': percentile([r.contact_time_difference for r in results], 50),
        'contact_dt_p95': percentile([r.contact_time_difference for r in results], 95),
        'sync_p50': percentile([r.peak_sync_error for r in results], 50),
        'sync_max': percentile([r.peak_sync_error for r in results], 100),
        'holding_p50': percentile([r.time_to_holding for r in results], 50),
    }
