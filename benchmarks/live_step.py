#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Live twin of ``step_response.py``: the step to 90 deg through the processes, beside in-process.

Per design and seed: ``sim_plant`` (seed S: the same two drawn fingers as the in-process
``GripperPlant(design, pump, ('left', 'right'), seed=S)``) and one ``controller`` per
finger, each a separate process on a DDS domain of its own.  Once both controllers report
RUNNING on ``<finger>/controller_state``, 90 deg goes out on each ``<finger>/setpoint`` and
``joint_states`` is recorded for 6.5 s.  Per finger: the 2 % settling time and the
overshoot of the measured angle (sensor noise included, both sides), live and in-process
(the core plant and controllers on the same seed), and their ratio; and both against the
finger's time-optimal 2 % settling bound (``time_optimal_step`` on its truth, as in
``step_response.py``), with the mean ratio per design against the 1.25 x target.  The
live loop adds DDS, the executors and a shared machine to the same code; the "replayed"
column runs the in-process twin on the live run's own sample and command times (sim_plant's
``timing_log``, :mod:`spa_gripper.core.sim.timing_replay`): where it matches the live
settling, the live run's timing explains it.

With ``--motor-lag 0.04`` both plants get motors four times slower than the preset's (the
robustness sweep's): the table then also gives each controller's motor-lag estimate at the
end, live (its ``/diagnostics``) and in-process.

With ``--calibrate`` the coordinator runs too, until the arm program has called its
``calibrate`` service and both controllers report (``model_damping_ratio`` on /diagnostics)
the damping ratio the coordinator fitted and published; the coordinator is then stopped and
the step goes to the controllers as above.  The in-process twin calibrates the same
fingers through the core coordinator, and the controllers that made that calibration, retuned
on its fit as the nodes are, make the step on the same plant.

With ``--gain-scale 0.7`` both plants' fingers are 30 % weaker than drawn (with ``--motor-lag
0.04``, the robustness sweep's weak fingers: the moves planned for the model's gain are
replanned under the ceiling the finger has).  With ``--command-delay`` the in-process twin
applies each command that long after its sample, the latency sim_plant measures live (its
``command_latency_*`` diagnostics, printed per run).

Usage: python benchmarks/live_step.py [--seeds 2] [--designs design1,design4]
       [--controller-param NAME:=VALUE ...] [--motor-lag SECONDS] [--command-delay SECONDS]
       [--gain-scale K] [--calibrate]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Optional, Tuple

from live_node import LiveNode  # noqa: I100 (this folder, run as a script)
import numpy as np
from spa_gripper.core.control.finger_controller import (
    controller_config_from_values, ControllerConfig, FingerController)
from spa_gripper.core.control.time_optimal import PumpLimits, time_optimal_step
from spa_gripper.core.grasp.coordinator import Coordinator, CoordinatorConfig
from spa_gripper.core.model.finger import BendingModel, FINGERS
from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump
from spa_gripper.core.sim.closed_loop import settling_time, simulate
from spa_gripper.core.sim.grasp_trials import calibrate_free
from spa_gripper.core.sim.plant import GripperPlant
from spa_gripper.core.sim.timing_replay import read_timing_log, replay
from spa_gripper.tools.bringup import commands, stop_processes

TARGET = math.pi / 2
RECORD = 6.5
NS = '/spa_gripper'


def figures(times: np.ndarray, angles: np.ndarray) -> Tuple[float, float]:
    """Return the 2 % settling time (s) and the overshoot (fraction) of a step from t = 0."""
    return settling_time(times, angles, TARGET), max(0.0, float(np.max(angles)) / TARGET - 1.0)


def twin_plant(design_name: str, seed: int, motor_lag: Optional[float],
               gain_scale: float) -> GripperPlant:
    """The in-process plant of sim_plant's seed: the same two drawn fingers, scaled alike."""
    return GripperPlant(load_design(design_name), load_pump(), FINGERS, seed=seed,
                        motor_time_constant=motor_lag,
                        static_gain_scales=[gain_scale] * len(FINGERS))


