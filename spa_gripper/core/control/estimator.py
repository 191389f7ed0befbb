# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The steady-state Kalman filter on [theta, theta_dot, P], and the static-gain estimate."""

from __future__ import annotations

from collections import deque
import math
from typing import Deque, List, Optional, Tuple

import numpy as np
from spa_gripper.core.control.gains import LqiGains
from spa_gripper.core.control.shaped_move import small_matrix_exponential
from spa_gripper.core.model.finger import BendingModel


class KalmanEstimator:
    """
    Steady-state Kalman filter on [theta, theta_dot, P] with input dP/dt.

    The per-sample update is unrolled on Python floats: at three states numpy's
    per-call overhead and temporary arrays cost more than the arithmetic.
    """

    def __init__(self, design: LqiGains) -> None:
        self._a = tuple(float(v) for v in np.asarray(design.Ad).ravel())
        self._b = tuple(float(v) for v in np.asarray(design.Bd).ravel())
        self._m = tuple(float(v) for v in np.asarray(design.kalman_gain).ravel())
        self.x = [0.0, 0.0, 0.0]
        self.initialised = False

    def reset(self, theta: float, pressure: float) -> None:
        """Start from a measurement at rest."""
        self.x = [float(theta), 0.0, float(pressure)]
        self.initialised = True

    def predict(self, last_input: float) -> None:
        """Advance one period on the model alone (a sample that never came), input Pa/s."""
        if self.initialised:
            self.x = self._predicted(last_input)

    def _predicted(self, last_input: float) -> List[float]:
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = self._a
        b0, b1, b2 = self._b
        x0, x1, x2 = self.x
        return [a00 * x0 + a01 * x1 + a02 * x2 + b0 * last_input,
                a10 * x0 + a11 * x1 + a12 * x2 + b1 * last_input,
                a20 * x0 + a21 * x1 + a22 * x2 + b2 * last_input]

    def update(self, theta: float, pressure: float, last_input: float) -> List[float]:
        """
        Predict with the last applied pressure rate, correct with y = [theta, P].

        Parameters
        ----------
        theta : float
            Measured angle, rad.
        pressure : float
            Measured gauge pressure, Pa.
        last_input : float
            Pressure rate applied over the last period, Pa/s.

        Returns
        -------
        list of float
            The estimate [theta (rad), theta_dot (rad/s), P (Pa)] (the filter's own list).

        """
        if not self.initialised:
            self.reset(theta, pressure)
            return self.x
        m00, m01, m10, m11, m20, m21 = self._m
        p0, p1, p2 = self._predicted(last_input)
        e0 = theta - p0
        e1 = pressure - p2
        self.x = [p0 + m00 * e0 + m01 * e1, p1 + m10 * e0 + m11 * e1, p2 + m20 * e0 + m21 * e1]
        return self.x


GAIN_RATIO_LIMITS = (0.6, 1.6)
"""Range the static-gain estimate is kept in (true / model); the presets' spread is 15 %."""


