# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Subspace identification (N4SID, nfoursid) from pressure to angle: the paper's Table I."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Sequence, Tuple

import numpy as np
from spa_gripper.core.errors import IdentificationError
from spa_gripper.core.identification.damping import nrmse_fit, rest_baseline
from spa_gripper.core.identification.records import StepExperiment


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
