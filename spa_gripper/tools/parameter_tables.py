# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Generate the parameter tables of docs/parameters.md from the nodes' parameter specs.

``python -m spa_gripper.tools.parameter_tables --check docs/parameters.md`` exits 1 and
shows the difference when a table is out of date; ``--write docs/parameters.md`` rewrites
the tables in place; with neither, the tables are printed.  Each table sits
between ``<!-- BEGIN parameters: NAME -->`` and ``<!-- END parameters: NAME -->``.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
from pathlib import Path
import re
import sys
from typing import Dict, List, Optional

from spa_gripper.core.model.presets import PRESET_PARAMETERS
from spa_gripper.core.parameters import NodeParameters

NODES = ('controller', 'coordinator', 'sim_plant', 'sensor_driver', 'record')
"""The nodes whose ``SPEC`` is documented, in README order."""

SHARED = 'design_and_pump'
"""The table of ``design_preset``, ``design.*`` and ``pump.*`` (common to the nodes)."""

_BLOCK = re.compile(r'(<!-- BEGIN parameters: (?P<name>[\w]+) -->\n)(?P<body>.*?)'
                    r'(<!-- END parameters: (?P=name) -->)', re.S)


def node_specs() -> Dict[str, NodeParameters]:
    """Import each node module and return its ``SPEC``."""
    return {name: importlib.import_module(f'spa_gripper.nodes.{name}').SPEC for name in NODES}


def tables() -> Dict[str, str]:
    """Return every table's Markdown, by block name."""
    shared = {s.name for s in PRESET_PARAMETERS}
    out = {SHARED: NodeParameters(SHARED, PRESET_PARAMETERS).markdown_table()}
    for name, spec in node_specs().items():
        own = tuple(s for s in spec if s.name not in shared)
        common = [s.name for s in spec if s.name in shared]
        table = NodeParameters(name, own).markdown_table()
        if common:
            groups = sorted({n.split('.')[0] + ('.*' if '.' in n else '') for n in common})
            table += (f'\n\nAlso {", ".join(f"`{g}`" for g in groups)}: see '
                      '[design and pump parameters](#design-and-pump-parameters).')
        out[name] = table
    return out


def render(text: str, generated: Dict[str, str]) -> str:
    """Return ``text`` with each marked block replaced by its generated table."""
    def replace(match: re.Match) -> str:
        name = match.group('name')
        if name not in generated:
            raise KeyError(f'no parameter table named {name!r}')
        return match.group(1) + generated[name] + '\n' + match.group(4)
    return _BLOCK.sub(replace, text)


def blocks(text: str) -> List[str]:
    """Return the names of the marked blocks in ``text``."""
    return [m.group('name') for m in _BLOCK.finditer(text)]


def main(argv: Optional[List[str]] = None) -> int:
    """Print, check or write the parameter tables."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--check', type=Path, metavar='README')
    group.add_argument('--write', type=Path, metavar='README')
    args = parser.parse_args(argv)
    generated = tables()
    if args.check is None and args.write is None:
        for name, table in generated.items():
            print(f'## {name}\n\n{table}\n')
        return 0
    path = args.check or args.write
    text = path.read_text()
    missing = sorted(set(generated) - set(blocks(text)))
    if missing:
        print(f'{path}: no table block for {missing}', file=sys.stderr)
        return 1
    new = render(text, generated)
    if args.write:
        path.write_text(new)
        return 0
    if new != text:
        sys.stdout.writelines(difflib.unified_diff(
            text.splitlines(True), new.splitlines(True), str(path), 'generated'))
        print(f'{path}: parameter tables out of date; run python -m '
              f'spa_gripper.tools.parameter_tables --write {path}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