class StaticGainEstimator:
    """
    How much more (or less) the finger bends than its model: true / model static gain.

    The model is driven by the *measured* pressure, so its angle ``theta_m`` is what a
    finger exactly on the model would do under the pressure the real one got, whatever
    the loop did.  With the true gain ``g`` times the model's (and wn, zeta near the
    model's) the finger bends ``theta = g theta_m``; ``g`` is the least-squares ratio of
    the two with exponential forgetting (time constant ``memory``), over samples where
    ``|theta_m|`` is at least ``min_angle`` (near zero the ratio is all noise and
    sensor offset).  It needs numpy only (the controller node runs it).

    Parameters
    ----------
    model : BendingModel
        The controller's bending model.
    dt : float
        Sample period, s.
    memory : float
        Forgetting time constant, s.
    min_angle : float
        Smallest model angle that counts, rad.
    max_rate : float
        Fastest the ratio may move, 1/s.  The first samples of a first move are few and
        biased (they measure the gain times (wn_true / wn_model)^2, and more lag on a
        finger damped more than the model): unlimited, they swung the ratio of a Design 1
        finger 22 % weak, damped 0.78, to its lower limit (0.6) within 0.1 s, and its 90
        deg step overshot 5.7 %.  On the robustness sweep (its 192 steps and 768 on
        sixteen other seeds) limits of 1 / 3 / 5 / 10 / s and none failed 6 / 3 / 2 / 3 /
        3 steps; at 5 / s the step benchmark is unchanged.

    """

    def __init__(self, model: BendingModel, dt: float, memory: float = 0.5,
                 min_angle: float = math.radians(3.0), max_rate: float = 5.0) -> None:
        big = np.zeros((3, 3))
        big[:2, :] = model.state_rows() * dt
        phi = small_matrix_exponential(big)
        self._a = (float(phi[0, 0]), float(phi[0, 1]), float(phi[1, 0]), float(phi[1, 1]))
        self._g = (float(phi[0, 2]), float(phi[1, 2]))
        self._static_gain = model.static_gain
        self._settings = (memory, min_angle, max_rate)
        self._forget = math.exp(-dt / memory)
        self._min_angle = min_angle
        self._max_step = max_rate * dt
        self._cross = 0.0
        self._square = 0.0
        self.model_angle = 0.0
        self._model_rate = 0.0
        self.ratio = 1.0
        self.initialised = False

    def restart(self) -> None:
        """Restart the model after a measurement outage (the ratio learnt is kept)."""
        self.initialised = False

    def rebased(self, model: BendingModel, dt: float) -> 'StaticGainEstimator':
        """
        Return this estimate on another model or period, with everything it has learnt.

        A controller retuned on a measured damping (or another rate) must run its model
        on the new dynamics: carried over as it was, the old model's transients were read
        as gain error and a Design 4 finger damped at 0.51 landed in 0.91 s instead of 0.75.
        """
        new = StaticGainEstimator(model, dt, *self._settings)
        new._cross, new._square = self._cross, self._square
        new.model_angle, new._model_rate = self.model_angle, self._model_rate
        new.ratio, new.initialised = self.ratio, self.initialised
        return new

    def advance(self, pressure: float) -> None:
        """Advance the model one period on ``pressure`` (Pa) without learning (a missed sample)."""
        if self.initialised and math.isfinite(pressure):
            self._propagate(pressure)

    def _propagate(self, pressure: float) -> None:
        a00, a01, a10, a11 = self._a
        g0, g1 = self._g
        x0, x1 = self.model_angle, self._model_rate
        self.model_angle = a00 * x0 + a01 * x1 + g0 * pressure
        self._model_rate = a10 * x0 + a11 * x1 + g1 * pressure

    def update(self, theta: float, pressure: float, learn: bool = True) -> float:
        """
        Advance the model with the measured pressure and, if ``learn``, refine the ratio.

        Parameters
        ----------
        theta : float
            Measured angle, rad.
        pressure : float
            Measured gauge pressure, Pa.
        learn : bool
            False while the finger may be stopped by an object (its angle then says
            nothing about its gain): the model runs on, the ratio stays.

        Returns
        -------
        float
            The ratio, true / model static gain, within :data:`GAIN_RATIO_LIMITS`.

        """
        if not self.initialised:
            # At rest where the finger is, as the ratio learnt sees it (theta = ratio x model):
            # that sample says nothing new.  (At rest on the measured pressure instead, one
            # noisy first sample -- 2.5 kPa, 3 deg of Design 1 -- put the model 3 deg from a
            # finger at 0, which "learnt" the lowest ratio before any move.)
            start = theta / self.ratio if math.isfinite(theta) else self._static_gain * pressure
            self.model_angle, self._model_rate = start, 0.0
            self.initialised = True
        else:
            self._propagate(pressure)
        m = self.model_angle
        if learn and abs(m) >= self._min_angle and math.isfinite(theta):
            self._cross = self._forget * self._cross + m * theta
            self._square = self._forget * self._square + m * m
            low, high = GAIN_RATIO_LIMITS
            fitted = min(max(self._cross / self._square, low), high)
            step = self._max_step
            self.ratio = min(max(fitted, self.ratio - step), self.ratio + step)
        return self.ratio


MOTOR_LAG_CANDIDATES = tuple(0.005 * k for k in range(25))
"""Motor lags the estimate chooses among, s (0-120 ms; refined between neighbours)."""


