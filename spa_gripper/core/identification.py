# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Identification from step experiments (ROS-free): the paper's sections III-A and IV.

* :class:`StepExperiment` holds one recorded run (time, the commanded input, the
  bending angle and the gauge pressure); it comes from CSV (:func:`load_csv`), a
  rosbag2 bag (:mod:`spa_gripper.core.bagio`) or the simulator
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

import csv
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from scipy import optimize, signal, stats
from spa_gripper.core.errors import IdentificationError

INPUT_KINDS = ('motor_speed', 'pressure')
"""What the ``input`` column of an experiment is: pump motor speed (rad/s) or pressure (Pa)."""

_INPUT_COLUMNS = {'motor_speed': 'input_motor_speed_rad_s', 'pressure': 'input_pressure_pa'}
_CSV_COLUMNS = ('time_s', 'angle_rad', 'pressure_pa_gauge')

MIN_SAMPLES = 50


@dataclass(frozen=True)
class StepExperiment:
    """
    One recorded step experiment of one finger.

    Attributes
    ----------
    name : str
        Label (P1, P2, ... in the paper).
    time : numpy.ndarray
        Sample times, s, strictly increasing.
    command : numpy.ndarray
        The commanded input: pump motor speed (rad/s) or pressure (Pa), see ``input_kind``.
    angle : numpy.ndarray
        Measured bending angle, rad.
    pressure : numpy.ndarray
        Measured gauge pressure, Pa.
    input_kind : str
        One of :data:`INPUT_KINDS`.

    """

    name: str
    time: np.ndarray
    command: np.ndarray
    angle: np.ndarray
    pressure: np.ndarray
    input_kind: str = 'motor_speed'

    def __post_init__(self) -> None:
        if self.input_kind not in INPUT_KINDS:
            raise IdentificationError(
                f'{self.name}: input_kind must be one of {INPUT_KINDS}, got {self.input_kind!r}')
        arrays = {}
        for key in ('time', 'command', 'angle', 'pressure'):
            value = np.asarray(getattr(self, key), dtype=float).ravel()
            arrays[key] = value
            object.__setattr__(self, key, value)
        n = arrays['time'].size
        if any(a.size != n for a in arrays.values()):
            raise IdentificationError(f'{self.name}: time, command, angle and pressure differ in '
                                      f'length ({[a.size for a in arrays.values()]})')
        if n < MIN_SAMPLES:
            raise IdentificationError(f'{self.name}: {n} samples; at least {MIN_SAMPLES} needed')
        for key, value in arrays.items():
            if not np.all(np.isfinite(value)):
                raise IdentificationError(f'{self.name}: non-finite values in {key}')
        if np.any(np.diff(arrays['time']) <= 0.0):
            raise IdentificationError(f'{self.name}: time must increase strictly')

    @property
    def sample_period(self) -> float:
        """Median sample period, s."""
        return float(np.median(np.diff(self.time)))

    @property
    def duration(self) -> float:
        """Length of the record, s."""
        return float(self.time[-1] - self.time[0])

    def uniform(self, period: Optional[float] = None) -> 'StepExperiment':
        """Return the run resampled on a uniform grid of ``period`` s (linear interpolation)."""
        period = period or self.sample_period
        t = np.arange(self.time[0], self.time[-1] + 0.5 * period, period)
        t = t[t <= self.time[-1]]

        def at(values: np.ndarray) -> np.ndarray:
            return np.interp(t, self.time, values)

        return StepExperiment(self.name, t - t[0], at(self.command), at(self.angle),
                              at(self.pressure), self.input_kind)


