# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Helpers shared by the thin nodes: QoS profiles, help text, signals, the main idiom."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import os
import signal
import sys
import textwrap
import threading
from typing import Callable, List, Optional, Sequence

import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from spa_gripper.core.errors import SpaGripperError
from spa_gripper.core.parameters import NodeParameters

DEFAULT_NAMESPACE = 'spa_gripper'

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
"""Default publisher QoS (reliable, volatile, keep last 10)."""

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""State topics: late joiners get the last value."""

STATE_REPEAT_PERIOD = 1.0
"""s: a controller publishes its controller_state again this often (besides each change)."""

STATE_LIVELINESS_LEASE = 1.0
"""s: a subscriber to the coordinator's ``state`` hears within this that it died or froze."""

LATCHED_LIVE = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL,
                          liveliness=LivelinessPolicy.AUTOMATIC,
                          liveliness_lease_duration=Duration(seconds=STATE_LIVELINESS_LEASE))
"""The coordinator's ``state``: latched, and asserted alive by its process (DDS liveliness)."""

WORKER_SWITCH_INTERVAL = 0.001
"""s: how long the interpreter lets a worker thread (a planner, a fit) hold the GIL before a
node's loop may take over (Python's default, 5 ms, is half a control period)."""

RECENT = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Event topics (refusals): a subscriber matched late still gets the last 10."""


def handle_help(prog: str, description: str, parameters: NodeParameters,
                topics: Sequence[str], argv: Optional[List[str]] = None) -> None:
    """Print usage, every parameter of the spec and the topics; exit, on ``-h``/``--help``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    lines = [textwrap.fill(line, 96, subsequent_indent='      ')
             for line in parameters.help_lines()]
    epilog = 'parameters:\n  ' + '\n  '.join(lines) + '\n\ntopics and services:\n  ' + \
        '\n  '.join(topics)
    parser = argparse.ArgumentParser(
        prog=prog, description=description, epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        usage=f'{prog} [-h] [--ros-args -p name:=value ... --params-file FILE]')
    if '-h' in own or '--help' in own:
        parser.print_help()
        sys.exit(0)


CONFIGURATION_ERRORS = (ValueError, SpaGripperError, ParameterException)
"""What a node's constructor raises for a configuration it refuses."""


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


EXECUTORS = ('events', 'single')
"""What ``SPA_GRIPPER_EXECUTOR`` may name; the first is the default."""


def make_executor(kind: Optional[str] = None, context: Optional[Context] = None) -> Executor:
    """
    Return the executor of a process's main nodes: ``kind``, else ``$SPA_GRIPPER_EXECUTOR``.

    ``events`` (the default) is rclpy's EventsExecutor: its wait and dispatch run in
    C++, a quarter of the CPU of the SingleThreadedExecutor, which rebuilds its wait
    set in Python at every wake-up (benchmarks/README.md, loop_latency and stack_load).
    Only ever spun with a timeout (:func:`spin_until`): without one its ``spin`` and
    ``spin_once`` poll at 100 % of a core and never return to the interpreter, so a
    Python signal handler never runs.  ``single`` is rclpy's SingleThreadedExecutor.
    """
    kind = kind if kind is not None else os.environ.get('SPA_GRIPPER_EXECUTOR', EXECUTORS[0])
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'SPA_GRIPPER_EXECUTOR={kind!r}: must be one of {", ".join(EXECUTORS)}')


def spin_until(executor: Executor, stop: StopRequest,
               until: Optional[Callable[[], bool]] = None, period: float = 0.1) -> None:
    """
    Spin ``executor`` until a stop is requested, the context ends, or ``until()`` is true.

    ``period`` bounds how long a signal waits to be seen (the wait returns at
    least that often), s.
    """
    while not stop.requested and executor.context.ok() and (until is None or not until()):
        executor.spin_once(timeout_sec=period)


@dataclass(frozen=True)
class NodeRecipe:
    """
    How to build one node of a process, and the helper nodes that go with it.

    ``helpers(node)`` returns nodes that spin on executors of their own, one thread
    each (the coordinator's blocking services and its actions); a helper that must run
    callbacks concurrently names its executor class in ``EXECUTOR``.
    """

    factory: Callable[[], Node]
    helpers: Optional[Callable[[Node], Sequence[Node]]] = None


