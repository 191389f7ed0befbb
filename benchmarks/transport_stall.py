#!/usr/bin/env python3
# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
How long a publish blocks after a subscriber is SIGKILLed, per Fast DDS transport setup.

The live stack's pattern: a reliable publisher (a controller's ``pump_command``, a plant's
``joint_states``) with a best-effort subscriber in another process (``sim_plant``, a
controller) that dies.  For each setup a worker process publishes a JointState at 100 Hz,
timing every ``publish()`` call; per trial it starts a subscriber process, waits until
samples flow, SIGKILLs it and keeps publishing for ``--after`` s.  Reported per setup: the
longest single publish after the kill (Fast DDS waits for a dead shared-memory reader
once its port's ring fills), p50 / p95 / max over the trials, and how many trials
had one over 50 ms, with the same figures before the kill as the baseline of the same run.

Setups: ``default`` (the LOCALHOST range: rmw_fastrtps gives every participant shared memory
and UDP on loopback, whatever a profile or ``FASTDDS_BUILTIN_TRANSPORTS`` say) and ``udp``
(the gripper's UDP-only profile, ``config/fastdds.xml``, with the SUBNET range, inside a private
network namespace whose only interface is loopback; needs root).  The worker reports whether
it mapped a shared-memory port, so each row says which transport it measured.

    python benchmarks/transport_stall.py --kills 50
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import time
from typing import List

from netns import (check_private_network, IN_PRIVATE_NETWORK, maps_shared_memory_ports,
                   private_network_command, udp_only_environment)

SETUPS = ('default', 'udp')
"""The setups: the LOCALHOST range, and the UDP-only profile in a private network."""

TOPIC = '/stall_probe/joint_states'


def subscriber() -> None:
    """Subscribe (best effort, as the nodes' sensor streams) until killed."""
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('stall_subscriber')
    node.create_subscription(JointState, TOPIC, lambda m: None, qos_profile_sensor_data)
    print('ready', flush=True)
    rclpy.spin(node)


def worker(kills: int, after: float) -> None:
    """Publish at 100 Hz, kill a fresh subscriber per trial; print one line per trial."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('stall_publisher')
    pub = node.create_publisher(JointState, TOPIC,
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    msg = JointState(name=['left_finger_joint', 'right_finger_joint'], position=[0.1, 0.2])

    def publish_for(seconds: float) -> float:
        """Publish at 100 Hz for ``seconds``; return the longest publish() call, s."""
        longest = 0.0
        end = time.monotonic() + seconds
        next_time = time.monotonic()
        while time.monotonic() < end:
            msg.header.stamp = node.get_clock().now().to_msg()
            start = time.perf_counter()
            pub.publish(msg)
            longest = max(longest, time.perf_counter() - start)
            next_time += 0.01
            time.sleep(max(0.0, next_time - time.monotonic()))
        return longest

    for k in range(kills):
        sub = subprocess.Popen([sys.executable, __file__, '--subscriber'],
                               stdout=subprocess.PIPE, text=True)
        sub.stdout.readline()
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            publish_for(0.05)
        before = publish_for(0.5)          # samples flow to the live subscriber
        sub.send_signal(signal.SIGKILL)
        sub.wait()
        blocked = publish_for(after)
        print(f'trial {k + 1} before {before:.6f} after {blocked:.6f} shared_memory '
              f'{int(maps_shared_memory_ports(os.getpid()))}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def spread(values: List[float]) -> str:
    """Return 'p50 / p95 / max' of ``values`` in ms."""
    ordered = sorted(values)
    p95 = ordered[min(len(ordered) - 1, int(round(0.95 * (len(ordered) - 1))))]
    return (f'{1e3 * statistics.median(ordered):7.1f} / {1e3 * p95:7.1f} / '
            f'{1e3 * ordered[-1]:7.1f} ms')


def main() -> int:
    """Run every setup and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--kills', type=int, default=50, help='trials per setup (default 50)')
    parser.add_argument('--after', type=float, default=7.0,
                        help='s of publishing after each kill (default 7: past the 5.1 s a '
                        "dead reader's 512-descriptor shared-memory port takes to fill at "
                        '100 Hz)')
    parser.add_argument('--setups', nargs='+', default=list(SETUPS), choices=list(SETUPS))
    parser.add_argument('--subscriber', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--worker', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument(IN_PRIVATE_NETWORK, action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.in_private_network:
        check_private_network()
    if args.subscriber:
        subscriber()
        return 0
    if args.worker:
        worker(args.kills, args.after)
        return 0
    rows = []
    for name in args.setups:
        env = dict(os.environ)
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        env.setdefault('ROS_DOMAIN_ID', str(90 + os.getpid() % 10))
        argv = [str(Path(__file__).resolve()), '--worker', '--kills', str(args.kills),
                '--after', str(args.after)]
        command = [sys.executable, *argv]
        if name == 'udp':
            env.update(udp_only_environment())
            command = private_network_command(argv)
        before: List[float] = []
        after: List[float] = []
        shared_memory = 0
        proc = subprocess.Popen(command, stdout=subprocess.PIPE, text=True, env=env)
        for line in proc.stdout:
            words = line.split()
            if words[:1] == ['trial']:
                before.append(float(words[3]))
                after.append(float(words[5]))
                shared_memory += int(words[7])
                print(f'{name}: {line.strip()}', file=sys.stderr, flush=True)
        if proc.wait() != 0 or not after:
            print(f'{name}: the worker failed', file=sys.stderr)
            return 1
        rows.append((name, before, after, shared_memory))
    print(f'longest publish() per trial, p50 / p95 / max ({args.kills} SIGKILLs of a '
          'subscriber per setup)')
    print(f'{"setup":8s} {"before the kill":>30s} {"after the kill":>30s} {"trials > 50 ms":>15s}'
          f' {"shared memory mapped":>21s}')
    for name, before, after, shared_memory in rows:
        over = sum(1 for a in after if a > 0.05)
        print(f'{name:8s} {spread(before):>30s} {spread(after):>30s} {over:>9d} of {len(after)}'
              f' {shared_memory:>12d} of {len(after)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
