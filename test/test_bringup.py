# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""bringup's process table: params files reach every node, --no-control leaves the pumps free."""

from spa_gripper.tools.bringup import commands


def test_params_files_go_to_every_node_after_the_preset():
    table = commands(True, 'design2', '', '/spa_gripper', 3, params_files=['/tmp/id.yaml'])
    assert set(table) == {'sim_plant', 'controller_left', 'controller_right', 'coordinator'}
    for cmd in table.values():
        preset = cmd.index('design_preset:=design2')
        params = cmd.index('--params-file')
        assert cmd[params + 1] == '/tmp/id.yaml' and params > preset


def test_no_control_starts_only_the_plant_or_the_driver():
    assert set(commands(True, 'design1', '', '/spa_gripper', 0, control=False)) == {'sim_plant'}
    hardware = commands(False, 'design1', '/dev/ttyACM0', '/spa_gripper', 0, control=False)
    assert set(hardware) == {'sensor_driver'}
