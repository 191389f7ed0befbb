# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Start installed executables as processes and talk to them with rclpy."""

from __future__ import annotations

from contextlib import contextmanager
import itertools
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import threading
import time
from typing import Callable, Dict, Iterator, List, Optional, Tuple

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from spa_gripper.core.model.command_gate import COMMAND_DEADLINE, PumpCommandGate
from spa_gripper.tools.bringup import stop_processes

REPO = Path(__file__).resolve().parents[2]
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The QoS of the state topics (reliable, transient_local)."""
_domains = itertools.count()


def _end_with_parent() -> None:
    """In the child, before exec: SIGTERM it when the test process dies (Linux prctl).

    A test run killed mid-way (a timeout, ^C, a CI job cancelled) otherwise leaves its
    gripper running on a domain that a later run reuses: seen here, a stray composed
    gripper on domain 58 fed references to another run's controllers and ruined a demo.
    """
    import ctypes
    ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG


def next_domain_id() -> int:
    """A DDS domain of this test's own: offset from the run's ROS_DOMAIN_ID."""
    base = int(os.environ.get('ROS_DOMAIN_ID', '150'))
    return 1 + (base + next(_domains)) % 100


def stamped_command(msg) -> Tuple[float, float]:
    """Return a pump command's (speed rad/s, monotonic time of the sample it answers)."""
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    age = (time.time_ns() - stamp) * 1e-9 if stamp else math.nan
    return float(msg.velocity[0]), time.monotonic() - age


def applied_after(rows, start: float) -> List[Tuple[float, float]]:
    """
    Return (arrival, speed) of the non-zero commands a consumer would apply after ``start``.

    ``rows`` are (arrival, speed, measured_at) on the monotonic clock; the rule is the
    plant's and the driver's own (:class:`PumpCommandGate` with the default deadline).
    """
    gate = PumpCommandGate(1, COMMAND_DEADLINE, 1e9)
    return [(arrived, c) for arrived, c, measured in rows
            if gate.take(0, c, measured, arrived) != 0.0 and arrived > start]


def executable(name: str) -> str:
    """Path of an installed executable (``install/spa_gripper/lib/spa_gripper/<name>``)."""
    path = REPO / 'install' / 'spa_gripper' / 'lib' / 'spa_gripper' / name
    if path.is_file():
        return str(path)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f'{name} is not installed; run scripts/setup.sh')
    return found


class Stack:
    """A set of node processes on one DDS domain, with their logs."""

    def __init__(self, domain_id: int, log_dir: Path) -> None:
        self.domain_id = domain_id
        self.log_dir = log_dir
        self.procs: Dict[str, subprocess.Popen] = {}
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
                        RCUTILS_COLORIZED_OUTPUT='0',
                        RCUTILS_LOGGING_BUFFERED_STREAM='0')

    def start(self, label: str, name: str, *ros_args: str) -> subprocess.Popen:
        """Start executable ``name`` with ``--ros-args`` and remember it as ``label``."""
        return self.start_plain(label, name, *(['--ros-args', *ros_args] if ros_args else []))

    def start_plain(self, label: str, name: str, *args: str,
                    stdin: Optional[int] = None) -> subprocess.Popen:
        """Start executable ``name`` with plain ``args``; its output goes to ``<label>.log``."""
        log = open(self.log_dir / f'{label}.log', 'w')
        proc = subprocess.Popen([executable(name), *args], stdout=log, stderr=subprocess.STDOUT,
                                stdin=stdin, env=self.env, cwd=self.log_dir,
                                start_new_session=True, preexec_fn=_end_with_parent)
        self.procs[label] = proc
        return proc

    def kill(self, label: str, sig: int = signal.SIGKILL) -> None:
        """Send ``sig`` to process ``label`` and reap it."""
        proc = self.procs[label]
        if proc.poll() is None:
            proc.send_signal(sig)
            proc.wait(timeout=10)

    def log(self, label: str) -> str:
        """Return the output of process ``label`` so far."""
        return (self.log_dir / f'{label}.log').read_text()

    def alive(self) -> List[str]:
        """Labels of the processes still running."""
        return [k for k, p in self.procs.items() if p.poll() is None]

    def stop(self) -> None:
        """SIGINT everything, then SIGKILL what is left after 15 s."""
        # Longer than bringup's own 10 s for its children: a bringup killed while it still
        # waits for one leaves that child running, orphaned (a sim_plant once ran on through
        # the rest of a CI run).
        stop_processes(self.procs, timeout=15.0)