def bounds(design_name: str, seed: int, gain_scale: float = 1.0,
           motor_lag: Optional[float] = None) -> Dict[str, float]:
    """Per finger of the seed's plant: the time-optimal 2 % settling bound of the step, s."""
    plant = twin_plant(design_name, seed, motor_lag, gain_scale)
    design, pump = plant.design, plant.pump
    limits = PumpLimits(pump, design.chamber_volume, design.safe_pressure)
    out = {}
    for f, finger in zip(FINGERS, plant.fingers):
        t = finger.truth
        bending = BendingModel(t.omega_n, t.damping_ratio, t.static_gain)
        out[f] = time_optimal_step(bending, TARGET, limits, dt=0.01).settling_time
    return out


def finger_configs(design_name: str, overrides: Dict[str, object],
                   damping: Dict[str, float]) -> Dict[str, ControllerConfig]:
    """Each finger's controller config: ``overrides``, and its calibrated damping if any."""
    return {f: controller_config_from_values(
        load_design(design_name), load_pump(),
        dict(overrides, **({'model_damping_ratio': damping[f]} if f in damping else {})))
        for f in FINGERS}


@dataclass
class CalibratedTwin:
    """The in-process gripper after the core coordinator's calibration, as the live one."""

    plant: GripperPlant
    controllers: Dict[str, FingerController]   # retuned on the fitted damping
    damping: Dict[str, float]
    idle: float                                # when the gripper was IDLE again, s


def calibrated_in_process(design_name: str, seed: int, overrides: Dict[str, object],
                          motor_lag: Optional[float], gain_scale: float) -> CalibratedTwin:
    """Calibrate the seed's fingers through the core coordinator, as live before the step."""
    plant = twin_plant(design_name, seed, motor_lag, gain_scale)
    config = controller_config_from_values(plant.design, plant.pump, overrides)
    coordinator = Coordinator(CoordinatorConfig(plant.design, plant.pump),
                              plant.sensors.model.sample_period)
    controllers = {f: FingerController(config) for f in FINGERS}
    idle = calibrate_free(plant, coordinator, controllers)
    return CalibratedTwin(plant, controllers, dict(coordinator.damping_ratios), idle)


def in_process(design_name: str, seed: int, overrides: Dict[str, object],
               motor_lag: Optional[float], command_delay: float = 0.0,
               gain_scale: float = 1.0, calibrated: Optional[CalibratedTwin] = None
               ) -> Dict[str, Tuple[float, float, float]]:
    """
    The same two fingers and controllers in the core simulation (commands late by a delay).

    ``calibrated``: the step runs on its plant and its controllers, the ones that made the
    calibration and were retuned on its damping (what they learnt meanwhile kept), 0.5 s
    after it ended; otherwise on a fresh plant and fresh controllers.
    """
    if calibrated is None:
        plant = twin_plant(design_name, seed, motor_lag, gain_scale)
        configs = finger_configs(design_name, overrides, {})
        controllers = {f: FingerController(configs[f]) for f in FINGERS}
    else:
        plant, controllers = calibrated.plant, calibrated.controllers
    start = plant.time + 0.5
    traces = simulate(plant, controllers, 0.5 + RECORD,
                      lambda t: 0.0 if t < start else TARGET, command_delay)
    out = {}
    for f, trace in traces.items():
        # From the measured angle, as the live figures are (joint_states).
        after = trace.time >= start
        out[f] = (*figures(trace.time[after] - start, trace.theta_measured[after]),
                  controllers[f].lag_estimate.lag)
    return out


