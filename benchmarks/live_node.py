# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The live benchmarks' observer: an rclpy node in a context and domain of its own, spun in a thread.

Shared by ``live_grasp.py``, ``live_common_moves.py`` and ``live_step.py``.  A subclass (or
the caller) creates its subscriptions, publishers and clients on :attr:`node` and then calls
:meth:`start`; callbacks run on the spin thread, so they take :attr:`lock`.
"""

from __future__ import annotations

import threading
import time
from typing import Callable


class LiveNode:
    """An rclpy node spun in a background thread until :meth:`close`."""

    poll_period = 0.005
    """How often :meth:`wait` looks, s."""

    def __init__(self, domain: int, name: str) -> None:
        import rclpy  # lazily: the in-process benchmarks that import their twins need no ROS
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.lock = threading.Lock()
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = False
        self.thread = threading.Thread(target=self._spin, daemon=True)

    def start(self) -> None:
        """Start spinning (after the subscriptions exist)."""
        self.running = True
        self.thread.start()

    def _spin(self) -> None:
        while self.running and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def wait(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Poll ``predicate`` until it holds (True) or ``timeout`` s pass (False)."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            time.sleep(self.poll_period)
        return True

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down."""
        self.running = False
        if self.thread.is_alive():
            self.thread.join(timeout=5)
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
