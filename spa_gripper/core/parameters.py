# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Declarative parameter specifications: one source for every node parameter.

Each parameter is described once, as plain data: its name, type, default, unit,
range, description and whether it may change at run time.  Most of them live as
field metadata on the core's frozen configuration dataclasses (``param(...)``) and
are collected by :func:`field_specs`; a node adds the few that belong to it alone.
From the same :class:`ParameterSpec` the nodes build their ``ParameterDescriptor``
(description, ranges, read_only), validate values on start and on set, print
``--help``, and the README's parameter tables are generated (a test compares them).
This is the idea of ros2_controllers' generate_parameter_library, without the
code generator.
"""

from __future__ import annotations

from dataclasses import dataclass, Field, fields, is_dataclass, MISSING
import enum
import functools
import math
from typing import Any, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple

from spa_gripper.core.errors import ConfigError


class ParameterKind(enum.StrEnum):
    """A parameter's type, named as ROS 2 names it."""

    DOUBLE = 'double'
    INT = 'int'
    STRING = 'string'
    BOOL = 'bool'
    DOUBLE_ARRAY = 'double_array'
    STRING_ARRAY = 'string_array'


KINDS = tuple(k.value for k in ParameterKind)
"""The kinds' names (what ``ParameterSpec.kind`` may be given as)."""

_PY_KINDS = {float: ParameterKind.DOUBLE, int: ParameterKind.INT, str: ParameterKind.STRING,
             bool: ParameterKind.BOOL}

FROM_PRESET = object()
"""Default marker: the value comes from the ``design_preset`` file (``design.*``, ``pump.*``)."""


@dataclass(frozen=True)
class ParameterSpec:
    """
    One parameter: what it is, what it may be, what it means.

    Attributes
    ----------
    name : str
        Parameter name (``weights.angle``: dots group).
    kind : str
        One of :data:`KINDS`.
    default : object
        Default value; None: declared without one (must be given or is optional);
        :data:`FROM_PRESET`: taken from the design preset.
    unit : str
        SI unit ('' when dimensionless).
    description : str
        One sentence for ``ros2 param describe``, ``--help`` and the README.
    low, high : float or None
        Inclusive range of a number (every element of an array).
    choices : tuple of str
        Allowed values of a string.
    read_only : bool
        Fixed at start (changing it needs a restart).
    optional : bool
        May stay unset (no default and none given).
    preset : str
        Where a :data:`FROM_PRESET` default comes from.
    hint : str
        Added to an out-of-range message (the units slip it usually is).

    """

    name: str
    kind: str
    default: Any
    unit: str = ''
    description: str = ''
    low: Optional[float] = None
    high: Optional[float] = None
    choices: Tuple[str, ...] = ()
    read_only: bool = False
    optional: bool = False
    preset: str = ''
    hint: str = ''

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f'{self.name}: kind must be one of {KINDS}, got {self.kind!r}')
        object.__setattr__(self, 'kind', ParameterKind(self.kind))
        if self.default is not None and self.default is not FROM_PRESET:
            self.check(self.default)

    @property
    def numeric(self) -> bool:
        """Whether the parameter is a number or an array of numbers."""
        return self.kind in (ParameterKind.DOUBLE, ParameterKind.INT, ParameterKind.DOUBLE_ARRAY)

    def check(self, value: Any) -> Any:
        """
        Return ``value`` converted to the parameter's type, or raise.

        Raises
        ------
        ConfigError
            For a value of the wrong type, a non-finite number, a number out of
            range or a string not among the choices; the message names the
            parameter, the value and what is allowed.

        """
        if value is None:
            if self.optional:
                return None
            raise ConfigError(f'{self.name}: a value is required ({self.describe_range()})')
        if self.kind is ParameterKind.DOUBLE:
            return self._number(value, float)
        if self.kind is ParameterKind.INT:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f'{self.name}: expected an integer, got {value!r}')
            return self._number(value, int)
        if self.kind is ParameterKind.BOOL:
            if not isinstance(value, bool):
                raise ConfigError(f'{self.name}: expected true or false, got {value!r}')
            return value
        if self.kind is ParameterKind.STRING:
            if not isinstance(value, str):
                raise ConfigError(f'{self.name}: expected a string, got {value!r}')
            if self.choices and value not in self.choices:
                raise ConfigError(f'{self.name} must be one of {list(self.choices)}, '
                                  f'got {value!r}')
            return value
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) and \
                not hasattr(value, 'tolist'):
            raise ConfigError(f'{self.name}: expected a list, got {value!r}')
        items = list(value.tolist() if hasattr(value, 'tolist') else value)
        if self.kind is ParameterKind.STRING_ARRAY:
            if not all(isinstance(v, str) for v in items):
                raise ConfigError(f'{self.name}: expected a list of strings, got {items!r}')
            bad = [v for v in items if self.choices and v not in self.choices]
            if bad:
                raise ConfigError(f'{self.name}: {bad} not among {list(self.choices)}')
            return items
        return [self._number(v, float) for v in items]

    def _number(self, value: Any, kind: type) -> Any:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'{self.name}: expected a number, got {value!r}')
        value = kind(value)
        if not math.isfinite(value):
            raise ConfigError(f'{self.name}: must be finite, got {value}')
        if (self.low is not None and value < self.low) or \
                (self.high is not None and value > self.high):
            hint = f' ({self.hint})' if self.hint else ''
            raise ConfigError(f'{self.name} = {value:g} {self.unit}'.rstrip() +
                              f' is outside {self.describe_range()}{hint}')
        return value

    def describe_range(self) -> str:
        """Return the allowed values in words: ``[10, 2000] Hz``, ``one of a, b``."""
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        if self.low is None and self.high is None:
            return 'any ' + self.kind.replace('_', ' ')
        low = '-inf' if self.low is None else f'{self.low:g}'
        high = 'inf' if self.high is None else f'{self.high:g}'
        return f'[{low}, {high}] {self.unit}'.rstrip()

    def default_text(self) -> str:
        """Return the default as the README and ``--help`` print it."""
        if self.default is FROM_PRESET:
            return f'from {self.preset or "the preset"}'
        if self.default is None:
            return 'required' if not self.optional else 'unset'
        if isinstance(self.default, bool):
            return str(self.default).lower()
        if isinstance(self.default, float):
            return f'{self.default:.6g}'
        if isinstance(self.default, str):
            return repr(self.default) if not self.default else self.default
        return str(list(self.default) if isinstance(self.default, tuple) else self.default)

    def help_line(self) -> str:
        """Return one ``--help`` line."""
        unit = f', {self.unit}' if self.unit else ''
        fixed = ', read-only' if self.read_only else ''
        return (f'{self.name} ({self.kind}{unit}, default {self.default_text()}{fixed}): '
                f'{self.description} Allowed: {self.describe_range()}.')