# -- CSV ---------------------------------------------------------------------------------
def save_csv(experiment: StepExperiment, path: Union[str, Path]) -> Path:
    """
    Write ``experiment`` as CSV: a ``# name:`` line, then a header and one row per sample.

    Columns: ``time_s``, ``input_motor_speed_rad_s`` or ``input_pressure_pa``,
    ``angle_rad``, ``pressure_pa_gauge``; full float precision (a CSV read back
    gives the same numbers).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('w', newline='') as f:
        f.write(f'# name: {experiment.name}\n')
        writer = csv.writer(f)
        writer.writerow(['time_s', _INPUT_COLUMNS[experiment.input_kind], 'angle_rad',
                         'pressure_pa_gauge'])
        for row in zip(experiment.time, experiment.command, experiment.angle,
                       experiment.pressure):
            writer.writerow([repr(float(v)) for v in row])
    return path


def load_csv(path: Union[str, Path], name: Optional[str] = None) -> StepExperiment:
    """
    Read a step experiment from CSV (see :func:`save_csv`; ``#`` lines are comments).

    Raises
    ------
    IdentificationError
        If the file is missing, a column is missing or unknown, or a value is not a number.

    """
    path = Path(path)
    if not path.is_file():
        raise IdentificationError(f'{path}: no such file')
    label = name
    rows: List[List[str]] = []
    header: Optional[List[str]] = None
    with path.open(newline='') as f:
        for lineno, row in enumerate(csv.reader(f), start=1):
            if not row or not ''.join(row).strip():
                continue
            if row[0].lstrip().startswith('#'):
                text = ','.join(row).lstrip('# ').strip()
                if text.startswith('name:') and label is None:
                    label = text.split(':', 1)[1].strip()
                continue
            if header is None:
                header = [c.strip() for c in row]
                continue
            rows.append(row)
    if header is None:
        raise IdentificationError(f'{path}: no header row')
    kinds = [k for k, col in _INPUT_COLUMNS.items() if col in header]
    missing = [c for c in _CSV_COLUMNS if c not in header]
    if missing or len(kinds) != 1:
        raise IdentificationError(
            f'{path}: columns must be {_CSV_COLUMNS[0]}, one of {list(_INPUT_COLUMNS.values())}, '
            f'{_CSV_COLUMNS[1]}, {_CSV_COLUMNS[2]}; got {header}')
    index = [header.index(c) for c in
             (_CSV_COLUMNS[0], _INPUT_COLUMNS[kinds[0]], _CSV_COLUMNS[1], _CSV_COLUMNS[2])]
    try:
        data = np.array([[float(r[i]) for i in index] for r in rows], dtype=float)
    except (ValueError, IndexError) as err:
        raise IdentificationError(f'{path}: a row is not four numbers: {err}') from None
    if data.size == 0:
        raise IdentificationError(f'{path}: no data rows')
    return StepExperiment(label or path.stem, data[:, 0] - data[0, 0], data[:, 1], data[:, 2],
                          data[:, 3], kinds[0])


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
    y0, p0 = rest_baseline(run)
    p_raw = run.pressure
    n_tail = max(5, t.size // 10)
    dp = float(np.mean(p_raw[-n_tail:]) - p0)
    dy = float(np.mean(y[-n_tail:]) - y0)
    if abs(dp) < 1.0e3 or abs(dy) < math.radians(2.0):
        raise IdentificationError(
            f'{experiment.name}: no step in the record (pressure change {dp:.0f} Pa, angle '
            f'change {math.degrees(dy):.2f} deg); need >= 1 kPa and >= 2 deg')
    k0 = static_gain if static_gain is not None else dy / dp
    if natural_frequency is None:
        natural_frequency = _frequency_guess(t, p_raw, y, k0)
    # Prefilter above the finger's band: 5 Hz, or five times wn for a fast finger.
    cutoff = max(PRESSURE_FILTER_CUTOFF, 5.0 * natural_frequency / (2.0 * math.pi))
    p = smooth_pressure(p_raw, float(t[1] - t[0]), cutoff)
    guess = {'damping_ratio': 0.5, 'natural_frequency': natural_frequency,
             'static_gain': k0, 'dead_time': 0.0}
    free = ['damping_ratio']
    if fit_natural_frequency:
        free.append('natural_frequency')
    if fit_static_gain:
        free.append('static_gain')
    if fit_dead_time:
        free.append('dead_time')
    # Scale every parameter to order one around its guess.
    scale = {'damping_ratio': 1.0, 'natural_frequency': natural_frequency,
             'static_gain': abs(k0), 'dead_time': 0.1}
    lower = {'damping_ratio': 0.02, 'natural_frequency': 0.05 * natural_frequency,
             'static_gain': -math.inf, 'dead_time': 0.0}
    upper = {'damping_ratio': 3.0, 'natural_frequency': 20.0 * natural_frequency,
             'static_gain': math.inf, 'dead_time': max_dead_time}

    def unpack(v: np.ndarray) -> Dict[str, float]:
        values = dict(guess)
        for name, x in zip(free, v):
            values[name] = x * scale[name]
        return values

    def residual(v: np.ndarray) -> np.ndarray:
        q = unpack(v)
        return simulate_bending(t, p, q['natural_frequency'], q['damping_ratio'],
                                q['static_gain'], q['dead_time'], y0, p0) - y

    lb = np.array([lower[n] / scale[n] for n in free])
    ub = np.array([upper[n] / scale[n] for n in free])
    result = None
    # A few starting dampings: the cost has local minima trading zeta against wn; and
    # the dead time trades against wn too, so the best delay-free fit is a start as well.
    starts = [np.array([(z0 if n == 'damping_ratio' else
                         w0 * guess[n] if n == 'natural_frequency' else guess[n]) / scale[n]
                        for n in free])
              for z0 in (0.3, 0.6, 1.0) for w0 in (0.85, 1.0, 1.2)]
    if fit_dead_time:
        # The best delay-free fit is one more start: the dead time trades against wn, and
        # from a delay-free start the search only improves on it.
        base = fit_second_order(experiment, natural_frequency, static_gain,
                                fit_natural_frequency, fit_static_gain, False, max_dead_time)
        starts.append(np.array([getattr(base, n) / scale[n] for n in free]))
    for x0 in starts:
        x0 = np.clip(x0, lb + 1e-9, ub - 1e-9)
        try:
            trial = optimize.least_squares(residual, x0, bounds=(lb, ub), x_scale='jac')
        except (ValueError, np.linalg.LinAlgError) as err:
            raise IdentificationError(f'{experiment.name}: the fit failed: {err}') from err
        if trial.success and (result is None or trial.cost < result.cost):
            result = trial
    if result is None:
        raise IdentificationError(f'{experiment.name}: the fit did not converge')
    values = unpack(result.x)
    res = result.fun
    dof = max(1, res.size - len(free))
    sigma2 = float(res @ res) / dof
    jac = result.jac
    try:
        cov = np.linalg.pinv(jac.T @ jac) * sigma2
    except np.linalg.LinAlgError:
        cov = np.full((len(free), len(free)), math.nan)
    errors = dict.fromkeys(_PARAMETERS, 0.0)
    for i, n in enumerate(free):
        errors[n] = float(math.sqrt(max(cov[i, i], 0.0)) * scale[n])
    model = y + res
    return SecondOrderFit(experiment.name, values['damping_ratio'],
                          values['natural_frequency'], values['static_gain'],
                          values['dead_time'], errors, nrmse_fit(y, model),
                          float(np.std(res)), tuple(free))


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


# -- subspace identification ---------------------------------------------------------------
@dataclass(frozen=True)
class SubspaceModel:
    """
    A discrete state-space model from pressure (Pa) to angle (rad), identified by N4SID.

    Attributes
    ----------
    name : str
        The experiment.
    order : int
        State dimension chosen.
    a, b, c, d : numpy.ndarray
        Discrete matrices in physical units (input Pa, output rad).
    dt : float
        Sample period of the model, s.
    fit_percent : float
        NRMSE fit to the estimation data (simulation from rest), %.
    fits_by_order : dict
        Fit of every order tried, %.
    singular_values : tuple
        The first singular values of the subspace decomposition (order evidence).
    criterion : str
        How the order was chosen.

    """

    name: str
    order: int
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    dt: float
    fit_percent: float
    fits_by_order: Dict[int, float]
    singular_values: Tuple[float, ...]
    criterion: str = field(default='')

    def simulate(self, pressure: np.ndarray) -> np.ndarray:
        """Angle change (rad) from rest for a pressure change record (Pa) at ``dt``."""
        return _simulate_ss(self.a, self.b, self.c, self.d, pressure)

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """Return the complex gain (rad/Pa) at ``omega`` (rad/s), evaluated at e^(j omega dt)."""
        z = np.exp(1j * np.asarray(omega, dtype=float) * self.dt)
        n = self.a.shape[0]
        eye = np.eye(n)
        out = np.empty(z.shape, dtype=complex)
        for i, zi in enumerate(z.ravel()):
            out.ravel()[i] = (self.c @ np.linalg.solve(zi * eye - self.a, self.b) + self.d)[0, 0]
        return out


def _simulate_ss(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray,
                 u: np.ndarray) -> np.ndarray:
    x = np.zeros(a.shape[0])
    y = np.empty(u.size)
    bv, cv, dv = b[:, 0], c[0], float(d[0, 0])
    for k, uk in enumerate(u):
        y[k] = cv @ x + dv * uk
        x = a @ x + bv * uk
    return y


def identify_subspace(experiment: StepExperiment, orders: Sequence[int] = (2, 3, 4, 5, 6),
                      sample_period: float = 0.02, block_rows: int = 30,
                      tolerance: float = 0.5) -> SubspaceModel:
    """
    N4SID from pressure to angle (the ``nfoursid`` package), order chosen by fit.

    The run is resampled to ``sample_period`` (a slow finger sampled at 100 Hz puts
    every pole next to 1 and conditions the problem badly) and taken as deviations
    from its first sample.  Criterion: the *lowest* order whose fit to the
    estimation data is within ``tolerance`` percentage points of the best order
    tried (parsimony; the paper tried orders 2-6).

    Parameters
    ----------
    experiment : StepExperiment
        The run.
    orders : sequence of int
        Orders to try.
    sample_period : float
        Model sample period, s.
    block_rows : int
        Block rows of the Hankel matrices.
    tolerance : float
        Order criterion, percentage points.

    Returns
    -------
    SubspaceModel
        The chosen model, with every order's fit.

    Raises
    ------
    IdentificationError
        If the run is too short for the block rows, or no order gives a stable model.

    """
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    run = experiment.uniform(sample_period)
    if run.time.size < 4 * block_rows:
        raise IdentificationError(f'{experiment.name}: {run.time.size} samples at '
                                  f'{sample_period} s are too few for {block_rows} block rows')
    y0, p0 = rest_baseline(run)
    u = run.pressure - p0
    y = run.angle - y0
    # Scale to order one: kPa-like input, degree-like output.
    u_scale = max(float(np.max(np.abs(u))), 1.0)
    y_scale = max(float(np.max(np.abs(y))), 1e-6)
    frame = pd.DataFrame({'u': u / u_scale, 'y': y / y_scale})
    n4 = NFourSID(frame, output_columns=['y'], input_columns=['u'], num_block_rows=block_rows)
    n4.subspace_identification()
    singular = tuple(float(v) for v in np.ravel(n4.R32_decomposition.eigenvalues)[:8])
    fits: Dict[int, float] = {}
    models = {}
    for order in orders:
        if not 1 <= order <= block_rows:
            raise IdentificationError(f'order {order} must lie in [1, {block_rows}]')
        ss, _ = n4.system_identification(rank=order)
        a, b, c, d = (np.asarray(m, dtype=float) for m in (ss.a, ss.b, ss.c, ss.d))
        if np.max(np.abs(np.linalg.eigvals(a))) >= 1.0:
            continue   # an unstable fit of a stable finger is not a candidate
        b_phys = b * (1.0 / u_scale)
        c_phys = c * y_scale
        d_phys = d * (y_scale / u_scale)
        y_model = _simulate_ss(a, b_phys, c_phys, d_phys, u)
        fits[order] = nrmse_fit(y, y_model)
        models[order] = (a, b_phys, c_phys, d_phys)
    if not fits:
        raise IdentificationError(f'{experiment.name}: no order in {list(orders)} gave a stable '
                                  f'model')
    best = max(fits.values())
    chosen = min(o for o, f in fits.items() if f >= best - tolerance)
    a, b, c, d = models[chosen]
    return SubspaceModel(experiment.name, chosen, a, b, c, d, sample_period, fits[chosen],
                         fits, singular,
                         f'lowest order within {tolerance} pp of the best fit '
                         f'({best:.2f} %) over orders {list(orders)}')


# -- synthetic experiments -----------------------------------------------------------------
STEP_ANGLE = math.radians(60.0)
"""Nominal angle of the default identification step, rad (mid-range: linear, no end stop)."""


def default_step_duration(design) -> float:
    """
    Length of the default step record, s: at least 8 s and ten time constants 1 / (zeta wn).

    A record that ends before the response settles leaves the static gain and the
    damping trading against each other (slow Design 2 needs about 15 s).
    """
    wn = design.true_natural_frequency or design.estimated_natural_frequency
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
        (experiments, truths): the runs and the :class:`~spa_gripper.core.plant.FingerTruth`
        behind each.

    """
    from spa_gripper.core.controller import ControllerConfig, OpenLoopController
    from spa_gripper.core.plant import FingerTruth, GripperPlant, SensorModel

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
