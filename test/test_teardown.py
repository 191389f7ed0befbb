# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""A node process whose teardown hangs ends by itself (nodes.common.TEARDOWN_TIMEOUT)."""

import subprocess
import sys
import time

HANGING_TEARDOWN = """
import time
from spa_gripper.nodes import common
common.TEARDOWN_TIMEOUT = 0.3
common._teardown_watchdog()
time.sleep(30.0)   # a DDS participant that never closes
"""

QUICK_TEARDOWN = """
from spa_gripper.nodes import common
common.TEARDOWN_TIMEOUT = 0.3
common._teardown_watchdog().cancel()
import time
time.sleep(0.6)
"""


def test_a_teardown_that_hangs_is_abandoned_with_a_message():
    started = time.monotonic()
    done = subprocess.run([sys.executable, '-c', HANGING_TEARDOWN], capture_output=True,
                          text=True, timeout=20.0)
    assert time.monotonic() - started < 15.0
    assert done.returncode == 3
    assert 'teardown still running after 0.3 s' in done.stderr


def test_a_teardown_that_finishes_keeps_its_exit_code():
    done = subprocess.run([sys.executable, '-c', QUICK_TEARDOWN], capture_output=True,
                          text=True, timeout=20.0)
    assert done.returncode == 0, done.stderr
    assert 'teardown' not in done.stderr