def param(description: str, unit: str = '', low: Optional[float] = None,
          high: Optional[float] = None, choices: Sequence[str] = (),
          read_only: bool = False, kind: Optional[str] = None, hint: str = '') -> Dict[str, Any]:
    """
    Return dataclass field metadata that makes the field a node parameter.

    Use as ``field(default=..., metadata=param('...', 'Hz', 10.0, 2000.0))``.
    """
    return {'parameter': {'description': description, 'unit': unit, 'low': low,
                          'high': high, 'choices': tuple(choices), 'read_only': read_only,
                          'kind': kind, 'hint': hint}}


def _kind_of(value: Any) -> ParameterKind:
    if value is None:
        return ParameterKind.DOUBLE
    if isinstance(value, (list, tuple)):
        return ParameterKind.STRING_ARRAY if value and isinstance(value[0], str) else \
            ParameterKind.DOUBLE_ARRAY
    return _PY_KINDS[type(value)]


def _field_default(f: Field) -> Any:
    """Return a dataclass field's default (its factory's product), None when it has none."""
    if f.default is not MISSING:
        return f.default
    return f.default_factory() if f.default_factory is not MISSING else None


@functools.lru_cache(maxsize=None)
def _field_specs(cls: type, prefix: str, from_preset: str,
                 exclude: Tuple[str, ...]) -> Tuple[ParameterSpec, ...]:
    out: List[ParameterSpec] = []
    for f in fields(cls):
        if f.name in exclude:
            continue
        has_default = f.default is not MISSING or f.default_factory is not MISSING
        default = _field_default(f)
        meta = f.metadata.get('parameter')
        if meta is None:
            if default is not None and is_dataclass(default):
                out += _field_specs(type(default), f'{prefix}{f.name}.', from_preset, ())
            continue
        kind = meta['kind'] or _kind_of(default)
        out.append(ParameterSpec(
            name=prefix + f.name, kind=kind,
            default=FROM_PRESET if from_preset else default, unit=meta['unit'],
            description=meta['description'], low=meta['low'], high=meta['high'],
            choices=meta['choices'], read_only=meta['read_only'] or bool(from_preset),
            optional=has_default and default is None, preset=from_preset, hint=meta['hint']))
    return tuple(out)


