# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The tools' --help says each default once, in words a user can act on."""

import pytest


def _help(main, capsys) -> str:
    with pytest.raises(SystemExit) as stop:
        main(['--help'])
    assert stop.value.code == 0
    return capsys.readouterr().out


def test_reproduce_paper_help_states_each_default_once(capsys):
    from spa_gripper.tools.reproduce_paper import main
    text = _help(main, capsys)
    assert '(default: None)' not in text, text
    for option, default in (('--runs', 'default 7'), ('--trials', 'default 10'),
                            ('--grasps', 'default 80')):
        assert option in text and default in text, text


def test_bringup_and_robust_check_explain_their_arguments(capsys):
    from spa_gripper.tools.bringup import main as bringup
    from spa_gripper.tools.robust_check import main as robust_check
    text = ' '.join(_help(bringup, capsys).split())
    for words in ('finger design preset', 'a relative name such as g1 means /g1',
                  '{egg,sponge,strawberry,tomato}'):
        assert words in text, text
    text = ' '.join(_help(robust_check, capsys).split())
    assert 'whose model is checked' in text and 'an unknown name is an error' in text, text
