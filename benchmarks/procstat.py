# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""CPU time and resident memory of a process, from /proc (the benchmarks' shared helpers)."""

import os
from pathlib import Path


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
