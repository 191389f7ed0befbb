# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The declarative parameter specs: checks, defaults, descriptors, help and README tables."""

from dataclasses import fields
import math
from pathlib import Path

import pytest
from spa_gripper.core.control.finger_controller import (
    controller_config_from_values, CONTROLLER_PARAMETERS, ControllerConfig)
from spa_gripper.core.control.gains import LqiWeights
from spa_gripper.core.errors import ConfigError
from spa_gripper.core.grasp.coordinator import CoordinatorConfig
from spa_gripper.core.model.presets import PRESET_PARAMETERS, preset_values
from spa_gripper.core.parameters import (
    field_specs, FROM_PRESET, NodeParameters, ParameterSpec, values_for)
from spa_gripper.nodes.parameters import descriptor
from spa_gripper.tools import parameter_tables

REPO = Path(__file__).resolve().parents[1]


def test_a_spec_checks_type_range_and_choices():
    rate = ParameterSpec('control_rate', 'double', 100.0, 'Hz', 'Rate.', 10.0, 2000.0)
    assert rate.check(50) == 50.0 and isinstance(rate.check(50), float)
    for bad, words in ((5.0, 'outside [10, 2000] Hz'), (math.nan, 'finite'),
                       ('fast', 'number'), (True, 'number')):
        with pytest.raises(ConfigError, match=words.replace('[', r'\[')):
            rate.check(bad)
    count = ParameterSpec('stale_periods', 'int', 5, '', 'Periods.', 1, 100)
    with pytest.raises(ConfigError, match='integer'):
        count.check(2.0)
    finger = ParameterSpec('finger', 'string', 'left', choices=('left', 'right'))
    with pytest.raises(ConfigError, match='finger must be one of'):
        finger.check('middle')
    with pytest.raises(ValueError):  # a default outside its own range is a spec bug
        ParameterSpec('x', 'double', 3.0, low=0.0, high=1.0)


def test_field_specs_follow_the_dataclass_defaults_and_nest():
    specs = {s.name: s for s in field_specs(ControllerConfig)}
    for f in fields(LqiWeights):
        assert specs[f'weights.{f.name}'].default == getattr(LqiWeights(), f.name)
    assert specs['control_rate'].default == ControllerConfig.control_rate
    assert 'stroke_margin' not in specs  # not a parameter: no metadata
    values = {'weights.angle': 0.01, 'control_rate': 200.0, 'unrelated.key': 1}
    assert values_for(ControllerConfig, values) == {
        'control_rate': 200.0, 'weights': LqiWeights(angle=0.01)}


def test_configs_reject_what_their_specs_reject(designs, pump):
    design = designs['design1']
    with pytest.raises(ConfigError, match='control_rate'):
        ControllerConfig(design, pump, control_rate=5.0)
    with pytest.raises(ConfigError, match='weights.angle|angle'):
        controller_config_from_values(design, pump, {'weights.angle': -1.0})
    with pytest.raises(ConfigError, match='squeeze'):
        CoordinatorConfig(design, pump, squeeze=-0.1)


def test_the_coordinator_ceiling_may_not_exceed_the_controllers():
    # Before: the coordinator held at 0.9 x safe while a controller with a lower
    # pressure_ceiling_fraction silently rejected those holds.
    from spa_gripper.core.model.presets import load_design, load_pump
    design, pump = load_design('design1'), load_pump()
    with pytest.raises(ConfigError, match='pressure_ceiling_fraction'):
        CoordinatorConfig(design, pump, pressure_ceiling_fraction=0.85)
    config = CoordinatorConfig(design, pump, pressure_ceiling_fraction=0.85, ceiling_fraction=0.8)
    assert config.ceiling_pressure == pytest.approx(0.8 * design.safe_pressure)


def test_preset_parameters_default_from_the_preset():
    values = preset_values('design2')
    assert values['design.youngs_modulus'] == pytest.approx(0.26e6)
    assert values['design.true_natural_frequency'] == pytest.approx(1.141)
    assert values['pump.max_motor_speed'] == 100.0
    specs = {s.name: s for s in PRESET_PARAMETERS}
    assert all(s.read_only for s in PRESET_PARAMETERS)
    assert specs['design.length'].default is FROM_PRESET
    # Every preset value passes its spec.
    for key, value in values.items():
        if key in specs:
            specs[key].check(value)


def test_every_node_parameter_is_documented_and_bounded():
    for name, spec in parameter_tables.node_specs().items():
        assert spec.names, name
        for s in spec:
            assert s.description.strip().endswith('.'), f'{name}: {s.name}'
            if s.kind in ('double', 'int') and not s.choices:
                assert s.low is not None and s.high is not None, f'{name}: {s.name} unbounded'


def test_descriptors_carry_description_range_and_read_only():
    spec = {s.name: s for s in CONTROLLER_PARAMETERS}['control_rate']
    msg = descriptor(spec)
    assert msg.floating_point_range[0].from_value == 10.0
    assert msg.floating_point_range[0].to_value == 2000.0
    assert '[Hz]' in msg.description and not msg.read_only
    finger = descriptor(ParameterSpec('finger', 'string', 'left', choices=('left', 'right'),
                                      read_only=True))
    assert finger.read_only and 'left, right' in finger.additional_constraints


def test_node_specs_have_no_duplicates():
    with pytest.raises(ValueError, match='twice'):
        NodeParameters('x', (ParameterSpec('a', 'int', 1, low=0, high=2),) * 2)


def test_sensor_driver_takes_its_limits_from_the_pump_parameters():
    spec = parameter_tables.node_specs()['sensor_driver']
    assert 'pump.max_motor_speed' in spec and 'pump.atmospheric_pressure' in spec
    assert 'max_motor_speed' not in spec and 'atmospheric_pressure' not in spec


def test_the_parameter_tables_match_the_specs(capsys):
    code = parameter_tables.main(['--check', str(REPO / 'docs' / 'parameters.md')])
    assert code == 0, capsys.readouterr().out + capsys.readouterr().err


def _flatten(section: dict, prefix: str = '') -> dict:
    out = {}
    for key, value in section.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


@pytest.mark.parametrize('path', sorted((REPO / 'config').glob('*.yaml')), ids=lambda p: p.name)
def test_every_shipped_config_key_is_a_declared_parameter(path):
    # rclpy ignores an override nobody declares: a key no node declares is a setting
    # that silently does nothing (sensor_driver's own max_motor_speed once was).
    import yaml
    specs = parameter_tables.node_specs()
    for section, body in yaml.safe_load(path.read_text()).items():
        node = section.split('/')[-1]
        targets = [specs[node]] if node in specs else list(specs.values())
        for key, value in _flatten(body['ros__parameters']).items():
            owners = [s for s in targets if key in s]
            assert owners, f'{path.name}: {section} {key} is declared by no node'
            for spec in owners:
                spec[key].check(value)
