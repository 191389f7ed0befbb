# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Start-up: from ``bringup`` to the public ready state, over many starts.

Each start runs ``bringup`` (simulated gripper, design1) on a DDS domain of its own and
takes the time from the process start to bringup's ``gripper ready: state IDLE`` line
(bringup prints it when it reads IDLE on the public ``state`` topic, as an arm program
would); then SIGINT and the next start.  Side by side in one run: the baseline with the
gain cache off (``SPA_GRIPPER_CACHE_DIR=off``: every controller designs its gains and runs
the robust check, importing python-control) and starts with the cache on (the first of
those fills it), then as many composed starts (``bringup --composed``, one process, one
DDS participant; cache on).  Target (issue 16): p95 <= 2 s on an idle machine over 20 starts.

Usage: python benchmarks/startup.py [--starts 20] [--baseline 5]
"""

import argparse
import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import time
from typing import List, Optional

import numpy as np
from spa_gripper.tools.bringup import stop_processes

READY = re.compile(r'gripper ready: state IDLE ([\d.]+) s after start')


FAST_DDS_DEFAULTS = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="fast_dds_defaults" is_default_profile="true">
    <rtps><builtin><discovery_config>
      <initialAnnouncements><count>5</count>
        <period><sec>0</sec><nanosec>100000000</nanosec></period></initialAnnouncements>
      <leaseAnnouncement><sec>3</sec><nanosec>0</nanosec></leaseAnnouncement>
      <leaseDuration><sec>20</sec><nanosec>0</nanosec></leaseDuration>
    </discovery_config></builtin></rtps>
  </participant>
</profiles>
"""
"""Fast DDS's own discovery defaults, for the "before" baseline."""


def one_start(domain: int, cache: str, log: Path, profile: Optional[Path] = None,
              timeout: float = 60.0, composed: bool = False) -> Optional[float]:
    """Start bringup once; return seconds from the process start to its ready line."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', SPA_GRIPPER_CACHE_DIR=cache)
    env.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)   # bringup's own choice, unless:
    if profile is not None:
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
    with open(log, 'w') as out:
        started = time.monotonic()
        proc = subprocess.Popen(['bringup', *(['--composed'] if composed else [])], env=env,
                                stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
        ready = None
        while time.monotonic() - started < timeout and proc.poll() is None:
            if READY.search(log.read_text()):
                ready = time.monotonic() - started
                break
            time.sleep(0.01)
        stop_processes({'bringup': proc}, timeout=20.0)
    return ready


def run(label: str, count: int, cache: str, first_domain: int, logs: Path,
        profile: Optional[Path] = None, composed: bool = False) -> List[float]:
    times = []
    for k in range(count):
        t = one_start(first_domain + k, cache, logs / f'{label.replace(" ", "_")}_{k}.log',
                      profile, composed=composed)
        times.append(float('nan') if t is None else t)
        sys.stderr.write(f'\r{label}: {k + 1}/{count}, last {times[-1]:.2f} s   ')
        sys.stderr.flush()
    sys.stderr.write('\n')
    return times


def describe(label: str, times: List[float]) -> str:
    arr = np.array([t for t in times if np.isfinite(t)])
    failed = len(times) - arr.size
    if not arr.size:
        return f'{label:<32} no start became ready'
    return (f'{label:<32} n={len(times):2d}  p50 {np.percentile(arr, 50):5.2f} s  p95 '
            f'{np.percentile(arr, 95):5.2f} s  max {arr.max():5.2f} s' +
            (f'  ({failed} never ready)' if failed else ''))


def main() -> int:
    """Run the starts and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--starts', type=int, default=20, help='starts with the cache on')
    parser.add_argument('--baseline', type=int, default=5, help='starts with the cache off')
    args = parser.parse_args()
    logs = Path(tempfile.mkdtemp(prefix='startup_'))
    cache = tempfile.mkdtemp(prefix='startup_cache_')
    base = int(os.environ.get('ROS_DOMAIN_ID', '150'))
    defaults = logs / 'fast_dds_defaults.xml'
    defaults.write_text(FAST_DDS_DEFAULTS)
    before = run('before', args.baseline, 'off', 1 + base % 30, logs, defaults)
    baseline = run('cache off', args.baseline, 'off', 31 + base % 30, logs)
    cached = run('cache on', args.starts, cache, 61 + base % 30, logs)
    composed = run('composed, cache on', args.starts, cache, 91 + base % 30, logs,
                   composed=True)
    print(f'bringup -> "gripper ready" (public state IDLE), design1, simulated; logs in {logs}')
    print(describe('before (no cache, DDS defaults)', before))
    print(describe('cache off (baseline)', baseline))
    print(describe('cache on, first (fills it)', cached[:1]))
    print(describe('cache on, the rest', cached[1:]))
    print(describe('composed, cache on', composed))
    warm = np.array([t for t in cached[1:] if np.isfinite(t)])
    if warm.size:
        p95 = float(np.percentile(warm, 95))
        print(f'target p95 <= 2 s, separate processes: {p95:.2f} s '
              f'{"met" if p95 <= 2.0 else "MISSED"}; '
              f'p50 before / cached = {np.nanmedian(before) / np.median(warm):.2f}, '
              f'cache off / cached = {np.nanmedian(baseline) / np.median(warm):.2f}')
    one = np.array([t for t in composed if np.isfinite(t)])
    if one.size:
        p95 = float(np.percentile(one, 95))
        print(f'target p95 <= 2 s, composed: {p95:.2f} s {"met" if p95 <= 2.0 else "MISSED"}'
              f' ({len(composed) - one.size} never ready); p50 separate / composed = '
              f'{np.median(warm) / np.median(one):.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
