# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Gain design: the paper's LQR (reproduced) and the production LQI."""

import math

import control
import numpy as np
import pytest
from spa_gripper.core.control.gains import lqi_gains, LqiWeights, paper_lqr_gains
from spa_gripper.core.errors import ControllerDesignError
from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.model.system import FullSystemModel


def _authors_model() -> FullSystemModel:
    # The authors' MATLAB design: zeta 0.7, wn 1.812, lumped output gain 0.455.
    bending = BendingModel(1.812, 0.7, 3.0e-5)
    return FullSystemModel(bending, 0.455 / bending.pressure_gain)


def test_scalar_integrator_riccati_matches_the_analytic_solution():
    # x' = u, cost q x^2 + r u^2: Y = sqrt(q r), K = sqrt(q / r).
    k, y, _ = control.lqr(np.array([[0.0]]), np.array([[1.0]]), np.array([[4.0]]),
                          np.array([[1.0]]))
    assert float(y.item()) == pytest.approx(2.0)
    assert float(k.item()) == pytest.approx(2.0)


def test_paper_lqr_reproduces_the_authors_step_response():
    lqr = paper_lqr_gains(_authors_model(), p=2000.0)
    info = control.step_info(lqr.closed_loop(), SettlingTimeThreshold=0.02,
                             RiseTimeLimits=(0.1, 0.9))
    assert info['RiseTime'] == pytest.approx(0.80, abs=0.02)
    assert info['SettlingTime'] == pytest.approx(1.36, abs=0.02)
    assert info['Overshoot'] < 0.1
    assert control.dcgain(lqr.closed_loop()) == pytest.approx(1.0)


def test_paper_lqr_lyapunov_check():
    lqr = paper_lqr_gains(_authors_model(), p=2000.0)
    assert np.all(np.linalg.eigvalsh(lqr.Y) > 0.0)
    assert np.all(np.linalg.eigvalsh((lqr.lyapunov_derivative + lqr.lyapunov_derivative.T) / 2)
                  < 0.0)
    # u = -R^-1 B^T Y x with R = 1.
    b = _authors_model().canonical_state_space().B
    np.testing.assert_allclose(lqr.K, b.T @ lqr.Y, rtol=1e-9)


def test_paper_lqr_gain_does_not_depend_on_the_output_gain():
    a = paper_lqr_gains(_authors_model())
    bending = BendingModel(1.812, 0.7, 3.0e-5)
    b = paper_lqr_gains(FullSystemModel(bending, 2.0 * 0.455 / bending.pressure_gain))
    np.testing.assert_allclose(a.K, b.K)
    assert b.Nbar == pytest.approx(a.Nbar / 2.0)


def test_paper_lqr_rejects_a_bad_weight():
    with pytest.raises(ControllerDesignError):
        paper_lqr_gains(_authors_model(), p=-1.0)


@pytest.mark.parametrize('rate', [100.0, 500.0, 1000.0])
def test_production_design_is_stable_with_margin(designs, pump, rate):
    for d in designs.values():
        design = lqi_gains(FullSystemModel.from_design(d, pump), 1.0 / rate)
        assert np.all(np.abs(design.closed_loop_eigenvalues) < 1.0)
        assert np.all(np.abs(design.estimator_eigenvalues) < 1.0)
        assert design.stability_margin > 1e-3


def test_production_design_refuses_an_insufficient_margin(designs, pump):
    model = FullSystemModel.from_design(designs['design1'], pump)
    with pytest.raises(ControllerDesignError, match='margin'):
        lqi_gains(model, 0.01, min_margin=0.5)
    with pytest.raises(ControllerDesignError, match='period'):
        lqi_gains(model, 0.0)
    with pytest.raises(ControllerDesignError, match='weight'):
        lqi_gains(model, 0.01, LqiWeights(angle=-1.0))


def test_production_integral_removes_a_constant_gain_error(designs, pump):
    # Linear check: the augmented loop has an integrator, so a constant input
    # disturbance (a model-gain error) leaves no steady-state angle error.
    model = FullSystemModel.from_design(designs['design1'], pump)
    d = lqi_gains(model, 0.01)
    n = 4
    a = np.zeros((n, n))
    a[:3, :3] = d.Ad
    a[3, 0], a[3, 3] = d.dt, 1.0
    b = np.vstack([d.Bd, [[0.0]]])
    k = np.concatenate([d.K, [d.Ki]])
    a_cl = a - b @ k[None, :]
    disturbance = np.vstack([d.Bd * 5000.0, [[0.0]]])  # 5 kPa/s unmodelled
    x = np.zeros((n, 1))
    for _ in range(3000):
        x = a_cl @ x + disturbance
    assert abs(x[0, 0]) < 1e-6
    assert math.isfinite(x[3, 0])


def test_the_gain_cache_returns_the_same_design_and_keys_on_every_input(
        designs, pump, tmp_path, monkeypatch):
    from spa_gripper.core.control import gain_cache
    from spa_gripper.core.control.gains import NoiseModel
    from spa_gripper.core.control.robustness import RobustnessWeight
    monkeypatch.setenv('SPA_GRIPPER_CACHE_DIR', str(tmp_path))
    model = FullSystemModel.from_design(designs['design1'], pump)
    fresh = lqi_gains(model, 0.01)
    first = gain_cache.lqi_gains_cached(model, 0.01)
    again = gain_cache.lqi_gains_cached(model, 0.01)
    assert len(list(tmp_path.glob('gains-*.npz'))) == 1
    for name in ('Ad', 'Bd', 'K', 'kalman_gain', 'closed_loop_eigenvalues'):
        np.testing.assert_array_equal(getattr(again, name), getattr(fresh, name))
    assert again.Ki == first.Ki == fresh.Ki and again.model is model
    # Any input change designs anew.
    gain_cache.lqi_gains_cached(model, 0.01, LqiWeights(angle=0.02))
    gain_cache.lqi_gains_cached(model, 0.005)
    gain_cache.lqi_gains_cached(model, 0.01, noise=NoiseModel(pressure_std=500.0))
    assert len(list(tmp_path.glob('gains-*.npz'))) == 4
    # A damaged entry is ignored and rewritten.
    for path in tmp_path.glob('gains-*.npz'):
        path.write_bytes(b'not a zip')
    broken = gain_cache.lqi_gains_cached(model, 0.01)
    np.testing.assert_array_equal(broken.K, fresh.K)
    weight = RobustnessWeight((0.05, 0.4, 0.16), (0.012, 1.1, 1.0))
    check = gain_cache.robust_check_cached(fresh, weight)
    cached = gain_cache.robust_check_cached(fresh, weight)
    assert cached.peak == check.peak and cached.summary() == check.summary()
    monkeypatch.setenv('SPA_GRIPPER_CACHE_DIR', 'off')
    assert gain_cache.cache_dir() is None