def live(design_name: str, seed: int, domain: int, log_dir: Path,
         overrides: Dict[str, object], motor_lag: Optional[float],
         gain_scale: float = 1.0, calibrate: bool = False) -> Tuple[Dict[str, Tuple],
                                                                    Dict[str, float]]:
    """
    The step through the processes, after a calibration with ``calibrate``.

    Returns per finger (settling s, overshoot, lag estimate s, replayed settling s), and
    the damping ratios the controllers ran on (``calibrate``: the coordinator's).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import (DurabilityPolicy, qos_profile_sensor_data, QoSProfile,
                           ReliabilityPolicy)
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, String
    from std_srvs.srv import Trigger

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    # bringup's own command lines, without the coordinator (the setpoints go straight to
    # the controllers, which a coordinator's streamed references would override).
    argvs = commands(True, design_name, '', NS, seed)
    if not calibrate:
        del argvs['coordinator']
    if motor_lag is not None:
        argvs['sim_plant'] += ['-p', f'motor_time_constant:={motor_lag}']
    if gain_scale != 1.0:
        argvs['sim_plant'] += ['-p', f'static_gain_scale:=[{gain_scale}, {gain_scale}]']
    timing = log_dir / f'{design_name}_{seed}_timing.csv'
    argvs['sim_plant'] += ['-p', f'timing_log:={timing}']
    for f in FINGERS:
        argvs[f'controller_{f}'] += [a for k, v in overrides.items()
                                     for a in ('-p', f'{k}:={str(v).lower()}')]
    procs: Dict[str, subprocess.Popen] = {}
    logs = []
    probe = LiveNode(domain, 'live_step_probe')
    joints: List = []
    states: Dict[str, str] = {}
    loops: Dict[str, dict] = {}
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

    def on_joints(msg) -> None:
        values = dict(zip(msg.name, msg.position))
        with probe.lock:
            joints.append((time.monotonic(), *(values.get(f'{f}_finger_joint', math.nan)
                                               for f in FINGERS)))

    def on_diagnostics(msg) -> None:
        for status in msg.status:
            if status.name == 'sim_plant: left finger':
                loops['sim_plant'] = {kv.key: kv.value for kv in status.values}
            if status.name == 'coordinator':
                loops['coordinator'] = {kv.key: kv.value for kv in status.values}
            for f in FINGERS:
                if status.name == f'controller: {f} finger':
                    loops[f] = {kv.key: kv.value for kv in status.values}

    node = probe.node
    node.create_subscription(JointState, f'{NS}/joint_states', on_joints,
                             qos_profile_sensor_data)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 50)
    for f in FINGERS:
        node.create_subscription(String, f'{NS}/{f}/controller_state',
                                 lambda m, f=f: states.__setitem__(f, m.data), latched)
    setpoints = {f: node.create_publisher(Float64, f'{NS}/{f}/setpoint', 10) for f in FINGERS}
    gripper: List[str] = []
    node.create_subscription(String, f'{NS}/state', lambda m: gripper.append(m.data), latched)
    calibrate_client = node.create_client(Trigger, f'{NS}/calibrate')
    probe.start()
    try:
        for label, argv in argvs.items():
            log = open(log_dir / f'{design_name}_{seed}_{label}.log', 'w')
            logs.append(log)
            procs[label] = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                            start_new_session=True)
        if not probe.wait(lambda: any(p.poll() is not None for p in procs.values()) or (
                all(states.get(f) == 'RUNNING' for f in FINGERS) and
                all(p.get_subscription_count() for p in setpoints.values())), 60.0) or \
                any(p.poll() is not None for p in procs.values()):
            raise RuntimeError(f'stack not running ({states}); logs in {log_dir}')
        damping = {f: float(design_damping(design_name)) for f in FINGERS}
        if calibrate:
            damping = calibrate_live(probe, procs, gripper, calibrate_client, loops, log_dir)
        time.sleep(1.0)
        sent = time.monotonic()
        for pub in setpoints.values():
            pub.publish(Float64(data=TARGET))
        steps0 = {f: int(loops.get(f, {}).get('steps', 0)) for f in FINGERS}
        time.sleep(RECORD)
        with probe.lock:
            rows = np.array([r for r in joints if r[0] >= sent])
        time.sleep(1.1)  # the next diagnostics report
        for f in FINGERS:
            d = loops.get(f, {})
            print(f'    [{design_name} {seed} {f}] loop {d.get("loop_rate_hz")} Hz, steps '
                  f'+{int(d.get("steps", 0)) - steps0[f]} in ~{RECORD + 1.1:.1f} s, step period '
                  f'p99 {d.get("step_period_p99_s")} max {d.get("step_period_max_s")} s, '
                  f'late commands {d.get("late_commands")}, plans off the loop '
                  f'{d.get("plans_off_loop")} (longest wait {d.get("plan_wait_max_s")} s); '
                  f'joint_states received {len(rows)}', file=sys.stderr)
        d = loops.get('sim_plant', {})
        print(f'    [{design_name} {seed}] sim_plant: command latency after the sample p50 '
              f'{d.get("command_latency_p50_s")} p99 {d.get("command_latency_p99_s")} max '
              f'{d.get("command_latency_max_s")} s', file=sys.stderr)
    finally:
        probe.close()
        stop_processes(procs, timeout=20.0)
        for log in logs:
            log.close()
    replayed = replay_live(design_name, seed, timing, sent, overrides, motor_lag, gain_scale,
                           damping if calibrate else {})
    return {f: (*figures(rows[:, 0] - sent, rows[:, 1 + k]),
                float(loops.get(f, {}).get('motor_lag_estimate_s', math.nan)), replayed[f])
            for k, f in enumerate(FINGERS)}, damping


def design_damping(design_name: str) -> float:
    """The design's nominal damping ratio (what an uncalibrated controller runs on)."""
    return load_design(design_name).damping_ratio


