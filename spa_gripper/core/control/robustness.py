# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The robustness weight W_T and the robust-stability test (ROS-free), paper section IV.

* :func:`multiplicative_deviations`: ``|G_k(j w) / G(j w) - 1|`` of every identified
  model ``G_k`` against the nominal bending model ``G`` over a frequency grid (the
  paper's inequality for W_T).
* :class:`RobustnessWeight` and :func:`fit_weight`: a stable, minimum-phase rational
  W_T (a product of lead/lag sections ``k prod (s / z_i + 1) / (s / p_i + 1)`` with
  positive z_i, p_i, so both properties hold by construction) fitted to the upper
  envelope of the deviations by least squares in log magnitude, then scaled so that
  it bounds every deviation on the grid.
* :func:`robust_check`: the small-gain test ``|| W_T T ||_inf < 1`` for the
  controller *as implemented*: the discrete LQI with its Kalman filter and
  integrator closed around the discrete plant.  The uncertainty multiplies the
  bending block (``theta = G (1 + W_T Delta) P``), so ``T`` is the transfer from a
  disturbance added to the angle to the nominal angle, i.e. the complementary
  sensitivity ``T K (1 + T K)^-1`` of the paper's notation with the plant ``T`` and
  controller ``K`` of its eq. and section IV.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional, Sequence, Tuple, TYPE_CHECKING

import numpy as np
from spa_gripper.core.control.gains import LqiGains
from spa_gripper.core.errors import RobustnessError
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.units import python_control
from spa_gripper.core.parameters import FROM_PRESET, ParameterSpec

if TYPE_CHECKING:  # python-control loads lazily (see python_control)
    import control


def frequency_grid(natural_frequency: float, low: float = 0.05, high: float = 10.0,
                   points: int = 80) -> np.ndarray:
    """Log-spaced grid from ``low`` to ``high`` times ``natural_frequency``, rad/s."""
    return np.logspace(math.log10(low * natural_frequency), math.log10(high * natural_frequency),
                       points)


def bending_response(model: BendingModel, omega: np.ndarray) -> np.ndarray:
    """Return the continuous bending model's gain at ``j omega`` (rad/Pa)."""
    s = 1j * np.asarray(omega, dtype=float)
    wn, z = model.omega_n, model.damping_ratio
    return model.pressure_gain / (s * s + 2.0 * z * wn * s + wn * wn)


def multiplicative_deviations(responses: Sequence[np.ndarray], nominal: np.ndarray) -> np.ndarray:
    """
    Relative deviation ``|G_k / G - 1|`` of each response from the nominal one.

    Parameters
    ----------
    responses : sequence of numpy.ndarray
        Complex frequency responses of the identified models on one grid.
    nominal : numpy.ndarray
        The nominal model's response on that grid.

    Returns
    -------
    numpy.ndarray
        Shape (len(responses), grid size), dimensionless.

    """
    nominal = np.asarray(nominal, dtype=complex)
    return np.array([np.abs(np.asarray(r, dtype=complex) / nominal - 1.0) for r in responses])


@dataclass(frozen=True)
class RobustnessWeight:
    """
    A continuous-time weight W_T(s) = numerator(s) / denominator(s).

    Coefficients are in descending powers of s (numpy/python-control order).

    Raises
    ------
    RobustnessError
        If a coefficient is not finite, the denominator is zero or improper, or the
        weight is not stable and minimum phase (every pole and zero in the open
        left half-plane).

    """

    numerator: Tuple[float, ...]
    denominator: Tuple[float, ...]

    def __post_init__(self) -> None:
        num = tuple(float(c) for c in self.numerator)
        den = tuple(float(c) for c in self.denominator)
        object.__setattr__(self, 'numerator', num)
        object.__setattr__(self, 'denominator', den)
        if not num or not den or not all(math.isfinite(c) for c in num + den):
            raise RobustnessError(f'W_T coefficients must be finite and non-empty, got '
                                  f'{num} / {den}')
        if den[0] == 0.0:
            raise RobustnessError('W_T denominator must have a non-zero leading coefficient')
        if len(num) > len(den):
            raise RobustnessError('W_T must be proper (numerator degree <= denominator degree)')
        poles = np.roots(den)
        zeros = np.roots(num) if len(num) > 1 else np.array([])
        if np.any(poles.real >= 0.0):
            raise RobustnessError(f'W_T must be stable; poles {poles}')
        if np.any(zeros.real >= 0.0):
            raise RobustnessError(f'W_T must be minimum phase; zeros {zeros}')

    def magnitude(self, omega: np.ndarray) -> np.ndarray:
        """Return ``|W_T(j omega)|`` for ``omega`` in rad/s."""
        s = 1j * np.asarray(omega, dtype=float)
        return np.abs(np.polyval(self.numerator, s) / np.polyval(self.denominator, s))

    @property
    def transfer_function(self) -> control.TransferFunction:
        """Return W_T as a python-control transfer function."""
        return python_control().tf(list(self.numerator), list(self.denominator))

    @property
    def dc_gain(self) -> float:
        """Return ``|W_T(0)|``."""
        return abs(self.numerator[-1] / self.denominator[-1])

    @property
    def high_frequency_gain(self) -> float:
        """Return ``|W_T(j inf)|`` (0 for a strictly proper weight)."""
        if len(self.numerator) < len(self.denominator):
            return 0.0
        return abs(self.numerator[0] / self.denominator[0])

    def to_parameters(self) -> dict:
        """Return the ``robustness.*`` parameter values of this weight."""
        return {'weight_numerator': list(self.numerator),
                'weight_denominator': list(self.denominator)}


def _sections_to_weight(gain: float, zeros: np.ndarray, poles: np.ndarray) -> RobustnessWeight:
    num = np.array([gain])
    den = np.array([1.0])
    for z, p in zip(zeros, poles):
        num = np.polymul(num, [1.0 / z, 1.0])
        den = np.polymul(den, [1.0 / p, 1.0])
    return RobustnessWeight(tuple(num), tuple(den))


def fit_weight(omega: np.ndarray, deviations: np.ndarray, order: int = 2,
               high_frequency_gain: float = 2.0, margin: float = 1.05) -> RobustnessWeight:
    """
    Fit a stable, minimum-phase W_T that bounds every deviation on the grid.

    Parameters
    ----------
    omega : numpy.ndarray
        Frequency grid, rad/s.
    deviations : numpy.ndarray
        Multiplicative deviations, shape (experiments, grid) (or the envelope).
    order : int
        Number of lead/lag sections (the weight's degree).
    high_frequency_gain : float
        Lower bound on ``|W_T(j inf)|``: beyond the band the data can vouch for the
        model is not trusted (an unmodelled delay alone gives up to 200 %); 0 lets
        the fit decide.
    margin : float
        Final scale-up factor over the tightest bound (>= 1).

    Returns
    -------
    RobustnessWeight
        The weight; ``magnitude(omega) >= deviations`` holds on the whole grid.

    Raises
    ------
    RobustnessError
        For malformed input (shapes, non-finite or non-positive values, order < 1,
        margin < 1).

    """
    omega = np.asarray(omega, dtype=float)
    dev = np.atleast_2d(np.asarray(deviations, dtype=float))
    if dev.shape[-1] != omega.size or omega.size < 4:
        raise RobustnessError(f'deviations {dev.shape} do not match a grid of {omega.size} '
                              'frequencies (>= 4 needed)')
    if not (np.all(np.isfinite(dev)) and np.all(np.isfinite(omega)) and np.all(omega > 0.0)):
        raise RobustnessError('deviations and frequencies must be finite (frequencies > 0)')
    if order < 1 or margin < 1.0 or not high_frequency_gain >= 0.0:
        raise RobustnessError(f'order >= 1, margin >= 1 and high_frequency_gain >= 0 needed, '
                              f'got {order}, {margin}, {high_frequency_gain}')
    envelope = np.maximum(np.max(dev, axis=0), 1e-6)
    log_env = np.log(envelope)
    w0, w1 = math.log(omega[0]), math.log(omega[-1])
    # Parameters: log gain, log zeros, log (pole / zero) ratios.
    x0 = np.concatenate([[log_env[0]], np.linspace(w0, w1, order + 2)[1:-1],
                         np.full(order, math.log(max(1.5, (high_frequency_gain + 1e-3)
                                                     / envelope[0]) ** (1.0 / order)))])

    def weight_of(x: np.ndarray) -> Tuple[float, np.ndarray, np.ndarray]:
        zeros = np.exp(x[1:1 + order])
        poles = zeros * np.exp(x[1 + order:])
        return math.exp(x[0]), zeros, poles

    def log_magnitude(x: np.ndarray) -> np.ndarray:
        gain, zeros, poles = weight_of(x)
        s = 1j * omega
        value = np.full(omega.shape, gain, dtype=complex)
        for z, p in zip(zeros, poles):
            value *= (s / z + 1.0) / (s / p + 1.0)
        return np.log(np.abs(value))

    hf_cap = math.log(2.0 * max(high_frequency_gain, float(envelope[-1])))

    def residual(x: np.ndarray) -> np.ndarray:
        err = log_magnitude(x) - log_env
        # Under the envelope costs ten times more than over it.
        res = np.where(err < 0.0, 10.0 * err, err)
        gain, zeros, poles = weight_of(x)
        hf = math.log(gain) + float(np.sum(np.log(poles / zeros)))
        # Beyond the grid: at least the stated distrust, at most twice it (no runaway).
        low_hf = min(0.0, hf - math.log(high_frequency_gain)) if high_frequency_gain > 0 else 0.0
        return np.concatenate([res, [10.0 * low_hf, 10.0 * max(0.0, hf - hf_cap)]])

    # Zeros within a decade of the grid; each section's pole/zero ratio in [1e-2, 1e3].
    lower = np.concatenate([[-30.0], np.full(order, w0 - math.log(10.0)),
                            np.full(order, math.log(1e-2))])
    upper = np.concatenate([[10.0], np.full(order, w1 + math.log(10.0)),
                            np.full(order, math.log(1e3))])
    x0 = np.clip(x0, lower + 1e-6, upper - 1e-6)
    from scipy import optimize  # lazily: ~25 MB a controller with cached gains never needs

    result = optimize.least_squares(residual, x0, bounds=(lower, upper))
    gain, zeros, poles = weight_of(result.x)
    shortfall = float(np.max(log_env - log_magnitude(result.x)))
    gain *= math.exp(max(shortfall, 0.0)) * margin
    return _sections_to_weight(gain, zeros, poles)


# -- the closed loop as implemented ----------------------------------------------------------
def closed_loop(design: LqiGains) -> control.StateSpace:
    """
    Build the discrete closed loop of the production finger controller.

    That is :class:`~spa_gripper.core.control.finger_controller.FingerController`.

    Per period k (as ``FingerController.step`` runs it, away from the limits):
    prior = Ad xh + Bd w_prev; xh = prior + M (y - C prior); w = -K xh - Ki z;
    z += dt theta_meas; the plant x+ = Ad x + Bd w.  The input is a disturbance
    added to the measured angle, the outputs are the nominal plant's angle and
    pressure.

    Returns
    -------
    control.StateSpace
        Discrete system (dt = the control period), state [x, xh_prev, w_prev, z],
        input [d], outputs [theta, P].

    """
    a, b, out = closed_loop_matrices(design)
    return python_control().ss(a, b, out, np.zeros((2, 1)), design.dt)


def closed_loop_matrices(design: LqiGains) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (A, B, C) of :func:`closed_loop` as arrays (no python-control needed)."""
    ad, bd = design.Ad, design.Bd.reshape(3, 1)
    m, k, ki, dt = design.kalman_gain, design.K.reshape(1, 3), design.Ki, design.dt
    c = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    i3 = np.eye(3)
    # xh = F xh_prev + G w_prev + M C x + M e1 d with F = (I - M C) Ad, G = (I - M C) Bd.
    f = (i3 - m @ c) @ ad
    g = (i3 - m @ c) @ bd
    mc = m @ c
    md = m[:, [0]]
    # w = -K xh - Ki z.
    w_x, w_xh, w_w, w_z, w_d = -k @ mc, -k @ f, -k @ g, np.array([[-ki]]), -k @ md
    n = 3 + 3 + 1 + 1
    a = np.zeros((n, n))
    b = np.zeros((n, 1))
    # Plant: x+ = Ad x + Bd w.
    a[0:3, 0:3] = ad + bd @ w_x
    a[0:3, 3:6] = bd @ w_xh
    a[0:3, 6:7] = bd @ w_w
    a[0:3, 7:8] = bd @ w_z
    b[0:3] = bd @ w_d
    # Filter memory: xh_prev+ = xh.
    a[3:6, 0:3] = mc
    a[3:6, 3:6] = f
    a[3:6, 6:7] = g
    b[3:6] = md
    # Input memory: w_prev+ = w.
    a[6, 0:3] = w_x
    a[6, 3:6] = w_xh
    a[6, 6] = w_w[0, 0]
    a[6, 7] = w_z[0, 0]
    b[6] = w_d[0, 0]
    # Integrator: z+ = z + dt (theta + d).
    a[7, 0] = dt
    a[7, 7] = 1.0
    b[7] = dt
    out = np.zeros((2, n))
    out[0, 0] = 1.0
    out[1, 2] = 1.0
    return a, b, out


@dataclass(frozen=True)
class RobustCheck:
    """Outcome of the small-gain test ``|| W_T T ||_inf < 1``."""

    peak: float                # || W_T T ||_inf
    peak_frequency: float      # rad/s
    margin: float              # 1 - peak (positive: robustly stable)
    complementary_peak: float  # || T ||_inf
    closed_loop_radius: float  # max |eigenvalue| of the nominal closed loop
    omega: np.ndarray
    weighted: np.ndarray       # |W_T T| on the grid
    complementary: np.ndarray  # |T| on the grid

    @property
    def passed(self) -> bool:
        """Whether the loop is robustly stable for every plant in the W_T family."""
        return self.peak < 1.0 and self.closed_loop_radius < 1.0

    def summary(self) -> str:
        """One line: PASS/FAIL, the peak, where, and the margin."""
        verdict = 'PASS' if self.passed else 'FAIL'
        extra = '' if self.closed_loop_radius < 1.0 else ' (nominal closed loop unstable)'
        return (f'{verdict}: ||W_T T||_inf = {self.peak:.4f} at {self.peak_frequency:.3g} rad/s,'
                f' margin {self.margin:+.4f}; ||T||_inf = {self.complementary_peak:.3f}{extra}')


def robust_check(design: LqiGains, weight: RobustnessWeight,
                 omega: Optional[np.ndarray] = None) -> RobustCheck:
    """
    Run the robust-stability test for the implemented discrete loop.

    Parameters
    ----------
    design : LqiGains
        The controller's gains, filter and discrete plant.
    weight : RobustnessWeight
        W_T (continuous; evaluated at the same physical frequency).
    omega : numpy.ndarray, optional
        Grid, rad/s (default: 3000 log-spaced points from 1e-3 rad/s to Nyquist),
        refined around the peak by a bounded scalar search.

    Returns
    -------
    RobustCheck
        The peak, its frequency and the margin.

    """
    a, b, c = closed_loop_matrices(design)
    c = c[[0]]
    radius = float(np.max(np.abs(np.linalg.eigvals(a))))
    nyquist = math.pi / design.dt
    if omega is None:
        omega = np.logspace(-3, math.log10(nyquist * 0.999), 3000)
    eye = np.eye(a.shape[0])

    def complementary(w: float) -> float:
        z = np.exp(1j * w * design.dt)
        return float(abs((c @ np.linalg.solve(z * eye - a, b))[0, 0]))

    t_mag = np.array([complementary(w) for w in omega])
    weighted = t_mag * weight.magnitude(omega)
    i = int(np.argmax(weighted))
    lo, hi = omega[max(i - 1, 0)], omega[min(i + 1, omega.size - 1)]
    peak, peak_w = float(weighted[i]), float(omega[i])
    if hi > lo:
        from scipy import optimize  # lazily, as above

        res = optimize.minimize_scalar(
            lambda w: -complementary(w) * float(weight.magnitude(np.array([w]))[0]),
            bounds=(lo, hi), method='bounded')
        if -res.fun > peak:
            peak, peak_w = float(-res.fun), float(res.x)
    return RobustCheck(peak, peak_w, 1.0 - peak, float(np.max(t_mag)), radius,
                       np.asarray(omega), weighted, t_mag)


class OnFailure(enum.StrEnum):
    """What a controller does when its robust check fails (``robustness.on_failure``)."""

    REFUSE = 'refuse'
    """Refuse to start."""
    WARN = 'warn'
    """Warn and run."""


ON_FAILURE = tuple(p.value for p in OnFailure)
"""The values ``robustness.on_failure`` takes."""


def weight_from_parameters(numerator, denominator) -> Optional[RobustnessWeight]:
    """
    Build W_T from ``robustness.weight_numerator`` / ``weight_denominator`` values.

    Returns None when both are empty or unset (no weight: the check is skipped).

    Raises
    ------
    RobustnessError
        If only one is given, a value is not a number, or the weight is invalid.

    """
    num = list(numerator or [])
    den = list(denominator or [])
    if not num and not den:
        return None
    if not num or not den:
        raise RobustnessError('robustness.weight_numerator and weight_denominator must be '
                              'given together')
    try:
        num_f = tuple(float(c) for c in num)
        den_f = tuple(float(c) for c in den)
    except (TypeError, ValueError):
        raise RobustnessError(f'W_T coefficients must be numbers, got {num} / {den}') from None
    return RobustnessWeight(num_f, den_f)


ROBUSTNESS_PARAMETERS = (
    ParameterSpec('robustness.weight_numerator', 'double_array', FROM_PRESET, '',
                  'W_T of the robust check, numerator, descending powers of s (identify '
                  'writes it); unset with the denominator: the check is skipped.',
                  read_only=True, optional=True, preset='design_preset'),
    ParameterSpec('robustness.weight_denominator', 'double_array', FROM_PRESET, '',
                  'W_T denominator, descending powers of s.', read_only=True, optional=True,
                  preset='design_preset'),
    ParameterSpec('robustness.on_failure', 'string', 'refuse', '',
                  'What a loop that fails ||W_T T||_inf < 1 does: refuse to start, or warn.',
                  choices=ON_FAILURE, read_only=True),
)
"""The controller's robust-check parameters (defaults: the preset's ``robustness`` group)."""
