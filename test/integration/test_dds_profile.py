# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""The shipped Fast DDS profile: it parses, and it keeps a participant off shared memory."""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[2]
PROFILE = REPO / 'config' / 'fastdds.xml'

PROBE = """
import time, rclpy
rclpy.init()
node = rclpy.create_node('profile_probe')
time.sleep(0.3)
maps = open('/proc/self/maps').read()
print('shared_memory', int('fastrtps_port' in maps))
"""
"""A participant that reports whether it mapped a Fast DDS shared-memory port."""


def _probe(env: dict, private_network: bool = False) -> subprocess.CompletedProcess:
    command = [sys.executable, '-c', PROBE]
    if private_network:
        # Only loopback exists in a new network namespace: the SUBNET range cannot leave it.
        setup = ('ip link set lo up && '
                 'test "$(tail -n +3 /proc/net/dev | cut -d: -f1 | tr -d \' \')" = lo && '
                 'exec "$0" "$@"')
        command = ['unshare', '--net', 'sh', '-c', setup, *command]
    env = {**os.environ, 'FASTRTPS_DEFAULT_PROFILES_FILE': str(PROFILE), **env}
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=60)


def test_the_profile_parses_without_an_xml_error():
    # A malformed profile is only logged, and Fast DDS then runs on its defaults.
    done = _probe({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    assert done.returncode == 0, done.stderr
    assert 'XMLPARSER' not in done.stderr, done.stderr


def test_under_localhost_the_default_locator_keeps_a_participant_off_shared_memory(tmp_path):
    # Jazzy's rmw_fastrtps adds shared memory under LOCALHOST whatever the profile's
    # transports say; the profile's UDP default unicast locator is what keeps a participant
    # from listening on it (docs/arm_integration.md, "LOCALHOST").
    done = _probe({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    assert 'shared_memory 0' in done.stdout, done.stdout + done.stderr
    text = PROFILE.read_text()
    start, end = text.index('<defaultUnicastLocatorList>'), \
        text.index('</defaultUnicastLocatorList>') + len('</defaultUnicastLocatorList>')
    without = tmp_path / 'fastdds_without_locator.xml'
    without.write_text(text[:start] + text[end:])
    done = _probe({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                   'FASTRTPS_DEFAULT_PROFILES_FILE': str(without)})
    assert 'shared_memory 1' in done.stdout, done.stdout + done.stderr


@pytest.mark.skipif(shutil.which('unshare') is None or os.geteuid() != 0,
                    reason='a private network namespace needs unshare and root')
def test_the_profile_gives_a_participant_udp_only():
    done = _probe({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}, private_network=True)
    assert done.returncode == 0, done.stderr
    assert 'shared_memory 0' in done.stdout, done.stdout + done.stderr