def calibrate_live(probe: LiveNode, procs: Dict[str, subprocess.Popen], gripper: List[str],
                   client, loops: Dict[str, dict], log_dir: Path) -> Dict[str, float]:
    """
    Calibrate through the coordinator as an arm program does; stop it once tuned.

    Waits for IDLE, calls ``calibrate``, then for both controllers to report on
    /diagnostics the damping ratio the coordinator reports; then SIGINTs the coordinator
    (its streamed references would override the setpoints).  Returns the ratios.
    """
    from std_srvs.srv import Trigger
    if not probe.wait(lambda: bool(gripper) and gripper[-1] == 'IDLE', 60.0):
        raise RuntimeError(f'the gripper never became IDLE; logs in {log_dir}')
    future = client.call_async(Trigger.Request())
    if not probe.wait(future.done, 60.0) or not future.result().success:
        raise RuntimeError(f'calibrate failed: {future.result() if future.done() else "-"}')
    print(f'    calibrate: {future.result().message}', file=sys.stderr)

    def tuned() -> bool:
        with probe.lock:
            fitted = loops.get('coordinator', {})
            return all(float(fitted.get(f'{f}_damping_ratio', 0.0)) > 0.0 and
                       abs(float(loops.get(f, {}).get('model_damping_ratio', -1.0)) -
                           float(fitted[f'{f}_damping_ratio'])) < 1e-9 for f in FINGERS)
    if not probe.wait(tuned, 15.0):
        raise RuntimeError(f'the controllers never reported the fitted damping ({loops}); '
                           f'logs in {log_dir}')
    with probe.lock:
        damping = {f: float(loops['coordinator'][f'{f}_damping_ratio']) for f in FINGERS}
    coordinator = procs.pop('coordinator')
    coordinator.send_signal(signal.SIGINT)
    coordinator.wait(timeout=20.0)
    return damping


