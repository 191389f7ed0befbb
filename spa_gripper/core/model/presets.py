# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Load and validate the YAML presets in ``config/``.

The presets are standard ``ros__parameters`` files (``/**: ros__parameters:``)
so that nodes can take them with ``--params-file``; this loader reads the same
files without ROS and turns them into the frozen core dataclasses.
"""

from __future__ import annotations

from dataclasses import fields
import math
import os
from pathlib import Path
from typing import Any, Dict, Mapping, Tuple, Union

from spa_gripper.core.errors import ConfigError, ModelParameterError
from spa_gripper.core.model.finger import ActuatorDesign
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.parameters import field_specs, FROM_PRESET, ParameterKind, ParameterSpec
import yaml


PACKAGE = 'spa_gripper'


DESIGN_NAMES = ('design1', 'design2', 'design3', 'design4')
"""The Table II presets shipped in ``config/``."""


DESIGN_PRESET = ParameterSpec(
    'design_preset', 'string', 'design1', description='Design preset (design1-design4, or a '
    'YAML path) that gives the design.* defaults; a params file overrides any design.* value.',
    read_only=True)
DESIGN_PARAMETERS = tuple(field_specs(ActuatorDesign, 'design.', 'design_preset')) + (
    ParameterSpec('design.estimated_natural_frequency', 'double', FROM_PRESET, 'rad/s',
                  'The natural frequency the preset states for eq. (6); checked against '
                  'E, I, M, L (a units slip shows here).', 1.0e-3, 1.0e3, read_only=True,
                  optional=True, preset='design_preset'),)
PUMP_PARAMETERS = tuple(field_specs(SyringePump, 'pump.', 'config/pump.yaml'))
PREFIX_PARAMETER = ParameterSpec(
    'prefix', 'string', '', description='Prefix of the joint and frame names '
    '(<prefix>left_finger_joint, as the robot description names them): two grippers on one '
    'robot differ by it; letters, digits and _ only.', read_only=True)


def check_prefix(prefix: str) -> str:
    """
    Return ``prefix`` if it can start a joint or frame name (letters, digits, _), else raise.

    Raises
    ------
    ConfigError
        For any other character, or a leading digit.

    """
    if prefix and not (prefix[0].isalpha() or prefix[0] == '_') or \
            not all(c.isascii() and (c.isalnum() or c == '_') for c in prefix):
        raise ConfigError(f'prefix {prefix!r}: letters, digits and _ only, not starting with '
                          'a digit (e.g. left_)')
    return prefix


PRESET_PARAMETERS = (DESIGN_PRESET,) + DESIGN_PARAMETERS + PUMP_PARAMETERS + (PREFIX_PARAMETER,)
"""Every node's design, pump and naming parameters: ``design_preset``, ``design.*``,
``pump.*`` and ``prefix``."""

_TYPES = {ParameterKind.DOUBLE: float, ParameterKind.STRING: str}
_DESIGN_KEYS = {s.name.split('.', 1)[1]: _TYPES[s.kind] for s in DESIGN_PARAMETERS}
_DESIGN_OPTIONAL = {s.name.split('.', 1)[1] for s in DESIGN_PARAMETERS if s.optional} | {
    'true_natural_frequency_spread'}
_PUMP_KEYS = {s.name.split('.', 1)[1]: _TYPES[s.kind] for s in PUMP_PARAMETERS}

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
    source = Path(__file__).resolve().parents[3] / 'config'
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


def _group(name_or_path: Union[str, Path], name: str) -> Tuple[Path, Dict[str, Any]]:
    """Return the file and its parameter group ``name``; ConfigError when there is none."""
    path = _resolve(name_or_path)
    params = read_parameters(path)
    if name not in params or not isinstance(params[name], dict):
        raise ConfigError(f'{path}: no "{name}" parameter group')
    return path, params[name]


def load_design(name_or_path: Union[str, Path]) -> ActuatorDesign:
    """
    Load an actuator design preset by name (``design1``) or path.

    Raises
    ------
    ConfigError
        If the file is missing or invalid.

    """
    path, group = _group(name_or_path, 'design')
    return design_from_parameters(group, f'{path.name}: design')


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
    path, group = _group(name_or_path, 'pump')
    return pump_from_parameters(group, f'{path.name}: pump')


def preset_values(design_preset: str) -> Dict[str, Any]:
    """
    Return the flat ``design.*`` and ``pump.*`` values of a preset (the declaration defaults).

    ``design.true_natural_frequency`` is left out when the preset has none;
    ``design.estimated_natural_frequency`` is eq. (6) on the preset's numbers;
    the preset's ``robustness`` group comes as ``robustness.*``.

    Raises
    ------
    ConfigError
        If the preset is missing or invalid.

    """
    design = load_design(design_preset)
    values: Dict[str, Any] = {f'design.{f.name}': getattr(design, f.name)
                              for f in fields(design)}
    values['design.estimated_natural_frequency'] = design.estimated_natural_frequency
    if values['design.true_natural_frequency'] is None:
        del values['design.true_natural_frequency']
    values.update(pump_values())
    for key, value in load_robustness(design_preset).items():
        values[f'robustness.{key}'] = list(value) if isinstance(value, (list, tuple)) else value
    return values


def pump_values() -> Dict[str, Any]:
    """Return the flat ``pump.*`` values of ``config/pump.yaml`` (the declaration defaults)."""
    pump = load_pump()
    return {f'pump.{f.name}': getattr(pump, f.name) for f in fields(pump)}


def design_and_pump(values: Mapping[str, Any]) -> Tuple[ActuatorDesign, SyringePump]:
    """
    Build the design and the pump from flat ``design.*`` / ``pump.*`` values.

    Raises
    ------
    ConfigError
        On unknown, missing, mistyped or physically invalid values.

    """
    design = design_from_parameters(
        {k.split('.', 1)[1]: v for k, v in values.items()
         if k.startswith('design.') and v is not None}, 'design parameters')
    pump = pump_from_parameters(
        {k.split('.', 1)[1]: v for k, v in values.items() if k.startswith('pump.')},
        'pump parameters')
    return design, pump
