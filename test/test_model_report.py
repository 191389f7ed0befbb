# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The ``model_report`` command line."""

from spa_gripper.tools.model_report import main


def test_single_design(capsys):
    assert main(['--design', 'design1']) == 0
    out = capsys.readouterr().out
    assert 'estimated wn (eq. 6) = 1.8120 rad/s' in out
    assert 'error |true - est| / est = 4.86 %' in out
    assert 'open-loop poles' in out and 'pump gain g' in out


def test_all_prints_table_ii(capsys):
    assert main(['--all']) == 0
    out = capsys.readouterr().out
    assert 'Table II reproduction' in out
    for row in ('1.812', '1.372', '1.422', '8.709', '16.84%', '7.10%'):
        assert row in out


def test_unknown_design_is_a_clear_error(capsys):
    assert main(['--design', 'design9']) == 2
    assert 'config file not found' in capsys.readouterr().err
