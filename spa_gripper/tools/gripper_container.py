# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``gripper_container``: every node of the gripper in one process, on one executor.

Takes bringup's gripper arguments (``--sim``/``--hardware``, ``--design``, ``--port``,
``--namespace``, ``--seed``, ``--object``, ``--params-file``, ...) and builds, from
the very command lines bringup would start as separate processes, the same nodes
with the same names, remappings and parameters (each node gets its own ROS
arguments, none global).  sim_plant or sensor_driver, the two controllers and the
coordinator spin on one SingleThreadedExecutor; only the coordinator's blocking
grasp/release services and its actions spin on threads of their own, as they do in
the coordinator's own process.  The nodes still talk over their topics (Fast DDS
delivers within the process without the network), so a separate process can listen
to any of them or replace one (start the stack without it and run it alone).
``bringup --composed`` starts this; it can be run by hand as well.
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
import sys
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from spa_gripper.tools.bringup import add_stack_arguments, check_stack_arguments, stack_commands

NODE_CLASSES: Dict[str, Tuple[str, str, Optional[str]]] = {
    'sim_plant': ('spa_gripper.nodes.sim_plant', 'SimPlant', None),
    'sensor_driver': ('spa_gripper.nodes.sensor_driver', 'SensorDriver', None),
    'controller': ('spa_gripper.nodes.controller', 'ControllerNode', None),
    'coordinator': ('spa_gripper.nodes.coordinator', 'CoordinatorNode', 'helper_nodes'),
}
"""Executable name -> (module, node class, helper-node function or None)."""


def recipes(plan: Dict[str, List[str]]) -> List['NodeRecipe']:  # noqa: F821
    """
    One :class:`~spa_gripper.nodes.common.NodeRecipe` per command line of ``plan``.

    Only the modules of the nodes in the plan are imported (the simulated gripper
    never imports pyserial).
    """
    from spa_gripper.nodes.common import NodeRecipe

    out = []
    for label, command in plan.items():
        kind = Path(command[0]).name
        if kind not in NODE_CLASSES:
            raise ValueError(f'{label}: no node class for executable {kind!r}')
        module_name, class_name, helpers_name = NODE_CLASSES[kind]
        module = importlib.import_module(module_name)
        node_class = getattr(module, class_name)
        helpers = getattr(module, helpers_name) if helpers_name else None
        out.append(NodeRecipe(_factory(node_class, command[1:]), helpers))
    return out


def _factory(node_class: type, ros_args: Sequence[str]) -> Callable[[], object]:
    arguments = list(ros_args)
    return lambda: node_class(cli_args=arguments, use_global_arguments=False)


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``gripper_container``."""
    parser = argparse.ArgumentParser(prog='gripper_container',
                                     description=__doc__.strip().splitlines()[0])
    add_stack_arguments(parser)
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv[1:] if argv is None else argv)
    own = remove_ros_args(['gripper_container', *argv])[1:]
    if own != argv:
        # A launcher may append --ros-args (a log level, say): the nodes take theirs from
        # their own command lines, so these apply to none of them.
        print('[gripper_container] ignoring global ROS arguments '
              f'{" ".join(a for a in argv if a not in own)!r}: each node has its own',
              file=sys.stderr)
    args = parser.parse_args(own)
    check_stack_arguments(parser, args)
    from spa_gripper.nodes.common import run_nodes

    # No global ROS arguments: each node has its own (from its command line).
    return run_nodes(recipes(stack_commands(args)), args=[])


if __name__ == '__main__':
    sys.exit(main())