class Probe:
    """An rclpy node in its own context and domain, spun in a background thread."""

    def __init__(self, domain_id: int, name: str = 'probe') -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        # Held around each spin: an action goal sent from the test thread must not race
        # the executor completing it (rclpy's ActionClient then removes its pending
        # request twice: "list.remove(x): x not in list", seen beside two CPU hogs).
        self._spin_lock = threading.Lock()
        self._waiting = 0   # test threads waiting for _spin_lock (under _count_lock)
        self._count_lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._running = True
        self._thread.start()

    @contextmanager
    def paused(self) -> Iterator[None]:
        """
        Hold the probe's executor between two spins (for an action request, see above).

        The spinner steps aside while a thread waits: a plain lock it re-takes at once
        starved the test thread beside two CPU hogs (a cancel sent 2 s late).
        """
        with self._count_lock:
            self._waiting += 1
        try:
            with self._spin_lock:
                yield
        finally:
            with self._count_lock:
                self._waiting -= 1

    def _spin(self) -> None:
        while self._running and self.context.ok():
            with self._spin_lock:
                self.executor.spin_once(timeout_sec=0.05)
            while self._waiting and self._running:
                time.sleep(0.001)   # let the waiting thread take the lock first

    def record(self, msg_type, topic: str, qos=10,
               transform: Optional[Callable] = None) -> List:
        """Subscribe and append ``(monotonic time, transform(msg))`` to the returned list."""
        out: List = []

        def callback(msg) -> None:
            with self.lock:
                out.append((time.monotonic(), transform(msg) if transform else msg))

        self.node.create_subscription(msg_type, topic, callback, qos)
        return out

    def publisher(self, msg_type, topic: str, wait_for: int = 1, timeout: float = 20.0):
        """Create a publisher and wait until ``wait_for`` subscribers matched."""
        pub = self.node.create_publisher(msg_type, topic, 10)
        deadline = time.monotonic() + timeout
        while pub.get_subscription_count() < wait_for:
            if time.monotonic() > deadline:
                raise TimeoutError(f'no subscriber on {topic} after {timeout} s')
            time.sleep(0.05)
        return pub

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Poll ``predicate`` until true or raise TimeoutError naming ``what``."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise TimeoutError(f'timed out after {timeout} s waiting for {what}')
            time.sleep(0.02)

    def controller_states(self, namespace: str = '/spa_gripper',
                          fingers: tuple = ('left', 'right')) -> Dict[str, List]:
        """
        Record each finger's ``controller_state`` (transient_local: the last one arrives).

        A queue of 10: a state can last a few ms (TARGET_UNREACHABLE, then RUNNING 8 ms later
        as the coordinator ends the move), and a reader of depth 1 that is late to read (beside
        two CPU hogs) kept only the second.
        """
        from std_msgs.msg import String
        queue = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
        return {f: self.record(String, f'{namespace}/{f}/controller_state', queue,
                               lambda m: m.data) for f in fingers}

    def wait_running(self, states: Dict[str, List], timeout: float = 30.0) -> None:
        """Wait until every controller's last reported state is RUNNING (the public signal)."""
        def running() -> bool:
            with self.lock:
                return all(s and s[-1][1] == 'RUNNING' for s in states.values())
        self.wait_for(running, timeout, 'controller_state RUNNING from ' + ', '.join(states))

    def close(self) -> None:
        """Stop spinning and shut the context down."""
        self._running = False
        self._thread.join(timeout=5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