def replay_live(design_name: str, seed: int, timing: Path, sent: float,
                overrides: Dict[str, object], motor_lag: Optional[float],
                gain_scale: float, damping: Dict[str, float]) -> Dict[str, float]:
    """The same fingers and controllers in-process on the live run's timing: settling, s."""
    log = read_timing_log(timing)
    configs = finger_configs(design_name, overrides, damping)
    sent_at = sent - log.epoch   # the setpoint sent, in plant time (one monotonic clock)
    # Which sample each controller first planned on is not logged (DDS delivers the
    # setpoint a millisecond or two after it is sent, before or after the next sample, and
    # a plan made off the loop is adopted one to three periods later): of the first five
    # samples from then, the one whose replayed commands match the live ones best over the
    # move's first 0.2 s.
    first = int(np.searchsorted(log.samples, sent_at))
    out: Dict[str, float] = {}
    best: Dict[str, float] = {}
    for k in range(first, min(first + 5, log.samples.size)):
        onset = float(log.samples[k])
        plant = twin_plant(design_name, seed, motor_lag, gain_scale)
        controllers = {f: FingerController(configs[f]) for f in FINGERS}
        traces = replay(plant, controllers, log, [(0.0, 0.0), (onset, TARGET)],
                        onset + RECORD)
        for f, trace in traces.items():
            window = (trace.time >= onset) & (trace.time < onset + 0.2)
            live_commands = np.array([log.command(f, t) for t in trace.time[window]])
            ok = np.isfinite(live_commands)
            mismatch = float(np.mean((trace.command[window][ok] - live_commands[ok]) ** 2))
            if mismatch < best.get(f, math.inf):
                best[f] = mismatch
                after = trace.time >= sent_at
                out[f] = figures(trace.time[after] - sent_at, trace.theta_measured[after])[0]
    return out


