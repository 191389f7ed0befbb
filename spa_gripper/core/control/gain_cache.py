# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
A disk cache of the controller's gain design and robust check, keyed on every input.

Designing the LQI and Kalman gains needs python-control (about a second and a half to
import, most of a controller's start-up) and the robust check a 3000-point frequency
sweep; both are pure functions of their inputs.  The key hashes every input (the model's
and weights' exact values, the period, the noise model, the margin, W_T), the source of the
modules that compute them and the versions of python-control and numpy, so any change
designs anew.  Entries are ``.npz`` files written atomically; a file that cannot be read
is ignored and replaced.  ``SPA_GRIPPER_CACHE_DIR`` chooses the folder (``off``: no cache);
the default is ``$XDG_CACHE_HOME/spa_gripper`` (``~/.cache/spa_gripper``).
"""

from __future__ import annotations

import functools
import hashlib
from importlib import metadata
import os
from pathlib import Path
import tempfile
from typing import Optional

import numpy as np
from spa_gripper.core.control import gains as gains_module
from spa_gripper.core.control import robustness as robustness_module
from spa_gripper.core.control.gains import (
    lqi_gains, LqiGains, LqiWeights, NoiseModel)
from spa_gripper.core.control.robustness import robust_check, RobustCheck, RobustnessWeight
from spa_gripper.core.model.system import FullSystemModel

CACHE_VERSION = 1
"""Bumped when the layout of an entry changes."""


def cache_dir() -> Optional[Path]:
    """Return the cache folder, or None when caching is off."""
    chosen = os.environ.get('SPA_GRIPPER_CACHE_DIR')
    if chosen is not None:
        return None if chosen.strip().lower() in ('', 'off', '0', 'none') else Path(chosen)
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(base) / 'spa_gripper'


@functools.lru_cache(maxsize=None)
def _code_fingerprint() -> str:
    parts = [Path(m.__file__).read_bytes() for m in (gains_module, robustness_module)]
    versions = []
    for package in ('control', 'numpy', 'scipy'):
        try:
            versions.append(metadata.version(package))
        except metadata.PackageNotFoundError:
            versions.append('?')
    digest = hashlib.sha256()
    for part in parts:
        digest.update(part)
    digest.update(repr(versions).encode())
    return digest.hexdigest()


def _key(kind: str, *inputs: object) -> str:
    text = repr((CACHE_VERSION, kind, _code_fingerprint(), *inputs))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _load(path: Path) -> Optional[dict]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, KeyError, EOFError):
        return None


def _save(path: Path, arrays: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix='.npz.tmp')
        with os.fdopen(fd, 'wb') as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home: the design is just not cached


def lqi_gains_cached(model: FullSystemModel, dt: float,
                     weights: LqiWeights = LqiWeights(),
                     noise: NoiseModel = NoiseModel(),
                     min_margin: float = 1.0e-3) -> LqiGains:
    """
    :func:`~spa_gripper.core.control.gains.lqi_gains`, from the cache when it can.

    The same arguments, raises and result; a cached design is checked against
    ``min_margin`` again on load.
    """
    folder = cache_dir()
    if folder is None:
        return lqi_gains(model, dt, weights, noise, min_margin)
    path = folder / f'gains-{_key("gains", model, dt, weights, noise, min_margin)}.npz'
    entry = _load(path)
    if entry is not None:
        cached = LqiGains(float(entry['dt']), entry['Ad'], entry['Bd'], entry['K'],
                          float(entry['Ki']), entry['kalman_gain'],
                          entry['closed_loop_eigenvalues'],
                          entry['estimator_eigenvalues'], model)
        if cached.stability_margin >= min_margin:
            return cached
    result = lqi_gains(model, dt, weights, noise, min_margin)
    _save(path, {'dt': result.dt, 'Ad': result.Ad, 'Bd': result.Bd, 'K': result.K,
                 'Ki': result.Ki, 'kalman_gain': result.kalman_gain,
                 'closed_loop_eigenvalues': result.closed_loop_eigenvalues,
                 'estimator_eigenvalues': result.estimator_eigenvalues})
    return result


def robust_check_cached(gains: LqiGains, weight: RobustnessWeight) -> RobustCheck:
    """:func:`~spa_gripper.core.control.robustness.robust_check`, from the cache when it can."""
    folder = cache_dir()
    if folder is None:
        return robust_check(gains, weight)
    arrays = tuple(np.asarray(a, dtype=complex).tobytes().hex() for a in (
        gains.Ad, gains.Bd, gains.K, gains.kalman_gain))
    key = _key('robust', gains.dt, gains.Ki, arrays, tuple(weight.numerator),
               tuple(weight.denominator))
    path = folder / f'robust-{key}.npz'
    entry = _load(path)
    if entry is not None:
        return RobustCheck(float(entry['peak']), float(entry['peak_frequency']),
                           float(entry['margin']), float(entry['complementary_peak']),
                           float(entry['closed_loop_radius']), entry['omega'],
                           entry['weighted'], entry['complementary'])
    result = robust_check(gains, weight)
    _save(path, {name: getattr(result, name) for name in (
        'peak', 'peak_frequency', 'margin', 'complementary_peak', 'closed_loop_radius', 'omega',
        'weighted', 'complementary')})
    return result
