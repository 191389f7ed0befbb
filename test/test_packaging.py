# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The package builds with colcon into the layout ``ros2 run`` expects."""

import ast
import os
from pathlib import Path
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

import pytest

REPO = Path(__file__).resolve().parents[1]


def console_scripts() -> list:
    """The executable names declared in setup.py's entry_points."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return [ast.literal_eval(v).split('=')[0].strip() for v in value.elts]
    raise AssertionError('no console_scripts in setup.py')


@pytest.fixture(scope='module')
def install(tmp_path_factory) -> Path:
    if shutil.which('colcon') is None:
        pytest.fail('colcon is not on PATH; run scripts/setup.sh and source env.sh')
    base = tmp_path_factory.mktemp('colcon')
    env = {k: v for k, v in os.environ.items()
           if k not in ('AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH')}
    subprocess.run(
        ['colcon', '--log-base', str(base / 'log'), 'build', '--base-paths', str(REPO),
         '--build-base', str(base / 'build'), '--install-base', str(base / 'install'),
         '--packages-select', 'spa_gripper', '--event-handlers', 'console_direct-'],
        check=True, cwd=base, env=env, capture_output=True, timeout=300)
    return base / 'install'


def test_package_xml_is_format_3_ament_python():
    root = ElementTree.parse(REPO / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'spa_gripper'
    email = root.find('maintainer').get('email')
    assert '@' in email and '.' in email.split('@')[1]
    assert root.find('export').findtext('build_type') == 'ament_python'
    depends = {e.text for e in root.findall('exec_depend')}
    for dep in ('rclpy', 'std_msgs', 'sensor_msgs', 'std_srvs', 'diagnostic_msgs',
                'trajectory_msgs', 'python3-numpy', 'python3-scipy', 'python3-serial'):
        assert dep in depends, dep
    tests = {e.text for e in root.findall('test_depend')}
    assert {'ament_flake8', 'ament_pep257', 'python3-pytest'} <= tests


def test_colcon_finds_an_ament_python_package_and_not_the_venv():
    out = subprocess.run(['colcon', 'list', '--base-paths', str(REPO)], cwd=REPO,
                         check=True, capture_output=True, text=True).stdout.split('\n')
    rows = [line.split() for line in out if line.strip()]
    assert [r[0] for r in rows] == ['spa_gripper'], rows
    assert rows[0][2] == '(ros.ament_python)'


def test_install_layout(install):
    prefix = install / 'spa_gripper'
    assert (prefix / 'share/ament_index/resource_index/packages/spa_gripper').is_file()
    assert (prefix / 'share/spa_gripper/package.xml').is_file()
    shipped = sorted(p.name for p in (prefix / 'share/spa_gripper/config').glob('*.yaml'))
    assert shipped == sorted(p.name for p in (REPO / 'config').glob('*.yaml'))
    for name in console_scripts():
        exe = prefix / 'lib' / 'spa_gripper' / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe


@pytest.mark.parametrize('name', console_scripts())
def test_each_executable_starts(install, name):
    exe = install / 'spa_gripper' / 'lib' / 'spa_gripper' / name
    result = subprocess.run([sys.executable, str(exe), '--help'], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert 'usage' in result.stdout.lower()
