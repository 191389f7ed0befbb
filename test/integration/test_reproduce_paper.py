# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The installed ``reproduce_paper``, reduced: every table and figure present and numeric."""

from html.parser import HTMLParser
import os
import re
import subprocess

from .harness import executable

# Cells that are labels, not measurements: (table caption start, column index).
LABEL_COLUMNS = {'At a glance': (0, 3), 'Table I:': (0,), 'Damping': (0,), 'Table II:': (0,),
                 'Robust': (0, 3), 'Table III:': (0, 1, 3), 'Fig. 9(b)': (0,),
                 'Grasp success': (0, 5)}
NUMBER = re.compile(r'[-+]?\d+(\.\d+)?')


class _Tables(HTMLParser):
    """Collect every table (caption, rows of cell texts) and every embedded image."""

    def __init__(self) -> None:
        super().__init__()
        self.tables, self.images = [], []
        self._cell = None
        self._in_caption = False

    def handle_starttag(self, tag, attrs):
        if tag == 'table':
            self.tables.append({'caption': '', 'rows': []})
        elif tag == 'caption':
            self._in_caption = True
        elif tag == 'tr':
            self.tables[-1]['rows'].append([])
        elif tag == 'td':
            self._cell = ''
        elif tag == 'img':
            self.images.append(dict(attrs).get('src', ''))

    def handle_endtag(self, tag):
        if tag == 'caption':
            self._in_caption = False
        elif tag == 'td':
            self.tables[-1]['rows'][-1].append(self._cell)
            self._cell = None

    def handle_data(self, data):
        if self._in_caption:
            self.tables[-1]['caption'] += data
        elif self._cell is not None:
            self._cell += data


def test_reduced_report_has_every_table_and_figure(tmp_path):
    out = tmp_path / 'report'
    env = dict(os.environ, MPLBACKEND='Agg')
    run = subprocess.run([executable('reproduce_paper'), '--out', str(out), '--runs', '2',
                          '--trials', '1', '--grasps', '4', '--quick'],
                         capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    assert '] ' in run.stderr and '/' in run.stderr   # the progress bar
    parser = _Tables()
    parser.feed((out / 'report.html').read_text(encoding='utf-8'))

    captions = [t['caption'] for t in parser.tables]
    for start in LABEL_COLUMNS:
        assert sum(c.startswith(start) for c in captions) == 1, (start, captions)
    for table in parser.tables:
        labels = next(cols for start, cols in LABEL_COLUMNS.items()
                      if table['caption'].startswith(start))
        rows = [r for r in table['rows'] if r]   # the header row has th, not td
        assert rows, table['caption']
        for row in rows:
            values = [c for k, c in enumerate(row) if k not in labels and c]
            assert 'nan' not in ' '.join(row).lower(), (table['caption'], row)
            # A measurement, or '-' / 'never' where the figure does not exist (open
            # loop never reports HOLDING; a step that never settles).
            assert all(NUMBER.search(c) or c in ('-', 'never') for c in values), \
                (table['caption'], row)
            assert any(NUMBER.search(c) for c in values), (table['caption'], row)
    design_rows = {r[0] for t in parser.tables if t['caption'].startswith('Table II:')
                   for r in t['rows'] if r}
    assert design_rows == {'design1', 'design2', 'design3', 'design4'}

    # Figs. 3, 5-6, 7 and 9 embedded as PNG data (self-contained: no file references).
    assert len(parser.images) == 4
    assert all(src.startswith('data:image/png;base64,') and len(src) > 20_000
               for src in parser.images)
    markdown = (out / 'report.md').read_text(encoding='utf-8')
    for name in ('step_fits.png', 'n4sid_fits.png', 'weight.png', 'fig9_step_square.png'):
        assert f']({name})' in markdown and (out / name).stat().st_size > 10_000
    assert markdown.count('\n| ') > 30