def field_specs(cls: type, prefix: str = '', from_preset: str = '',
                exclude: Iterable[str] = ()) -> List[ParameterSpec]:
    """
    Collect the :class:`ParameterSpec` of every ``param``-marked field of dataclass ``cls``.

    A field whose default is itself a dataclass with parameters (``weights``) is
    expanded with a dotted prefix (``weights.angle``).

    Parameters
    ----------
    cls : type
        A dataclass.
    prefix : str
        Prepended to every name (``design.``).
    from_preset : str
        Where the defaults come from when they are not the field's (a preset file,
        named in the help and the README): they are then :data:`FROM_PRESET` and
        the parameters are read-only.
    exclude : iterable of str
        Field names to leave out.

    """
    return list(_field_specs(cls, prefix, from_preset, tuple(exclude)))


def check_fields(instance: Any) -> None:
    """
    Check every ``param``-marked field of a dataclass instance against its spec.

    Raises
    ------
    ConfigError
        For the first value of the wrong type or out of range.

    """
    for spec in _field_specs(type(instance), '', '', ()):
        if '.' not in spec.name:  # a nested dataclass checks its own fields
            spec.check(getattr(instance, spec.name))


@dataclass(frozen=True)
class NodeParameters:
    """
    The ordered parameter specification of one node.

    Attributes
    ----------
    node : str
        Node (and executable) name.
    specs : tuple of ParameterSpec
        Its parameters, in declaration order.

    """

    node: str
    specs: Tuple[ParameterSpec, ...]

    def __post_init__(self) -> None:
        names = [s.name for s in self.specs]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f'{self.node}: parameters declared twice: {duplicates}')

    def __iter__(self) -> Iterator[ParameterSpec]:
        return iter(self.specs)

    def __getitem__(self, name: str) -> ParameterSpec:
        for s in self.specs:
            if s.name == name:
                return s
        raise KeyError(name)

    def __contains__(self, name: object) -> bool:
        return any(s.name == name for s in self.specs)

    @property
    def names(self) -> Tuple[str, ...]:
        """Parameter names, in order."""
        return tuple(s.name for s in self.specs)

    def help_lines(self) -> List[str]:
        """Return the ``--help`` lines, one per parameter."""
        return [s.help_line() for s in self.specs]

    def markdown_table(self) -> str:
        """Return the README table of this node's parameters."""
        rows = ['| parameter | type | default | unit | range | description |',
                '|---|---|---|---|---|---|']
        for s in self.specs:
            allowed = s.describe_range()
            if s.unit and allowed.endswith(' ' + s.unit):
                allowed = allowed[:-len(s.unit) - 1]
            flag = ' Read-only.' if s.read_only else ''
            cells = (f'`{s.name}`', s.kind, s.default_text(), s.unit, allowed,
                     s.description + flag)
            rows.append('| ' + ' | '.join(c.replace('|', '\\|') for c in cells) + ' |')
        return '\n'.join(rows)


def values_for(cls: type, values: Mapping[str, Any], prefix: str = '') -> Dict[str, Any]:
    """
    Pick ``cls``'s parameter fields out of flat ``values`` (nested dataclasses rebuilt).

    Returns
    -------
    dict
        Keyword arguments for ``cls(...)`` from the keys present (others keep
        the dataclass defaults).

    """
    out: Dict[str, Any] = {}
    for f in fields(cls):
        default = _field_default(f)
        if 'parameter' in f.metadata:
            if prefix + f.name in values:
                out[f.name] = values[prefix + f.name]
        elif default is not None and is_dataclass(default):
            sub = values_for(type(default), values, f'{prefix}{f.name}.')
            if sub:
                out[f.name] = type(default)(**sub)
    return out
