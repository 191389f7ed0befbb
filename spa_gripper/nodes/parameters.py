# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Parameter specs as ROS 2 parameters: declarations, descriptors, validation on set.

The specs are plain data (:mod:`spa_gripper.core.parameters`); this is the only
place that turns them into ``declare_parameter`` calls with a ``ParameterDescriptor``
(description, unit and allowed values for ``ros2 param describe``, numeric ranges
that rclpy itself enforces, read_only) and into an on-set callback that validates
a change against the spec and the node's own rebuild before accepting it.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, Iterable, Mapping, Optional, Tuple

from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter
from spa_gripper.core.errors import SpaGripperError
from spa_gripper.core.model.finger import ActuatorDesign
from spa_gripper.core.model.presets import design_and_pump, preset_values, pump_values
from spa_gripper.core.model.pump import SyringePump
from spa_gripper.core.parameters import FROM_PRESET, NodeParameters, ParameterKind, ParameterSpec

_TYPES = {
    ParameterKind.DOUBLE: (ParameterType.PARAMETER_DOUBLE, Parameter.Type.DOUBLE),
    ParameterKind.INT: (ParameterType.PARAMETER_INTEGER, Parameter.Type.INTEGER),
    ParameterKind.STRING: (ParameterType.PARAMETER_STRING, Parameter.Type.STRING),
    ParameterKind.BOOL: (ParameterType.PARAMETER_BOOL, Parameter.Type.BOOL),
    ParameterKind.DOUBLE_ARRAY: (ParameterType.PARAMETER_DOUBLE_ARRAY,
                                 Parameter.Type.DOUBLE_ARRAY),
    ParameterKind.STRING_ARRAY: (ParameterType.PARAMETER_STRING_ARRAY,
                                 Parameter.Type.STRING_ARRAY),
}


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Return the ``ParameterDescriptor`` of ``spec`` (ranges only for scalar numbers)."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    msg = ParameterDescriptor(
        name=spec.name, type=_TYPES[spec.kind][0], description=spec.description + unit,
        additional_constraints=f'allowed: {spec.describe_range()}', read_only=spec.read_only)
    if spec.kind is ParameterKind.DOUBLE and (spec.low is not None or spec.high is not None):
        msg.floating_point_range = [FloatingPointRange(
            from_value=float('-inf') if spec.low is None else float(spec.low),
            to_value=float('inf') if spec.high is None else float(spec.high), step=0.0)]
    elif spec.kind is ParameterKind.INT and spec.low is not None and spec.high is not None:
        msg.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                          step=1)]
    return msg


def declare(node: Node, specs: Iterable[ParameterSpec],
            defaults: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """
    Declare every spec on ``node`` and return the validated values.

    ``defaults`` replaces spec defaults (the preset's ``design.*`` values).

    Raises
    ------
    spa_gripper.core.errors.ConfigError
        For a value that fails its spec (the message names the parameter, the
        value and what is allowed).

    """
    defaults = defaults or {}
    values: Dict[str, Any] = {}
    for spec in specs:
        default = defaults.get(spec.name, spec.default)
        if default is FROM_PRESET:
            default = None
        if isinstance(default, tuple):
            default = list(default)
        full = descriptor(spec)
        # Declared first without ranges and writable, checked by the spec (whose message
        # says what is allowed, with the units hint), then given the full descriptor:
        # rclpy's own range check would refuse an override with a bare "out of range".
        plain = descriptor(spec)
        plain.floating_point_range, plain.integer_range, plain.read_only = [], [], False
        if default is None:
            value = node.declare_parameter(spec.name, _TYPES[spec.kind][1], plain).value
        else:
            value = node.declare_parameter(spec.name, default, plain).value
        values[spec.name] = spec.check(value)
        node.set_descriptor(spec.name, full)
    return values


def declare_node(node: Node, specs: Iterable[ParameterSpec]) -> Dict[str, Any]:
    """
    Declare a node's specs in order; presets give the ``design.*``/``pump.*`` defaults.

    ``design_preset`` (when declared) names the preset whose values are the
    defaults of the ``design.*``, ``pump.*`` and ``robustness.*`` that follow it;
    without it ``pump.*`` defaults to ``config/pump.yaml``.

    Returns
    -------
    dict
        Every parameter's validated value, by name.

    """
    values: Dict[str, Any] = {}
    preset_defaults: Optional[Dict[str, Any]] = None
    for s in specs:
        if s.name == 'design_preset':
            values.update(declare(node, [s]))
            preset_defaults = preset_values(values['design_preset'])
            continue
        if preset_defaults is None and s.name.startswith('pump.'):
            preset_defaults = pump_values()
        values.update(declare(node, [s], preset_defaults))
    return values


def design_and_pump_of(values: Mapping[str, Any]) -> Tuple[ActuatorDesign, SyringePump]:
    """Build the design and pump from a node's declared values."""
    return design_and_pump({k: v for k, v in values.items()
                            if k.startswith(('design.', 'pump.'))})


def on_set_validator(node: Node, spec: NodeParameters, values: Dict[str, Any],
                     apply: Callable[[Dict[str, Any], Tuple[str, ...]], None]
                     ) -> Callable[[list], SetParametersResult]:
    """
    Return an on-set-parameters callback that validates, then applies, a change.

    Each changed value is checked against its spec; then ``apply(candidate, names)``
    runs with every value after the change and may raise ``ValueError`` or a
    :class:`SpaGripperError` to refuse it.  On success ``values`` is updated in place.
    """
    def callback(params: list) -> SetParametersResult:
        candidate = dict(values)
        try:
            for p in params:
                if p.name not in spec:
                    continue
                if spec[p.name].read_only:
                    raise SpaGripperError(f'{p.name} is fixed at start; restart the node')
                candidate[p.name] = spec[p.name].check(p.value)
            apply(candidate, tuple(p.name for p in params))
        except (ValueError, SpaGripperError) as err:
            node.get_logger().warning(f'parameter change rejected: {err}')
            return SetParametersResult(successful=False, reason=str(err))
        values.update(candidate)
        node.get_logger().info('parameters updated: ' + ', '.join(p.name for p in params))
        return SetParametersResult(successful=True)
    return callback
