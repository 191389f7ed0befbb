# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The YAML presets and their validating loader."""

from pathlib import Path

import pytest
from spa_gripper.core.errors import ConfigError
from spa_gripper.core.model.presets import (
    config_dir, DESIGN_NAMES, load_design, load_pump, read_parameters)
import yaml


def test_every_design_preset_loads(designs):
    assert sorted(designs) == sorted(DESIGN_NAMES)
    for name, d in designs.items():
        assert d.name == name
        assert d.true_natural_frequency is not None
        assert d.damping_ratio == pytest.approx(0.6)
        assert d.damping_ratio_spread == pytest.approx(0.1)
        # The largest angle must be reachable below the safe pressure and the 0-80 psi range.
        assert d.max_angle_pressure < d.safe_pressure < 80 * 6894.757


def test_pump_preset_reaches_every_safe_pressure(designs, pump):
    for d in designs.values():
        assert pump.max_pressure_by_stroke(d.chamber_volume) > d.safe_pressure


def test_presets_are_ros_parameter_files(repo):
    for path in sorted((repo / 'config').glob('*.yaml')):
        doc = yaml.safe_load(path.read_text())
        for node, section in doc.items():
            assert node == '/**' or node.startswith(('/spa_gripper/', '/**/')), (path, node)
            assert 'ros__parameters' in section, path


def _comment_above(text: str, key: str) -> str:
    """The comment lines directly above ``key:`` in a YAML text."""
    lines = text.splitlines()
    index = next(i for i, line in enumerate(lines) if line.strip().startswith(key + ':'))
    comment = []
    for line in reversed(lines[:index]):
        if not line.strip().startswith('#'):
            break
        comment.append(line)
    return '\n'.join(comment)


def test_values_the_paper_lacks_are_marked_as_assumptions(repo):
    for name in DESIGN_NAMES:
        text = (repo / 'config' / f'{name}.yaml').read_text()
        for key in ('static_gain', 'safe_pressure', 'chamber_volume', 'max_angle'):
            assert 'ASSUMPTION' in _comment_above(text, key), (name, key)
        assert 'DERIVED' in _comment_above(text, 'second_moment_of_area')
    pump_text = (repo / 'config' / 'pump.yaml').read_text()
    assert pump_text.count('ASSUMPTION') >= 5


def _write(tmp_path: Path, design: dict) -> Path:
    path = tmp_path / 'd.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'design': design}}}))
    return path


def _good() -> dict:
    return read_parameters(config_dir() / 'design1.yaml')['design']


def test_loader_round_trip(tmp_path):
    assert load_design(_write(tmp_path, _good())) == load_design('design1')


@pytest.mark.parametrize('mutate,match', [
    (lambda d: d.pop('length'), 'missing'),
    (lambda d: d.update(lenght=0.1), 'unknown'),
    (lambda d: d.update(length='long'), 'length'),
    (lambda d: d.update(length=True), 'length'),
    (lambda d: d.update(youngs_modulus=0.34), 'youngs_modulus'),
    (lambda d: d.update(damping_ratio=-0.6), 'damping_ratio'),
    (lambda d: d.update(estimated_natural_frequency=2.5), 'eq. \\(6\\)'),
    (lambda d: d.update(length=float('nan')), 'finite'),
])
def test_loader_rejects_bad_presets(tmp_path, mutate, match):
    design = _good()
    mutate(design)
    with pytest.raises(ConfigError, match=match):
        load_design(_write(tmp_path, design))


def test_loader_rejects_broken_files(tmp_path):
    with pytest.raises(ConfigError, match='not found'):
        load_design(tmp_path / 'nope.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('design: [unclosed')
    with pytest.raises(ConfigError, match='YAML'):
        load_design(bad)
    flat = tmp_path / 'flat.yaml'
    flat.write_text('design:\n  name: x\n')
    with pytest.raises(ConfigError, match='ros__parameters'):
        load_design(flat)
    with pytest.raises(ConfigError, match='pump'):
        load_pump(config_dir() / 'design1.yaml')