def main() -> int:
    """Run the live steps and their in-process twins; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seeds', type=int, default=2)
    parser.add_argument('--designs', default='design1,design4')
    parser.add_argument('--domain', type=int, default=30 + os.getpid() % 60)
    parser.add_argument('--controller-param', action='append', default=[], metavar='NAME:=VALUE',
                        help='a controller parameter for both runs, e.g. gain_adaptation:=false')
    parser.add_argument('--motor-lag', type=float, default=None, metavar='SECONDS',
                        help="both plants' motor lag (default: the preset's 10 ms)")
    parser.add_argument('--command-delay', type=float, default=0.0, metavar='SECONDS',
                        help='in-process only: each command takes effect this long after its '
                        "sample (the live loop's latency, which sim_plant reports; default 0)")
    parser.add_argument('--calibrate', action='store_true',
                        help='calibrate through the coordinator first, step with controllers '
                        'tuned on the damping it fitted (and in-process likewise)')
    parser.add_argument('--gain-scale', type=float, default=1.0, metavar='K',
                        help="both plants' fingers K times as strong as drawn (0.7: 30 %% weak; "
                        'the robustness sweep goes to 0.7-1.3)')
    args = parser.parse_args()
    if not 0.1 <= args.gain_scale <= 10.0:
        parser.error('--gain-scale must lie in [0.1, 10]')
    if not 0.0 <= args.command_delay < 0.01:
        parser.error('--command-delay must lie in [0, 0.01) s (one control period)')
    designs = [d for d in args.designs.split(',') if d]
    if args.seeds < 1 or any(d not in DESIGN_NAMES for d in designs):
        parser.error(f'--seeds must be >= 1 and designs among {DESIGN_NAMES}')
    overrides: Dict[str, object] = {}
    for item in args.controller_param:
        name, _, value = item.partition(':=')
        overrides[name] = {'true': True, 'false': False}.get(value.lower(), value)
        if value.lower() not in ('true', 'false'):
            try:
                overrides[name] = float(value)
            except ValueError:
                pass
    log_dir = Path(tempfile.mkdtemp(prefix='live_step_'))
    started = time.perf_counter()
    rows = []
    total, done = len(designs) * args.seeds, 0
    for name in designs:
        for seed in range(1000, 1000 + args.seeds):
            sys.stderr.write(f'\r{done}/{total} {name} seed {seed}   ')
            sys.stderr.flush()
            lv, live_damping = live(name, seed, args.domain, log_dir, overrides,
                                    args.motor_lag, args.gain_scale, args.calibrate)
            twin = calibrated_in_process(name, seed, overrides, args.motor_lag,
                                         args.gain_scale) if args.calibrate else None
            ip_damping = twin.damping if twin is not None else {}
            if args.calibrate:
                print(f'    [{name} {seed}] damping fitted live ' + ', '.join(
                    f'{f} {live_damping[f]:.3f}' for f in FINGERS) + '; in-process ' +
                    ', '.join(f'{f} {ip_damping.get(f, math.nan):.3f}' for f in FINGERS) +
                    '; truth ' + ', '.join(
                        f'{f} {p.truth.damping_ratio:.3f}' for f, p in zip(
                            FINGERS, twin_plant(name, seed, args.motor_lag,
                                                args.gain_scale).fingers)), file=sys.stderr)
            rows.append((name, seed, lv,
                         in_process(name, seed, overrides, args.motor_lag,
                                    args.command_delay, args.gain_scale, twin),
                         bounds(name, seed, args.gain_scale, args.motor_lag)))
            done += 1
    sys.stderr.write(f'\r{total}/{total} done{" " * 20}\n')
    print('live step 0 -> 90 deg through sim_plant and two controller processes, beside the '
          'in-process simulation of the same seeds (same drawn fingers)' +
          (f'; motors lagging {1e3 * args.motor_lag:.0f} ms' if args.motor_lag else '') +
          (f'; in-process commands {1e3 * args.command_delay:g} ms late'
           if args.command_delay else '') +
          (f'; fingers x{args.gain_scale:g} as strong' if args.gain_scale != 1.0 else '') +
          ('; controllers tuned on the damping the calibration fitted (live: the '
           "coordinator's; in-process: the core coordinator's)" if args.calibrate else ''))
    print(f'{"design":<8} {"seed":>5} {"finger":<6} {"settling live [s]":>17} '
          f'{"replayed":>8} {"in-process":>10} {"live/in-proc":>12} {"bound [s]":>9} '
          f'{"live/bound":>10} '
          f'{"in-proc/bound":>13} {"overshoot live":>14} {"in-process":>10} '
          f'{"lag est. live [ms]":>18} {"in-process":>10}')
    ratios, replay_gaps = [], []
    per_design: Dict[str, List[Tuple[float, float]]] = {}
    for name, seed, lv, ip, bound in rows:
        for f in FINGERS:
            ratio = lv[f][0] / ip[f][0]
            ratios.append(ratio)
            per_design.setdefault(name, []).append((lv[f][0] / bound[f], ip[f][0] / bound[f]))
            replay_gaps.append(abs(lv[f][3] - lv[f][0]))
            print(f'{name:<8} {seed:>5} {f:<6} {lv[f][0]:17.2f} {lv[f][3]:8.2f} {ip[f][0]:10.2f} '
                  f'{ratio:12.2f} {bound[f]:9.2f} {lv[f][0] / bound[f]:10.2f} '
                  f'{ip[f][0] / bound[f]:13.2f} '
                  f'{100 * lv[f][1]:13.1f}% {100 * ip[f][1]:9.1f}% {1e3 * lv[f][2]:18.1f} '
                  f'{1e3 * ip[f][2]:10.1f}')
    finite = [r for r in ratios if math.isfinite(r)]
    print(f'live / in-process settling: median {np.median(finite):.2f}, max {max(finite):.2f}; '
          f'{time.perf_counter() - started:.0f} s wall time; logs in {log_dir}')
    gaps = [g for g in replay_gaps if math.isfinite(g)]
    print(f'replayed (in-process on the live sample and command times) against live: '
          f'|difference| median {np.median(gaps):.3f} s, max {max(gaps):.3f} s '
          f'({len(gaps)} of {len(replay_gaps)} finite)')
    for name, pairs in per_design.items():
        live_mean, ip_mean = (float(np.mean([p[k] for p in pairs])) for k in (0, 1))
        print(f'{name}: settling / time-optimal bound, mean over {len(pairs)} fingers: live '
              f'{live_mean:.2f} x, in-process {ip_mean:.2f} x (target <= 1.25 x: live '
              f'{"met" if live_mean <= 1.25 else "MISSED"})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
