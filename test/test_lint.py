# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""ament-style linters (flake8, pep257), copyright headers, and a ROS-free core."""

import ast
from pathlib import Path
import subprocess
import sys

REPO = Path(__file__).resolve().parents[1]
SOURCES = [REPO / 'spa_gripper', REPO / 'test', REPO / 'setup.py'] + [
    p for p in (REPO / 'benchmarks', REPO / 'launch') if p.exists()]


def _python_files():
    for root in SOURCES:
        if root.is_file():
            yield root
        else:
            yield from sorted(root.rglob('*.py'))


def test_flake8():
    # ament_flake8's own configuration, with a 99-column limit (ROS 2 style).
    result = subprocess.run(
        [sys.executable, '-m', 'ament_flake8.main', *map(str, SOURCES)],
        capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_pep257():
    result = subprocess.run(
        [sys.executable, '-m', 'ament_pep257.main', str(REPO / 'spa_gripper')],
        capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_copyright_headers():
    missing = []
    for path in _python_files():
        head = path.read_text().splitlines()[:3]
        if not (any(line.startswith('# Copyright 20') for line in head)
                and any('SPDX-License-Identifier: Apache-2.0' in line for line in head)):
            missing.append(str(path.relative_to(REPO)))
    assert not missing, f'files without the copyright header: {missing}'


# Which core subpackages each may import (besides itself and the top-level core modules,
# errors and parameters): the architecture, checked.
ALLOWED_CORE_IMPORTS = {
    'model': set(),
    'control': {'model'},
    'grasp': {'model', 'control'},
    'hardware': {'model'},
    'sim': {'model', 'control', 'grasp', 'hardware'},
    'identification': {'model', 'control', 'sim'},
}
# Single modules a package may import beyond that: the calibration (grasp) fits each
# finger's damping with identification's record fit, whose two modules lean on nothing of
# the core but its errors (so identification's sim imports never reach grasp; checked).
ALLOWED_MODULE_IMPORTS = {
    'grasp': {'spa_gripper.core.identification.damping',
              'spa_gripper.core.identification.records'},
}


def _core_imports(path: Path):
    """Yield the ``spa_gripper.core.*`` modules ``path`` imports (at any depth)."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.startswith('spa_gripper.core'))
        elif isinstance(node, ast.ImportFrom) and (node.module or '').startswith(
                'spa_gripper.core'):
            yield node.module


def test_core_subpackages_import_only_what_the_architecture_allows():
    core = REPO / 'spa_gripper' / 'core'
    packages = {p.name for p in core.iterdir() if (p / '__init__.py').exists()}
    assert packages == set(ALLOWED_CORE_IMPORTS), 'update ALLOWED_CORE_IMPORTS with the layout'
    top_level = {p.stem for p in core.glob('*.py')} - {'__init__'}
    offenders = []
    for package in sorted(packages):
        for path in sorted((core / package).rglob('*.py')):
            for module in _core_imports(path):
                parts = module.split('.')
                target = parts[2] if len(parts) > 2 else None
                if target is None or target == package or target in top_level:
                    continue
                if target not in ALLOWED_CORE_IMPORTS[package] and \
                        module not in ALLOWED_MODULE_IMPORTS.get(package, ()):
                    offenders.append(f'{path.relative_to(core)} imports {module}')
    assert not offenders, offenders
    for modules in ALLOWED_MODULE_IMPORTS.values():
        for module in modules:
            path = REPO / (module.replace('.', '/') + '.py')
            leaning = set(_core_imports(path)) - modules - {'spa_gripper.core.errors'}
            assert not leaning, f'{module} imports {leaning}: no longer a leaf'


def test_core_never_imports_rclpy():
    offenders = []
    for path in sorted((REPO / 'spa_gripper' / 'core').rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [f'{path.name}: {n}' for n in names
                          if n.split('.')[0] in ('rclpy', 'rosidl_runtime_py')
                          or n.endswith('_msgs') or '_msgs.' in n or n.startswith('std_srvs')]
    assert not offenders, offenders
