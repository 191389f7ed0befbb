# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Identification from step experiments (ROS-free): the paper's sections III-A and IV.

* :class:`StepExperiment` holds one recorded run (time, the commanded input, the
  bending angle and the gauge pressure); it comes from CSV (:func:`load_csv`), a
  rosbag2 bag (:mod:`spa_gripper.core.identification.bags`) or the simulator
  (:func:`simulate_step_experiments`).
* :func:`fit_second_order` fits zeta (and wn, the static gain, a dead time) of the
  bending model ``theta'' + 2 zeta wn theta' + wn^2 theta = K wn^2 P`` to one run by
  least squares (scipy), driven by the *measured* pressure, so the input need not
  be an ideal step; :func:`summarize_fits` gives the nominal values, their
  perturbation (the paper's 0.6 +- 0.1) and confidence intervals over runs.
* :func:`identify_subspace` runs N4SID (the ``nfoursid`` package) from pressure to
  angle, chooses the order by a stated criterion and reports the fit to
  estimation data as an NRMSE percentage (the paper's Table I).

The identified input is always the measured pressure: the pump (motor speed to
pressure) is known physics, the bending block is what varies between actuators.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from scipy import optimize, signal, stats
from spa_gripper.core.errors import IdentificationError
from spa_gripper.core.identification.records import StepExperiment


# -- the second-order fit ----------------------------------------------------------------
def simulate_bending(time: np.ndarray, pressure: np.ndarray, natural_frequency: float,
                     damping_ratio: float, static_gain: float, dead_time: float = 0.0,
                     initial_angle: Optional[float] = None,
                     initial_pressure: Optional[float] = None) -> np.ndarray:
    """
    Angle of the second-order bending model driven by a pressure record.

    Parameters
    ----------
    time : numpy.ndarray
        Uniform sample times, s.
    pressure : numpy.ndarray
        Gauge pressure at those times, Pa (linear between samples).
    natural_frequency : float
        wn, rad/s.
    damping_ratio : float
        zeta.
    static_gain : float
        K = theta / P at rest, rad/Pa.
    dead_time : float
        Input delay, s (fractional delays are interpolated).
    initial_angle : float, optional
        Angle at rest before the record, rad (default: static at the initial pressure).
    initial_pressure : float, optional
        Pressure at rest before the record, Pa (default: the first sample).

    Returns
    -------
    numpy.ndarray
        The model's angle, rad.

    """
    dt = float(time[1] - time[0])
    p_rest = float(pressure[0]) if initial_pressure is None else initial_pressure
    p = np.interp(time - dead_time, time, pressure, left=pressure[0]) - p_rest
    wn, z = natural_frequency, damping_ratio
    num = [static_gain * wn * wn]
    den = [1.0, 2.0 * z * wn, wn * wn]
    # First-order hold: the pressure is sampled, not held (ZOH would lag it by dt / 2
    # and bias wn up to compensate).
    bd, ad, _ = signal.cont2discrete((num, den), dt, method='foh')
    theta = signal.lfilter(np.ravel(bd), ad, p)
    base = static_gain * p_rest if initial_angle is None else initial_angle
    return theta + base


PRESSURE_FILTER_CUTOFF = 5.0
"""Hz: zero-phase low-pass of the measured pressure before it drives the model."""


def smooth_pressure(pressure: np.ndarray, dt: float,
                    cutoff: float = PRESSURE_FILTER_CUTOFF) -> np.ndarray:
    """
    Zero-phase (forward-backward) 2nd-order Butterworth low-pass of a pressure record.

    Sensor noise and ADC steps on the *input* bias an output-error fit (errors in
    variables); the bending responds far below ``cutoff``, and a zero-phase filter
    adds no delay.  Records too short or sampled too slowly are returned as is.
    """
    nyquist = 0.5 / dt
    if cutoff >= 0.9 * nyquist or pressure.size < 20:
        return pressure
    b, a = signal.butter(2, cutoff / nyquist)
    return signal.filtfilt(b, a, pressure)


def rest_baseline(experiment: StepExperiment) -> Tuple[float, float]:
    """
    Angle (rad) and pressure (Pa) at rest before the step: means over the pre-step samples.

    One sample is noise and quantization (a quarter degree on the flex ADC); the
    pre-step mean is the rest the model starts from.  Pre-step = before the
    pressure has moved 5 % of its total change (at least the first sample).
    """
    p, y = experiment.pressure, experiment.angle
    n_tail = max(5, p.size // 10)
    change = float(np.mean(p[-n_tail:]) - p[0])
    moved = np.abs(p - p[0]) > 0.05 * abs(change) if change != 0.0 else np.zeros(p.size, bool)
    first = int(np.argmax(moved)) if np.any(moved) else p.size
    first = max(first, 1)
    return float(np.mean(y[:first])), float(np.mean(p[:first]))


def nrmse_fit(measured: np.ndarray, model: np.ndarray) -> float:
    """Return the fit ``100 (1 - ||y - y_model|| / ||y - mean(y)||)``, % (MATLAB's ``compare``)."""
    measured = np.asarray(measured, dtype=float)
    spread = np.linalg.norm(measured - measured.mean())
    if spread == 0.0:
        return -math.inf
    return float(100.0 * (1.0 - np.linalg.norm(measured - model) / spread))


@dataclass(frozen=True)
class SecondOrderFit:
    """
    Least-squares fit of the bending model to one experiment.

    Attributes
    ----------
    name : str
        The experiment.
    damping_ratio, natural_frequency, static_gain, dead_time : float
        Fitted zeta, wn (rad/s), K (rad/Pa) and input delay (s).
    standard_errors : dict
        One-sigma standard error of each fitted parameter (same keys, same units),
        from the Jacobian at the optimum; residuals of a step are correlated, so
        these are a lower bound on the real uncertainty.
    fit_percent : float
        NRMSE fit to the measured angle, %.
    residual_std : float
        Standard deviation of the angle residual, rad.
    fitted : tuple
        Names of the parameters that were fitted (the others held at their guess).

    """

    name: str
    damping_ratio: float
    natural_frequency: float
    static_gain: float
    dead_time: float
    standard_errors: Dict[str, float]
    fit_percent: float
    residual_std: float
    fitted: Tuple[str, ...]

    def model_angle(self, experiment: StepExperiment) -> np.ndarray:
        """Return the fitted model's angle for ``experiment`` (resampled uniformly), rad."""
        run = experiment.uniform()
        y0, p0 = rest_baseline(run)
        return simulate_bending(run.time, run.pressure, self.natural_frequency,
                                self.damping_ratio, self.static_gain, self.dead_time, y0, p0)


_PARAMETERS = ('damping_ratio', 'natural_frequency', 'static_gain', 'dead_time')


def fit_second_order(experiment: StepExperiment, natural_frequency: Optional[float] = None,
                     static_gain: Optional[float] = None, fit_natural_frequency: bool = True,
                     fit_static_gain: bool = True, fit_dead_time: bool = True,
                     max_dead_time: float = 0.3) -> SecondOrderFit:
    """
    Fit zeta (and optionally wn, K and a dead time) to one step experiment.

    Parameters
    ----------
    experiment : StepExperiment
        The run; its measured pressure drives the model.
    natural_frequency : float, optional
        wn, rad/s: the starting guess, or the fixed value when it is not fitted
        (default: from the first peak of the response).
    static_gain : float, optional
        K, rad/Pa: guess or fixed value (default: final angle change over final
        pressure change).
    fit_natural_frequency, fit_static_gain, fit_dead_time : bool
        Which parameters besides zeta to fit.
    max_dead_time : float
        Upper bound of the dead time, s.

    Returns
    -------
    SecondOrderFit
        The parameters, their standard errors and the fit.

    Raises
    ------
    IdentificationError
        If the run does not contain a step (no pressure or angle change), or the
        fit fails or is required to fit wn without a usable guess.

    """
    run = experiment.uniform()
    t, y = run.time, run.angle
    y0, p0, dp, dy = _step_size(run, experiment.name)
    k0 = static_gain if static_gain is not None else dy / dp
    if natural_frequency is None:
        natural_frequency = _frequency_guess(t, run.pressure, y, k0)
    # Prefilter above the finger's band: 5 Hz, or five times wn for a fast finger.
    cutoff = max(PRESSURE_FILTER_CUTOFF, 5.0 * natural_frequency / (2.0 * math.pi))
    p = smooth_pressure(run.pressure, float(t[1] - t[0]), cutoff)
    space = _ParameterSpace.around(natural_frequency, k0, max_dead_time, fit_natural_frequency,
                                   fit_static_gain, fit_dead_time)

    def residual(v: np.ndarray) -> np.ndarray:
        q = space.unpack(v)
        return simulate_bending(t, p, q['natural_frequency'], q['damping_ratio'],
                                q['static_gain'], q['dead_time'], y0, p0) - y

    starts = space.starts()
    if fit_dead_time:
        # The best delay-free fit is one more start: the dead time trades against wn, and
        # from a delay-free start the search only improves on it.
        base = fit_second_order(experiment, natural_frequency, static_gain,
                                fit_natural_frequency, fit_static_gain, False, max_dead_time)
        starts.append(space.scaled({n: getattr(base, n) for n in space.free}))
    result = _best_fit(residual, starts, space, experiment.name)
    values = space.unpack(result.x)
    res = result.fun
    return SecondOrderFit(experiment.name, values['damping_ratio'],
                          values['natural_frequency'], values['static_gain'],
                          values['dead_time'], space.standard_errors(result),
                          nrmse_fit(y, y + res), float(np.std(res)), tuple(space.free))


# -- a record that need not start at rest --------------------------------------------------
def free_response(time: np.ndarray, natural_frequency: float, damping_ratio: float,
                  offset: float, rate: float) -> np.ndarray:
    """
    Return the bending model's unforced motion from ``offset`` (rad) and ``rate`` (rad/s).

    ``e'' + 2 zeta wn e' + wn^2 e = 0`` from ``time[0]``, in closed form (under-, critically
    or over-damped).
    """
    t = np.asarray(time, dtype=float) - float(time[0])
    wn, z = natural_frequency, damping_ratio
    if abs(z - 1.0) < 1.0e-6:
        return (offset + (rate + wn * offset) * t) * np.exp(-wn * t)
    if z < 1.0:
        wd = wn * math.sqrt(1.0 - z * z)
        return np.exp(-z * wn * t) * (offset * np.cos(wd * t) +
                                      (rate + z * wn * offset) / wd * np.sin(wd * t))
    root = wn * math.sqrt(z * z - 1.0)
    r1, r2 = -z * wn + root, -z * wn - root
    c1 = (rate - r2 * offset) / (r1 - r2)
    return c1 * np.exp(r1 * t) + (offset - c1) * np.exp(r2 * t)


ANY_START_FREQUENCY_GRID = (0.8, 0.9, 1.0, 1.1, 1.25)
"""x the guessed wn: the coarse grid :func:`fit_any_start` refines from."""
ANY_START_DAMPING_GRID = (0.2, 0.35, 0.5, 0.65, 0.8, 1.0, 1.4)
"""zeta: the coarse grid :func:`fit_any_start` refines from."""


@dataclass(frozen=True)
class RecordFit:
    """
    The bending model fitted to a record that need not start at rest.

    Attributes
    ----------
    damping_ratio, natural_frequency, static_gain : float
        zeta, wn (rad/s) and K (rad/Pa).
    fit_percent : float
        NRMSE fit to the measured angle, %.
    residual_std : float
        Standard deviation of the angle residual, rad.

    """

    damping_ratio: float
    natural_frequency: float
    static_gain: float
    fit_percent: float
    residual_std: float


def fit_any_start(experiment: StepExperiment, natural_frequency: float) -> RecordFit:
    """
    Fit zeta, wn and K to a record whose first samples are no rest (variable projection).

    The angle is ``K F[p] + a f1 + b f2 + c``: ``F[p]`` the unit-gain response to the
    measured pressure from a zero state, ``f1`` and ``f2`` the free responses to a unit
    initial angle and rate (whatever the finger was doing at the first sample) and ``c``
    the sensor's offset.  For each (zeta, wn) those four enter linearly and are solved by
    linear least squares, so the nonlinear search is over two parameters only (20-40 ms
    for a 5 s record; a search over all five took 15 times longer).  A calibration's
    record is such a record: it
    may start while the fingers still move after a release, and its pressure wanders
    under position control, so no sample is a baseline.

    Parameters
    ----------
    experiment : StepExperiment
        The record; its measured pressure drives the model.
    natural_frequency : float
        wn, rad/s: the starting guess.

    Raises
    ------
    IdentificationError
        If the record holds no step, or the fit fails.

    """
    run = experiment.uniform()
    t, y = run.time, run.angle
    _step_size(run, experiment.name)
    cutoff = max(PRESSURE_FILTER_CUTOFF, 5.0 * natural_frequency / (2.0 * math.pi))
    p = smooth_pressure(run.pressure, float(t[1] - t[0]), cutoff)
    ones = np.ones_like(t)

    def basis(v: np.ndarray) -> np.ndarray:
        wn, z = v[0] * natural_frequency, v[1]
        return np.column_stack([simulate_bending(t, p, wn, z, 1.0, 0.0, 0.0, 0.0),
                                free_response(t, wn, z, 1.0, 0.0),
                                free_response(t, wn, z, 0.0, 1.0), ones])

    def residual(v: np.ndarray) -> np.ndarray:
        a = basis(v)
        coef, *_ = np.linalg.lstsq(a, y, rcond=None)
        return a @ coef - y

    # The search starts from the best of a coarse grid (the cost trades zeta against wn
    # and has local minima), then refines by least squares.
    grid = [np.array([w, z]) for w in ANY_START_FREQUENCY_GRID for z in ANY_START_DAMPING_GRID]
    start = min(grid, key=lambda v: float(np.sum(residual(v) ** 2)))
    try:
        best = optimize.least_squares(residual, start, bounds=(np.array([0.05, 0.02]),
                                                               np.array([20.0, 3.0])),
                                      x_scale='jac')
    except (ValueError, np.linalg.LinAlgError) as err:
        raise IdentificationError(f'{experiment.name}: the fit failed: {err}') from err
    if not best.success:
        raise IdentificationError(f'{experiment.name}: the fit did not converge')
    coef, *_ = np.linalg.lstsq(basis(best.x), y, rcond=None)
    res = best.fun
    return RecordFit(float(best.x[1]), float(best.x[0] * natural_frequency), float(coef[0]),
                     nrmse_fit(y, y + res), float(np.std(res)))


def _step_size(run: StepExperiment, name: str) -> Tuple[float, float, float, float]:
    """Return the rest baseline and the step (y0 rad, p0 Pa, dp Pa, dy rad), or raise."""
    y0, p0 = rest_baseline(run)
    n_tail = max(5, run.time.size // 10)
    dp = float(np.mean(run.pressure[-n_tail:]) - p0)
    dy = float(np.mean(run.angle[-n_tail:]) - y0)
    if abs(dp) < 1.0e3 or abs(dy) < math.radians(2.0):
        raise IdentificationError(
            f'{name}: no step in the record (pressure change {dp:.0f} Pa, angle '
            f'change {math.degrees(dy):.2f} deg); need >= 1 kPa and >= 2 deg')
    return y0, p0, dp, dy


@dataclass(frozen=True)
class _ParameterSpace:
    """The fitted parameters, scaled to order one around their guesses, with bounds."""

    free: Tuple[str, ...]
    guess: Dict[str, float]
    scale: Dict[str, float]
    lower: Dict[str, float]
    upper: Dict[str, float]

    @classmethod
    def around(cls, natural_frequency: float, gain: float, max_dead_time: float,
               fit_natural_frequency: bool, fit_static_gain: bool,
               fit_dead_time: bool) -> '_ParameterSpace':
        free = ('damping_ratio',) + ('natural_frequency',) * fit_natural_frequency + \
            ('static_gain',) * fit_static_gain + ('dead_time',) * fit_dead_time
        return cls(
            free,
            {'damping_ratio': 0.5, 'natural_frequency': natural_frequency,
             'static_gain': gain, 'dead_time': 0.0},
            {'damping_ratio': 1.0, 'natural_frequency': natural_frequency,
             'static_gain': abs(gain), 'dead_time': 0.1},
            {'damping_ratio': 0.02, 'natural_frequency': 0.05 * natural_frequency,
             'static_gain': -math.inf, 'dead_time': 0.0},
            {'damping_ratio': 3.0, 'natural_frequency': 20.0 * natural_frequency,
             'static_gain': math.inf, 'dead_time': max_dead_time})

    def unpack(self, v: np.ndarray) -> Dict[str, float]:
        values = dict(self.guess)
        for name, x in zip(self.free, v):
            values[name] = x * self.scale[name]
        return values

    def scaled(self, values: Dict[str, float]) -> np.ndarray:
        return np.array([values[n] / self.scale[n] for n in self.free])

    def bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        return (np.array([self.lower[n] / self.scale[n] for n in self.free]),
                np.array([self.upper[n] / self.scale[n] for n in self.free]))

    def starts(self) -> List[np.ndarray]:
        # A few starting dampings and frequencies: the cost has local minima trading zeta
        # against wn.
        return [self.scaled({n: (z0 if n == 'damping_ratio' else
                                 w0 * self.guess[n] if n == 'natural_frequency' else
                                 self.guess[n]) for n in self.free})
                for z0 in (0.3, 0.6, 1.0) for w0 in (0.85, 1.0, 1.2)]

    def standard_errors(self, result) -> Dict[str, float]:
        """Return each parameter's standard error from the fit's Jacobian (0 when fixed)."""
        res = result.fun
        sigma2 = float(res @ res) / max(1, res.size - len(self.free))
        try:
            cov = np.linalg.pinv(result.jac.T @ result.jac) * sigma2
        except np.linalg.LinAlgError:
            cov = np.full((len(self.free), len(self.free)), math.nan)
        errors = dict.fromkeys(_PARAMETERS, 0.0)
        for i, n in enumerate(self.free):
            errors[n] = float(math.sqrt(max(cov[i, i], 0.0)) * self.scale[n])
        return errors


def _best_fit(residual, starts: List[np.ndarray], space: _ParameterSpace, name: str):
    """Run least squares from every start; return the lowest-cost converged result."""
    lb, ub = space.bounds()
    result = None
    for x0 in starts:
        x0 = np.clip(x0, lb + 1e-9, ub - 1e-9)
        try:
            trial = optimize.least_squares(residual, x0, bounds=(lb, ub), x_scale='jac')
        except (ValueError, np.linalg.LinAlgError) as err:
            raise IdentificationError(f'{name}: the fit failed: {err}') from err
        if trial.success and (result is None or trial.cost < result.cost):
            result = trial
    if result is None:
        raise IdentificationError(f'{name}: the fit did not converge')
    return result


def _frequency_guess(t: np.ndarray, p: np.ndarray, y: np.ndarray, gain: float) -> float:
    """Guess wn from the first peak of the step, or from its 63 % rise time without overshoot."""
    dy = y - y[0]
    final = float(np.mean(dy[-max(5, dy.size // 10):]))
    # Time from the pressure's half rise (the step's own start).
    dp = p - p[0]
    start = int(np.argmax(np.abs(dp) >= 0.5 * abs(dp[-1])))
    peak = int(np.argmax(dy * math.copysign(1.0, final)))
    overshoot = abs(dy[peak]) / abs(final) - 1.0
    if overshoot > 0.02 and peak > start:
        zeta = -math.log(overshoot) / math.sqrt(math.pi ** 2 + math.log(overshoot) ** 2)
        tp = t[peak] - t[start]
        return math.pi / (tp * math.sqrt(1.0 - zeta ** 2))
    rise = int(np.argmax(np.abs(dy) >= 0.63 * abs(final)))
    tr = max(t[rise] - t[start], t[1] - t[0])
    return 1.6 / tr


@dataclass(frozen=True)
class ParameterSummary:
    """A parameter over experiments: nominal value, perturbation and confidence interval."""

    nominal: float
    perturbation: float        # half-width of the observed range around the nominal
    std: float                 # sample standard deviation
    ci_low: float              # confidence interval of the nominal (the mean)
    ci_high: float
    confidence: float
    values: Tuple[float, ...]


@dataclass(frozen=True)
class FitSummary:
    """The nominal model over experiments (the paper's zeta + delta zeta = 0.6 +- 0.1)."""

    damping_ratio: ParameterSummary
    natural_frequency: ParameterSummary
    static_gain: ParameterSummary
    dead_time: ParameterSummary
    count: int


def summarize_parameter(values: Sequence[float], confidence: float = 0.95) -> ParameterSummary:
    """
    Mean, range half-width, std and Student-t confidence interval of the mean.

    Raises
    ------
    IdentificationError
        For fewer than one value or a confidence outside (0, 1).

    """
    arr = np.asarray(list(values), dtype=float)
    if arr.size == 0:
        raise IdentificationError('no values to summarize')
    if not 0.0 < confidence < 1.0:
        raise IdentificationError(f'confidence must lie in (0, 1), got {confidence}')
    mean = float(arr.mean())
    perturbation = float(np.max(np.abs(arr - mean)))
    if arr.size > 1:
        std = float(arr.std(ddof=1))
        half = float(stats.t.ppf(0.5 + confidence / 2.0, arr.size - 1)) * std / math.sqrt(arr.size)
    else:
        std, half = 0.0, math.inf
    return ParameterSummary(mean, perturbation, std, mean - half, mean + half, confidence,
                            tuple(float(v) for v in arr))


def summarize_fits(fits: Sequence[SecondOrderFit], confidence: float = 0.95) -> FitSummary:
    """Summarize the fits of several experiments (see :func:`summarize_parameter`)."""
    if not fits:
        raise IdentificationError('no fits to summarize')
    return FitSummary(*(summarize_parameter([getattr(f, n) for f in fits], confidence)
                        for n in _PARAMETERS), count=len(fits))
