# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""bringup's process table and the composed container built from it."""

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


def _stack_parser():
    import argparse

    from spa_gripper.tools.bringup import add_stack_arguments
    parser = argparse.ArgumentParser()
    add_stack_arguments(parser)
    return parser


def test_the_container_gets_the_same_gripper_as_bringup(tmp_path):
    from spa_gripper.tools.bringup import stack_argv, stack_commands
    params = tmp_path / 'id.yaml'
    params.write_text('{}')
    for argv in ([], ['--hardware', '--port', '/dev/ttyUSB3', '--design', 'design4'],
                 ['--object', 'egg', '--object-offset', '0.0007', '--seed', '9',
                  '--params-file', str(params), '--namespace', '/g2'], ['--no-control']):
        args = _stack_parser().parse_args(argv)
        again = _stack_parser().parse_args(stack_argv(args))
        assert vars(again) == vars(args), argv
        assert stack_commands(again) == stack_commands(args)


def test_the_container_builds_one_node_per_command_line_and_refuses_unknown_ones():
    import pytest

    from spa_gripper.tools.gripper_container import NODE_CLASSES, recipes
    table = commands(True, 'design1', '', '/spa_gripper', 0)
    assert {cmd[0].rsplit('/', 1)[-1] for cmd in table.values()} <= set(NODE_CLASSES)
    built = recipes(table)
    assert len(built) == 4
    # Only the coordinator has helper nodes (its services and actions).
    assert [r.helpers is not None for r in built] == [False, False, False, True]
    with pytest.raises(ValueError, match="no node class for executable 'rviz2'"):
        recipes({'viewer': ['rviz2', '--ros-args']})


def test_an_unknown_executor_is_refused_with_the_choices(monkeypatch):
    import pytest

    from spa_gripper.nodes.common import make_executor
    monkeypatch.setenv('SPA_GRIPPER_EXECUTOR', 'multi')
    with pytest.raises(ValueError, match="SPA_GRIPPER_EXECUTOR='multi': must be one of events, "
                       'single'):
        make_executor()


def test_realtime_off_needs_no_privilege():
    from spa_gripper.tools.bringup import usable_realtime
    assert usable_realtime(0) == 0


def test_bad_stack_arguments_fail_at_once_with_the_reason(capsys):
    import pytest

    from spa_gripper.tools.bringup import check_stack_arguments
    cases = [(['--object', 'banana'], "invalid choice: 'banana'"),
             (['--namespace', '1x'], 'not a ROS namespace'),
             (['--namespace', '/a//b'], 'not a ROS namespace'),
             (['--object', 'sponge', '--object-offset', '0.02'], 'fits between the fingers'),
             (['--object-offset', '0.001'], '--object-offset needs --object')]
    for argv, reason in cases:
        parser = _stack_parser()
        with pytest.raises(SystemExit):
            check_stack_arguments(parser, parser.parse_args(argv))
        assert reason in capsys.readouterr().err, argv
    # The launch file's relative form is taken as absolute.
    parser = _stack_parser()
    args = parser.parse_args(['--namespace', 'g1'])
    check_stack_arguments(parser, args)
    assert args.namespace == '/g1'
