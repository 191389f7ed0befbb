# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Process CPU time and memory from /proc, and CPU hogs: the benchmarks' shared helpers."""

import os
from pathlib import Path
import subprocess
import sys
from typing import List


def cpu_seconds(pid: int) -> float:
    """Return the user + system CPU time of process ``pid``, s (from /proc/<pid>/stat)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def rss_mb(pid: int) -> float:
    """Return the resident set size of process ``pid``, MB (VmRSS)."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return float('nan')


def start_hogs(n: int) -> List[subprocess.Popen]:
    """Start ``n`` processes that spin a core each."""
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]


def stop_hogs(hogs: List[subprocess.Popen]) -> None:
    """Kill the processes :func:`start_hogs` started and reap them."""
    for hog in hogs:
        hog.kill()
        hog.wait()
