# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Load and validate the YAML presets in ``config/``.

The presets are standard ``ros__parameters`` files (``/**: ros__parameters:``)
so that nodes can take them with ``--params-file``; this loader reads the same
files without ROS and turns them into the frozen core dataclasses.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Dict, Mapping, Union

from spa_gripper.core.errors import ConfigError, ModelParameterError
from spa_gripper.core.model.finger import ActuatorDesign
from spa_gripper.core.model.pump import SyringePump
import yaml


PACKAGE = 'spa_gripper'


DESIGN_NAMES = ('design1', 'design2', 'design3', 'design4')
"""The Table II presets shipped in ``config/``."""


_DESIGN_KEYS = {
    'name': str, 'youngs_modulus': float, 'weight': float, 'length': float,
    'second_moment_of_area': float, 'estimated_natural_frequency': float,
    'true_natural_frequency': float, 'true_natural_frequency_spread': float,
    'damping_ratio': float, 'damping_ratio_spread': float, 'static_gain': float,
    'safe_pressure': float, 'chamber_volume': float, 'max_angle': float,
}


_DESIGN_OPTIONAL = {'estimated_natural_frequency', 'true_natural_frequency',
                    'true_natural_frequency_spread'}


_PUMP_KEYS = {
    'screw_lead': float, 'bore_diameter': float, 'stroke': float,
    'max_motor_speed': float, 'tube_volume': float, 'atmospheric_pressure': float,
}


# A preset's printed "Estimated" wn must agree with eq. (6) on its own numbers.
ESTIMATE_TOLERANCE = 0.005  # rad/s


def config_dir() -> Path:
    """
    Directory holding the presets: the installed share dir, else the source tree.

    ``SPA_GRIPPER_CONFIG_DIR`` overrides both.
    """
    override = os.environ.get('SPA_GRIPPER_CONFIG_DIR')
    if override:
        return Path(override)
    source = Path(__file__).resolve().parents[2] / 'config'
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(PACKAGE)) / 'config'
        if share.is_dir():
            return share
    except Exception:  # noqa: B902 - the ament index is optional outside ROS
        pass
    return source


def _resolve(name_or_path: Union[str, Path]) -> Path:
    path = Path(name_or_path)
    if path.suffix in ('.yaml', '.yml') or path.is_file():
        return path
    return config_dir() / f'{name_or_path}.yaml'


def read_parameters(path: Union[str, Path]) -> Dict[str, Any]:
    """
    Read a ``ros__parameters`` YAML file and merge every node section.

    Parameters
    ----------
    path : str or pathlib.Path
        The YAML file.

    Returns
    -------
    dict
        The nested parameter dictionary.

    Raises
    ------
    ConfigError
        If the file is missing, is not YAML, or has no ``ros__parameters``.

    """
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f'config file not found: {path}') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{path}: not valid YAML: {err}') from None
    if not isinstance(document, dict) or not document:
        raise ConfigError(f'{path}: expected a mapping of node names to ros__parameters')
    merged: Dict[str, Any] = {}
    for node, section in document.items():
        if not isinstance(section, dict) or 'ros__parameters' not in section:
            raise ConfigError(f'{path}: section {node!r} has no ros__parameters')
        params = section['ros__parameters']
        if not isinstance(params, dict):
            raise ConfigError(f'{path}: {node}.ros__parameters must be a mapping')
        merged.update(params)
    return merged


def _typed(section: Mapping[str, Any], schema: Mapping[str, type], where: str,
           optional: frozenset = frozenset()) -> Dict[str, Any]:
    unknown = sorted(set(section) - set(schema))
    if unknown:
        raise ConfigError(f'{where}: unknown keys {unknown}; expected {sorted(schema)}')
    missing = sorted(set(schema) - set(section) - set(optional))
    if missing:
        raise ConfigError(f'{where}: missing keys {missing}')
    out: Dict[str, Any] = {}
    for key, value in section.items():
        kind = schema[key]
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f'{where}.{key}: expected a number, got {value!r}')
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(f'{where}.{key}: must be finite, got {value}')
        elif not isinstance(value, kind):
            raise ConfigError(f'{where}.{key}: expected {kind.__name__}, got {value!r}')
        out[key] = value
    return out


def design_from_parameters(section: Mapping[str, Any], where: str = 'design') -> ActuatorDesign:
    """
    Build an ActuatorDesign from a ``design`` parameter mapping.

    Raises
    ------
    ConfigError
        On unknown, missing or mistyped keys, or on a physically invalid value
        (the underlying ModelParameterError is chained).

    """
    values = _typed(section, _DESIGN_KEYS, where, frozenset(_DESIGN_OPTIONAL))
    printed = values.pop('estimated_natural_frequency', None)
    try:
        design = ActuatorDesign(**values)
    except ModelParameterError as err:
        raise ConfigError(f'{where}: {err}') from err
    if printed is not None:
        derived = design.estimated_natural_frequency
        if abs(derived - printed) > ESTIMATE_TOLERANCE:
            raise ConfigError(
                f'{where}: eq. (6) gives wn = {derived:.4f} rad/s from E, I, M, L but the '
                f'preset states estimated_natural_frequency = {printed}; check the units')
    return design


def pump_from_parameters(section: Mapping[str, Any], where: str = 'pump') -> SyringePump:
    """
    Build a SyringePump from a ``pump`` parameter mapping.

    Raises
    ------
    ConfigError
        On unknown, missing or mistyped keys or physically invalid values.

    """
    values = _typed(section, _PUMP_KEYS, where)
    try:
        return SyringePump(**values)
    except ModelParameterError as err:
        raise ConfigError(f'{where}: {err}') from err


def load_design(name_or_path: Union[str, Path]) -> ActuatorDesign:
    """
    Load an actuator design preset by name (``design1``) or path.

    Raises
    ------
    ConfigError
        If the file is missing or invalid.

    """
    path = _resolve(name_or_path)
    params = read_parameters(path)
    if 'design' not in params or not isinstance(params['design'], dict):
        raise ConfigError(f'{path}: no "design" parameter group')
    return design_from_parameters(params['design'], f'{path.name}: design')


def load_robustness(name_or_path: Union[str, Path]) -> Dict[str, Any]:
    """
    Return the ``robustness`` parameter group of a preset or params file ({} if none).

    Raises
    ------
    ConfigError
        If the file is missing or invalid, or the group is not a mapping.

    """
    path = _resolve(name_or_path)
    group = read_parameters(path).get('robustness', {})
    if not isinstance(group, dict):
        raise ConfigError(f'{path}: "robustness" must be a parameter group')
    return group


def load_pump(name_or_path: Union[str, Path] = 'pump') -> SyringePump:
    """
    Load the syringe pump preset (``config/pump.yaml`` by default).

    Raises
    ------
    ConfigError
        If the file is missing or invalid.

    """
    path = _resolve(name_or_path)
    params = read_parameters(path)
    if 'pump' not in params or not isinstance(params['pump'], dict):
        raise ConfigError(f'{path}: no "pump" parameter group')
    return pump_from_parameters(params['pump'], f'{path.name}: pump')
