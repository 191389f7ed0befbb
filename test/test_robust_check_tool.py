# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The robust_check tool refuses names it does not know (a safety gate must not pass a typo)."""

import pytest
from spa_gripper.tools.robust_check import main


@pytest.mark.parametrize('item, nearest', [
    ('weight.pressure_rate=1e6', 'weights.pressure_rate'),
    ('pressure_rate=1e6', 'weights.pressure_rate'),
    ('weights.bogus=3', 'weights.'),
])
def test_an_unknown_set_name_is_an_error_naming_the_nearest(item, nearest, capsys):
    assert main(['--design', 'design1', '--set', item]) == 2
    err = capsys.readouterr().err
    assert 'unknown parameter' in err and f"did you mean '{nearest}" in err, err


def test_an_unknown_name_in_a_params_file_is_an_error(tmp_path, capsys):
    bad = tmp_path / 'fingers.yaml'
    bad.write_text('controller:\n  ros__parameters:\n    weigths:\n      angle: 1.0\n')
    assert main(['--design', 'design1', '--params-file', str(bad)]) == 2
    assert "unknown parameter 'weigths.angle'; did you mean 'weights.angle'" in \
        capsys.readouterr().err


def test_the_right_name_is_taken_and_checked(capsys):
    assert main(['--design', 'design1']) == 0
    assert main(['--design', 'design1', '--set', 'weights.pressure_rate=1e6']) == 1
    assert 'FAIL' in capsys.readouterr().out