def run(node_factory: Callable[[], Node], args: Optional[List[str]] = None,
        until: Optional[Callable[[Node], bool]] = None,
        helpers: Optional[Callable[[Node], Sequence[Node]]] = None) -> int:
    """
    Jazzy main idiom for one node: init, spin in try, destroy and try_shutdown in finally.

    With ``until`` the node is spun only until ``until(node)`` is true (a tool
    that finishes, like ``record``).  See :func:`run_nodes`.
    """
    return run_nodes([NodeRecipe(node_factory, helpers)], args,
                     None if until is None else (lambda nodes: until(nodes[0])))


def run_nodes(recipes: Sequence[NodeRecipe], args: Optional[List[str]] = None,
              until: Optional[Callable[[Sequence[Node]], bool]] = None) -> int:
    """
    Build the nodes of ``recipes`` in one process and spin them on one executor.

    The main nodes share one SingleThreadedExecutor (one thread: the control path of a
    composed gripper runs in the order its messages and timers come, with no locks);
    each helper gets an executor and a thread of its own and is destroyed before the
    main nodes.  SIGINT and SIGTERM end the spin (see :class:`StopRequest`); the nodes'
    ``destroy_node`` then run, in reverse order of construction, with the context still
    up, so a controller can leave its pump at zero while the plant still listens.

    Returns
    -------
    int
        Process exit code: the first nonzero ``exit_code`` of a node, else 0 after a
        clean shutdown; 1 when a node refused its configuration.

    """
    stop = init(args)
    nodes: List[Node] = []
    extra: List[Node] = []
    threads: List[threading.Thread] = []
    executors: List[Executor] = []
    code = 0
    try:
        executor = make_executor()
        executors.append(executor)
        for recipe in recipes:
            node = recipe.factory()
            nodes.append(node)
            executor.add_node(node)
            for helper in (recipe.helpers(node) if recipe.helpers is not None else ()):
                extra.append(helper)
                helper_executor = getattr(helper, 'EXECUTOR', SingleThreadedExecutor)()
                executors.append(helper_executor)
                helper_executor.add_node(helper)
                threads.append(threading.Thread(target=spin_until,
                                                args=(helper_executor, stop), daemon=True))
                threads[-1].start()
        spin_until(executor, stop, None if until is None else (lambda: until(nodes)))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except CONFIGURATION_ERRORS as err:
        # Configuration errors (ConfigError, ControllerDesignError, a parameter outside its
        # descriptor's range, ...) end the process with a clear message, not a traceback.
        print(f'[FATAL] {err}', file=sys.stderr)
        code = 1
    finally:
        stop.event.set()
        watchdog = _teardown_watchdog()
        for thread in threads:
            thread.join(timeout=2.0)
        for helper in reversed(extra):
            helper.destroy_node()
        for node in reversed(nodes):
            code = code or getattr(node, 'exit_code', 0)
            node.destroy_node()
        # Shut the executors down while the context lives: left to the garbage collector
        # after rclpy's shutdown, an executor's __del__ destroys its guard condition on a
        # dead context and prints a traceback (seen once on the coordinator's exit).
        for spun in executors:
            spun.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
        stop.ignore_from_now()
        watchdog.cancel()
    return code


TEARDOWN_TIMEOUT = 8.0
"""
Longest a node process may take to tear down after its spin ends, s.

Fast DDS can spin for ever in a participant's destroy (``DomainParticipant::set_listener``
waiting on a listener, seen once in a CI run: a sim_plant at 93 % CPU for 11 min, deaf to
SIGINT and SIGTERM, whose launcher had been killed meanwhile).  Past this the process
says so and exits (its nodes' ``destroy_node`` have already left the pumps at zero).
"""


def _teardown_watchdog() -> threading.Timer:
    """Start the timer that ends a process whose teardown hangs (see TEARDOWN_TIMEOUT)."""
    def abandon() -> None:
        sys.stderr.write(f'[spa_gripper] teardown still running after {TEARDOWN_TIMEOUT:g} s '
                         '(the DDS participant did not close): exiting\n')
        sys.stderr.flush()
        os._exit(3)

    timer = threading.Timer(TEARDOWN_TIMEOUT, abandon)
    timer.daemon = True
    timer.start()
    return timer