class MotorLagEstimator:
    """
    How long the motor lags its command: the first-order time constant, s.

    The pressure should rise by the integral of the applied rate (the commanded motor
    speed times the pump's gain); a motor that lags delivers that integral late.  For
    every candidate lag ``tau`` the applied rate is passed through a first-order lag of
    ``tau`` (exact over the zero-order hold) and its integral over a sliding window of
    ``window`` is compared with the measured pressure increment over the same window,
    with a free scale (a pump whose gain is off by a factor is not a lag).  The sums of
    squares are kept with exponential forgetting (time constant ``memory``); the estimate
    is the most probable candidate under a Gaussian prior (``prior``, ``prior_std``), the
    noise of an increment taken as twice the pressure sensor's variance (overlapping
    windows count once per window length), refined by a parabola through the best
    candidate's neighbours.  Only lags seen while the pressure moves count: at rest every
    candidate predicts nothing and the prior keeps the estimate.  The cost is -2 log of
    the posterior, so its curvature at the minimum gives the estimate's spread
    (:attr:`spread`, reported in the controller's diagnostics): a few windows at a move's
    onset read a lag far from the truth with a spread to match.  (The slow-motor decision
    stays on the estimate: one on its lower confidence bound found real 40 ms motors too
    late, see benchmarks/README.md.)  It needs numpy only.

    Parameters
    ----------
    dt : float
        Sample period, s.
    prior : float
        The lag expected before any evidence, s.
    pressure_noise_std : float
        Pressure sensor noise, Pa.
    prior_std : float
        Spread of the prior, s.
    window : float
        Length of the increments compared, s.
    memory : float
        Forgetting time constant, s.

    """

    def __init__(self, dt: float, prior: float, pressure_noise_std: float,
                 prior_std: float = 0.02, window: float = 0.05, memory: float = 30.0) -> None:
        if not (dt > 0.0 and prior >= 0.0 and pressure_noise_std > 0.0 and prior_std > 0.0):
            raise ValueError('MotorLagEstimator needs dt, noise and prior spread > 0, prior >= 0')
        self._tau = np.array(MOTOR_LAG_CANDIDATES)
        self._dt = dt
        # Exact over one hold of the applied rate r: the lagged rate q decays toward r by
        # e^(-dt / tau) and its integral is r dt + (q - r) tau (1 - e^(-dt / tau)); the
        # zero lag decays at once (the exponential underflows to 0).
        self._decay = np.exp(-dt / np.maximum(self._tau, 1e-12))
        self._carry = self._tau * (1.0 - self._decay)
        self._n = max(1, int(round(window / dt)))
        self._forget = math.exp(-dt / memory)
        self._prior = prior
        self._prior_weight = 1.0 / prior_std ** 2
        self._noise_weight = 1.0 / (2.0 * pressure_noise_std ** 2 * self._n)
        self._lag: Optional[float] = prior   # None: the sums moved, recompute when asked
        self._spread = prior_std
        self.restart()
        self._s_pp = 0.0
        self._s_pi = np.zeros_like(self._tau)
        self._s_ii = np.zeros_like(self._tau)

    def restart(self) -> None:
        """Forget the recent history (after a measurement outage); what was learnt stays."""
        self._q = np.zeros_like(self._tau)
        # (pressure, the lagged integrals) of the last n + 1 samples: the window's ends.
        self._history: Deque[Tuple[float, np.ndarray]] = deque(maxlen=self._n + 1)

    @property
    def lag(self) -> float:
        """Return the lag estimate, s (found when asked: only planned moves need it)."""
        return self._found()[0]

    @property
    def spread(self) -> float:
        """Return the estimate's standard deviation, s (the prior's before any evidence)."""
        return self._found()[1]

    def _found(self) -> Tuple[float, float]:
        if self._lag is None:   # the sums moved since the last look
            self._lag, self._spread = self._most_probable()
        return self._lag, self._spread

    def update(self, pressure: float, applied_rate: float) -> None:
        """
        Take the pressure measured now and the rate applied over the period just ended.

        Non-finite samples change nothing.

        Parameters
        ----------
        pressure : float
            Measured gauge pressure, Pa.
        applied_rate : float
            Pressure rate the controller applied over the last period (its command times
            its pump gain), Pa/s.

        """
        if not (math.isfinite(pressure) and math.isfinite(applied_rate)):
            return
        history = self._history
        if history:
            # The rate held over the period that ended at this sample, through each lag.
            r = applied_rate
            integral = history[-1][1] + r * self._dt + (self._q - r) * self._carry
            self._q = r + (self._q - r) * self._decay
        else:
            integral = np.zeros_like(self._tau)
        history.append((pressure, integral))
        if len(history) == history.maxlen:
            first_pressure, first_integral = history[0]
            dp = pressure - first_pressure
            di = integral - first_integral
            f = self._forget
            self._s_pp = f * self._s_pp + dp * dp
            self._s_pi = f * self._s_pi + dp * di
            self._s_ii = f * self._s_ii + di * di
            self._lag = None

    def _most_probable(self) -> Tuple[float, float]:
        """Return the most probable lag and its standard deviation, s."""
        explained = np.where(self._s_ii > 0.0, self._s_pi ** 2 / np.maximum(self._s_ii, 1e-300),
                             0.0)
        cost = self._noise_weight * (self._s_pp - explained) + \
            self._prior_weight * (self._tau - self._prior) ** 2
        k = int(np.argmin(cost))
        step = self._tau[1] - self._tau[0]
        # The parabola through the best candidate and its neighbours (at an end of the
        # grid, through the three nearest): its vertex refines the lag, its curvature is
        # cost'' = 2 / variance.
        c = min(max(k, 1), cost.size - 2)
        left, mid, right = cost[c - 1], cost[c], cost[c + 1]
        curvature = left - 2.0 * mid + right
        spread = step * math.sqrt(2.0 / curvature) if curvature > 0.0 else math.inf
        if c == k and curvature > 0.0:
            return float(self._tau[k] + 0.5 * step * (left - right) / curvature), spread
        return float(self._tau[k]), spread
