# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Helpers shared by the thin nodes: presets as parameters, help text, the main idiom."""

from __future__ import annotations

import argparse
from dataclasses import fields
import sys
from typing import Any, Callable, Dict, List, Optional, Sequence

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from spa_gripper.core.config import (
    design_from_parameters, load_design, load_pump, pump_from_parameters)
from spa_gripper.core.errors import SpaGripperError

DEFAULT_NAMESPACE = 'spa_gripper'
FINGERS = ('left', 'right')

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
"""Default publisher QoS (reliable, volatile, keep last 10)."""

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""State topics: late joiners get the last value."""


def joint_name(finger: str) -> str:
    """Return the JointState name of ``finger``'s bending joint."""
    return f'{finger}_finger_joint'


def _preset_values(preset: Any) -> Dict[str, Any]:
    return {f.name: getattr(preset, f.name) for f in fields(preset)}


def declare_design_and_pump(node: Node) -> tuple:
    """
    Declare ``design_preset``, ``design.*`` and ``pump.*`` and build the presets.

    The preset named by ``design_preset`` gives the defaults; a params file
    (``--params-file config/design2.yaml``) overrides any ``design.*`` value.

    Returns
    -------
    tuple
        (ActuatorDesign, SyringePump), validated.

    Raises
    ------
    spa_gripper.core.errors.ConfigError
        If the preset or an override is invalid.

    """
    preset_name = node.declare_parameter('design_preset', 'design1').value
    design = load_design(preset_name)
    pump = load_pump()
    design_values = _preset_values(design)
    design_values['estimated_natural_frequency'] = design.estimated_natural_frequency
    if design_values['true_natural_frequency'] is None:
        design_values.pop('true_natural_frequency')
    declared = {}
    for key, value in design_values.items():
        declared[key] = node.declare_parameter(f'design.{key}', value).value
    design = design_from_parameters(declared, 'design parameters')
    pump_values = {}
    for key, value in _preset_values(pump).items():
        pump_values[key] = node.declare_parameter(f'pump.{key}', value).value
    pump = pump_from_parameters(pump_values, 'pump parameters')
    return design, pump


def status(name: str, level: bytes, message: str, values: Dict[str, Any],
           hardware_id: str = 'spa_gripper') -> DiagnosticStatus:
    """Build one DiagnosticStatus with string key/values."""
    if isinstance(level, int):
        level = bytes([level])
    msg = DiagnosticStatus(level=level, name=name, message=message,
                           hardware_id=hardware_id)
    msg.values = [KeyValue(key=k, value=(f'{v:.6g}' if isinstance(v, float) else str(v)))
                  for k, v in values.items()]
    return msg


def handle_help(prog: str, description: str, parameters: Sequence[str],
                topics: Sequence[str], argv: Optional[List[str]] = None) -> None:
    """Print usage and exit when ``-h``/``--help`` comes before ``--ros-args``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    epilog = 'parameters:\n  ' + '\n  '.join(parameters) + '\n\ntopics and services:\n  ' + \
        '\n  '.join(topics)
    parser = argparse.ArgumentParser(
        prog=prog, description=description, epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        usage=f'{prog} [-h] [--ros-args -p name:=value ... --params-file FILE]')
    if '-h' in own or '--help' in own:
        parser.print_help()
        sys.exit(0)


def run(node_factory: Callable[[], Node], args: Optional[List[str]] = None,
        until: Optional[Callable[[Node], bool]] = None) -> int:
    """
    Jazzy main idiom: init, spin in try, destroy and try_shutdown in finally.

    With ``until`` the node is spun only until ``until(node)`` is true (a tool
    that finishes, like ``record``).

    Returns
    -------
    int
        Process exit code: the node's ``exit_code`` if it has one, else 0 after a
        clean shutdown; 1 when the node refused its configuration.

    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = node_factory()
        if until is None:
            rclpy.spin(node)
        else:
            while rclpy.ok() and not until(node):
                rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, SpaGripperError) as err:
        # Configuration errors (ConfigError, ControllerDesignError, ...) end the process
        # with a clear message instead of a traceback.
        print(f'[FATAL] {err}', file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            code = getattr(node, 'exit_code', code)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
