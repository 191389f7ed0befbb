#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Simulation speed: the core plant against solve_ivp step by step, and Monte Carlo grasps per second.

1. One finger, 5 s, a pump command held over each 10 ms control period (two sines and an
   offset, as a controller would send).  Reference: scipy ``solve_ivp`` (DOP853, rtol 1e-12)
   on the same truth model (bending, motor lag, plunger, isothermal gas with leak).  Baseline:
   the obvious implementation, ``solve_ivp`` (RK45) called once per control period, at the
   loosest tolerance of 1e-3 ... 1e-9 whose angle error stays under 1e-6 rad over the run.
   The core plant (:class:`spa_gripper.core.sim.plant.FingerPlant`, 1 ms sub-steps) must meet the
   same accuracy.  Printed: error, wall time (best of ``--repeats``), real-time factor, ratio.
2. Monte Carlo: ``--grasps`` coordinated grasps (Design 1 fingers, the four objects in turn,
   offsets up to 1 mm) on ``--workers`` processes; grasps per second and the total time,
   against one process in the same run (a tenth of the grasps).

Usage: python benchmarks/sim_speed.py [--grasps 1000] [--workers 2] [--repeats 5]
"""

from __future__ import annotations

import argparse
import math
from multiprocessing import Pool
import os
import sys
import time
from typing import List, Tuple

# One BLAS thread per process: the workers are the parallelism (set before numpy loads).
for _var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from spa_gripper.core.model.presets import load_design, load_pump  # noqa: E402
from spa_gripper.core.sim.grasp_trials import run_grasp  # noqa: E402
from spa_gripper.core.sim.objects import OBJECTS  # noqa: E402
from spa_gripper.core.sim.plant import FingerPlant, FingerTruth  # noqa: E402

PERIOD = 0.01
DURATION = 5.0
TOLERANCE = 1e-6   # rad


def commands() -> List[float]:
    """Motor speeds held over each control period, rad/s (peaks near 90 deg of bending)."""
    n = int(round(DURATION / PERIOD))
    return [15.0 * math.sin(2 * math.pi * 0.4 * k * PERIOD) +
            8.0 * math.sin(2 * math.pi * 1.3 * k * PERIOD) + 6.0 for k in range(n)]


def truth_rhs(truth: FingerTruth, pump):
    """The truth model as an ODE: state [theta, theta_dot, plunger, p V, motor speed]."""
    wn, z = truth.omega_n, truth.damping_ratio
    b = truth.static_gain * wn ** 2
    total = pump.syringe_volume + pump.tube_volume + truth.chamber_volume
    area, p_atm = pump.bore_area, pump.atmospheric_pressure
    lead = pump.screw_lead / (2 * math.pi)
    tau_m, tau_leak = truth.motor_time_constant, truth.leak_time_constant

    def rhs(t: float, s: np.ndarray, cmd: float) -> list:
        theta, omega, x, gas, w = s
        volume = total - area * x
        p_abs = gas / volume
        return [omega, -2.0 * z * wn * omega - wn * wn * theta + b * (p_abs - p_atm),
                lead * w, -(p_abs - p_atm) * volume / tau_leak, (cmd - w) / tau_m]

    return rhs, np.array([0.0, 0.0, 0.0, p_atm * total, 0.0])


def run_ivp(rhs, s0: np.ndarray, cmds: List[float], method: str, rtol: float,
            atol: float) -> np.ndarray:
    """Integrate period by period with solve_ivp; return the angle at every period, rad."""
    s = s0.copy()
    out = np.empty(len(cmds) + 1)
    out[0] = s[0]
    for k, cmd in enumerate(cmds):
        s = solve_ivp(rhs, (0.0, PERIOD), s, method=method, rtol=rtol, atol=atol,
                      args=(cmd,)).y[:, -1]
        out[k + 1] = s[0]
    return out


def run_plant(finger: FingerPlant, cmds: List[float]) -> np.ndarray:
    """Run the core plant from rest period by period; return the angle at every period, rad."""
    finger.reset()
    out = [finger.state.theta]
    for cmd in cmds:
        finger.advance(PERIOD, cmd)
        out.append(finger.state.theta)
    return np.array(out)


def best_time(fn, repeats: int) -> Tuple[float, np.ndarray]:
    """Best wall time of ``repeats`` calls (the machine is shared) and the last result."""
    best = math.inf
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def _grasp(args: Tuple[int, str, float]) -> bool:
    seed, name, offset = args
    design, pump = load_design('design1'), load_pump()
    return run_grasp(design, pump, OBJECTS[name], 'coordinated', seed=seed,
                     offset=offset).success


def grasp_jobs(count: int) -> List[Tuple[int, str, float]]:
    """Seeded grasp trials: objects in turn, offsets in [-1, 1] mm."""
    names = sorted(OBJECTS)
    rng = np.random.default_rng(7)
    return [(1000 + i, names[i % len(names)], float(rng.uniform(-1e-3, 1e-3)))
            for i in range(count)]


def main() -> int:
    """Run both parts and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--grasps', type=int, default=1000)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--repeats', type=int, default=15)
    args = parser.parse_args()
    design, pump = load_design('design1'), load_pump()
    truth = FingerTruth.nominal(design)
    cmds = commands()
    rhs, s0 = truth_rhs(truth, pump)

    print(f'1. one finger, {DURATION:g} s at {1 / PERIOD:g} Hz commands (design1 nominal truth)')
    t_ref, reference = best_time(lambda: run_ivp(rhs, s0, cmds, 'DOP853', 1e-12, 1e-14), 1)
    print(f'   reference solve_ivp DOP853 rtol 1e-12: peak {math.degrees(reference.max()):.1f} '
          f'deg, {t_ref:.2f} s')
    finger = FingerPlant(truth, pump)   # built once, like the solver's right-hand side
    t_plant, y_plant = best_time(lambda: run_plant(finger, cmds), args.repeats)
    err_plant = float(np.max(np.abs(y_plant - reference)))
    baseline = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        t_ivp, y_ivp = best_time(lambda: run_ivp(rhs, s0, cmds, 'RK45', rtol, rtol * 1e-3),
                                 args.repeats)
        err = float(np.max(np.abs(y_ivp - reference)))
        print(f'   solve_ivp RK45 rtol {rtol:.0e}: error {err:.2e} rad, {t_ivp * 1e3:.1f} ms '
              f'(real-time factor {DURATION / t_ivp:.0f})', file=sys.stderr)
        if err < TOLERANCE:
            baseline = (rtol, err, t_ivp)
            break
    print(f'   core plant (1 ms sub-steps): error {err_plant:.2e} rad, {t_plant * 1e3:.2f} ms, '
          f'real-time factor {DURATION / t_plant:.0f}')
    if baseline is None:
        print('   no solve_ivp tolerance reached 1e-6 rad')
        return 1
    rtol, err, t_ivp = baseline
    ratio = t_ivp / t_plant
    print(f'   baseline solve_ivp RK45 per period, rtol {rtol:.0e}: error {err:.2e} rad, '
          f'{t_ivp * 1e3:.1f} ms, real-time factor {DURATION / t_ivp:.0f}')
    print(f'   speed-up {ratio:.1f} x at equal accuracy (both < {TOLERANCE:g} rad; target '
          f'>= 20 x: {"met" if ratio >= 20 and err_plant < TOLERANCE else "MISSED"})')

    jobs = grasp_jobs(args.grasps)
    single = jobs[:max(10, args.grasps // 10)]
    print(f'\n2. Monte Carlo: {args.grasps} coordinated grasps on {args.workers} processes')
    t0 = time.perf_counter()
    ok_single = sum(_grasp(j) for j in single)
    t_single = time.perf_counter() - t0
    t0 = time.perf_counter()
    done = 0
    successes = 0
    with Pool(args.workers) as pool:
        for success in pool.imap_unordered(_grasp, jobs, chunksize=10):
            done += 1
            successes += success
            if done % 100 == 0 or done == len(jobs):
                sys.stderr.write(f'\r   {done}/{len(jobs)} grasps, '
                                 f'{time.perf_counter() - t0:.1f} s')
    sys.stderr.write('\n')
    t_pool = time.perf_counter() - t0
    print(f'   one process: {len(single)} grasps in {t_single:.2f} s = '
          f'{len(single) / t_single:.1f} grasps/s ({ok_single}/{len(single)} held)')
    print(f'   {args.workers} processes: {len(jobs)} grasps in {t_pool:.1f} s = '
          f'{len(jobs) / t_pool:.1f} grasps/s ({successes}/{len(jobs)} held); '
          f'parallel speed-up {(len(jobs) / t_pool) / (len(single) / t_single):.2f} x')
    print(f'   target: 1000 grasps under 60 s: '
          f'{"met" if t_pool * 1000 / len(jobs) < 60.0 else "MISSED"} '
          f'({t_pool * 1000 / len(jobs):.1f} s per 1000)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
