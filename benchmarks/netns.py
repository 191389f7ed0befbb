# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The UDP-only transport measured without letting any traffic leave the machine.

Jazzy's rmw_fastrtps gives every participant its own UDP + shared-memory pair when
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, whatever the Fast DDS profile says, so the
gripper's UDP-only profile (``config/fastdds.xml``) applies only with another range.  These
helpers run a benchmark again inside a private network namespace (``unshare --net``, root
or CAP_SYS_ADMIN): its only interface is loopback, so the SUBNET range's discovery cannot
reach any other host.
"""

import argparse
import os
from pathlib import Path
import subprocess
import sys
from typing import Dict, List, Optional, Sequence

from spa_gripper.tools.bringup import config_dir

IN_PRIVATE_NETWORK = '--in-private-network'
"""Flag a re-run script gets once it runs inside the namespace."""

_SETUP = 'ip link set lo up && ip link set lo multicast on && exec "$0" "$@"'


def private_network_command(argv: Sequence[str]) -> List[str]:
    """Return the command that runs ``python argv...`` in a new network namespace."""
    return ['unshare', '--net', 'sh', '-c', _SETUP, sys.executable, *argv, IN_PRIVATE_NETWORK]


def udp_only_environment() -> Dict[str, str]:
    """Return the environment of the UDP-only setup (meant for inside the namespace)."""
    profile = config_dir() / 'fastdds.xml'
    if not profile.is_file():
        sys.exit(f'no {profile}: run scripts/setup.sh')
    return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
            'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile)}


def check_private_network() -> None:
    """Exit unless loopback is this process's only network interface."""
    lines = Path('/proc/net/dev').read_text().splitlines()[2:]
    interfaces = sorted(line.split(':')[0].strip() for line in lines)
    if interfaces != ['lo']:
        sys.exit(f'refusing the SUBNET range outside a private network: interfaces {interfaces}')


def maps_shared_memory_ports(pid: int) -> bool:
    """Return whether process ``pid`` maps a Fast DDS shared-memory port (/dev/shm)."""
    try:
        return 'fastrtps_port' in Path(f'/proc/{pid}/maps').read_text()
    except OSError:
        return False


def add_transport_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--transport localhost|udp`` (and the flag of the re-run) to a benchmark's parser."""
    parser.add_argument('--transport', choices=('localhost', 'udp'), default='localhost',
                        help='localhost: the LOCALHOST range (rmw adds shared memory); udp: '
                        'the UDP-only profile, in a private network namespace (root)')
    parser.add_argument(IN_PRIVATE_NETWORK, action='store_true', help=argparse.SUPPRESS)


def enter_transport(args: argparse.Namespace) -> Optional[int]:
    """
    Act on ``--transport``: return the exit code of the re-run in the namespace, or None.

    None means: go on here (the LOCALHOST range, or already inside the private network,
    which is then checked).
    """
    if args.transport == 'udp' and not args.in_private_network:
        return subprocess.call(private_network_command(sys.argv),
                               env=dict(os.environ, **udp_only_environment()))
    if args.in_private_network:
        check_private_network()
    return None
