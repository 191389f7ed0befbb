# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Helpers shared by the thin nodes: presets as parameters, help text, the main idiom."""

from __future__ import annotations

import argparse
from dataclasses import fields
import signal
import sys
import threading
from typing import Any, Callable, Dict, List, Optional, Sequence

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from spa_gripper.core.errors import SpaGripperError
from spa_gripper.core.model.presets import (
    design_from_parameters, load_design, load_pump, pump_from_parameters)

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


class StopRequest:
    """
    SIGINT and SIGTERM as a flag, instead of rclpy's handler.

    rclpy's own handler shuts the context down at the first signal, so a node
    can no longer publish the zero pump command on its way out, and a second
    SIGINT (a terminal's and ``ros2 launch``'s, both) raises KeyboardInterrupt
    in the middle of the teardown.  With this the first signal asks the spin
    loop to end, later ones are ignored, and the node's ``destroy_node`` runs on
    a live context.
    """

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signals = 0
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum, frame) -> None:
        self.signals += 1
        self.event.set()

    @property
    def requested(self) -> bool:
        """Whether a stop was asked for."""
        return self.event.is_set()

    @staticmethod
    def ignore_from_now() -> None:
        """
        Ignore SIGINT and SIGTERM for the rest of the process.

        Called once the node is down: Python restores the default handlers while the
        interpreter finalizes (which, with DDS to tear down, takes a while), and a
        late second SIGINT would then kill the process with status -2.
        """
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def init(args: Optional[List[str]] = None) -> StopRequest:
    """``rclpy.init`` without rclpy's signal handlers; return the stop flag that replaces them."""
    stop = StopRequest()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return stop


def spin_until(executor: Executor, stop: StopRequest,
               until: Optional[Callable[[], bool]] = None, period: float = 0.1) -> None:
    """
    Spin ``executor`` until a stop is requested, the context ends, or ``until()`` is true.

    ``period`` bounds how long a signal waits to be seen (the wait returns at
    least that often), s.
    """
    while not stop.requested and executor.context.ok() and (until is None or not until()):
        executor.spin_once(timeout_sec=period)


def run(node_factory: Callable[[], Node], args: Optional[List[str]] = None,
        until: Optional[Callable[[Node], bool]] = None) -> int:
    """
    Jazzy main idiom: init, spin in try, destroy and try_shutdown in finally.

    With ``until`` the node is spun only until ``until(node)`` is true (a tool
    that finishes, like ``record``).  SIGINT and SIGTERM end the spin (see
    :class:`StopRequest`); the node's ``destroy_node`` then runs with the
    context still up, so it can leave its pump at zero.

    Returns
    -------
    int
        Process exit code: the node's ``exit_code`` if it has one, else 0 after a
        clean shutdown; 1 when the node refused its configuration.

    """
    stop = init(args)
    node = None
    code = 0
    try:
        node = node_factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spin_until(executor, stop, None if until is None else (lambda: until(node)))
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
        stop.ignore_from_now()
    return code
