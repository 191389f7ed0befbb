# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
``bringup``: start the whole gripper under one namespace.

``sim_plant`` (``--sim``, the default) or ``sensor_driver`` (``--hardware``,
with ``config/hardware.yaml`` and ``--port``), one ``controller`` per finger
and the ``coordinator``, all from the chosen design preset: as separate
processes, or with ``--composed`` as the nodes of one ``gripper_container``
process (same node names, topics and parameters).  Ctrl-C (or
SIGTERM) shuts them all down cleanly; if one dies, the others are stopped and
bringup exits non-zero.  It watches the coordinator's public ``state`` (as an
arm program would) and prints ``gripper ready`` when it first reads IDLE; if
the gripper is not ready within ``--ready-timeout`` it stops everything and
exits 1.  ``launch/gripper.launch.py`` mirrors it for a full ROS 2 install.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Callable, Dict, List, Optional, Sequence

from spa_gripper.core.errors import ConfigError
from spa_gripper.core.model.presets import check_prefix, config_dir, DESIGN_NAMES
from spa_gripper.core.sim.objects import FINGER_SPACING, OBJECTS


def _executable(name: str) -> str:
    here = Path(sys.argv[0]).resolve().parent
    candidate = here / name
    return str(candidate) if candidate.is_file() else name


def commands(sim: bool, design: str, port: str, namespace: str, seed: int,
             obj: str = '', offset: float = 0.0, params_files: Sequence[str] = (),
             control: bool = True, autostart: bool = True,
             prefix: str = '') -> Dict[str, List[str]]:
    """
    Return the command line of every process, by label.

    ``params_files`` (e.g. what ``identify`` wrote) go to every node after the
    preset; ``control=False`` starts only the plant or the driver (for ``record``);
    ``autostart=False`` leaves the (managed) sensor_driver unconfigured for a lifecycle
    manager; ``prefix`` starts every joint and frame name (two grippers on one robot).
    """
    naming = ['-p', f'prefix:={prefix}'] if prefix else []
    common = ['-r', f'__ns:={namespace}', '-p', f'design_preset:={design}', *naming]
    for path in params_files:
        common += ['--params-file', str(path)]
    out: Dict[str, List[str]] = {}
    if sim:
        out['sim_plant'] = [_executable('sim_plant'), '--ros-args', *common,
                            '-p', f'seed:={seed}']
        if obj:
            out['sim_plant'] += ['-p', f'object:={obj}', '-p', f'object_offset:={offset:.6f}']
    else:
        out['sensor_driver'] = [_executable('sensor_driver'), '--ros-args',
                                '-r', f'__ns:={namespace}', '--params-file',
                                str(config_dir() / 'hardware.yaml'), '-p', f'port:={port}',
                                *naming]
        if not autostart:
            out['sensor_driver'] += ['-p', 'autostart:=false']
    if not control:
        return out
    for finger in ('left', 'right'):
        out[f'controller_{finger}'] = [_executable('controller'), '--ros-args', *common,
                                       '-p', f'finger:={finger}', '-r',
                                       f'__node:=controller_{finger}']
    out['coordinator'] = [_executable('coordinator'), '--ros-args', *common]
    return out


def stop_processes(procs: Dict[str, subprocess.Popen], timeout: float = 10.0,
                   on_kill: Optional[Callable[[str], None]] = None) -> None:
    """
    Stop every process: SIGINT, up to ``timeout`` s in total, then SIGKILL what is left.

    ``on_kill`` is told the label of each process that had to be killed.
    """
    for proc in procs.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for label, proc in procs.items():
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            if on_kill is not None:
                on_kill(label)
            proc.kill()
            proc.wait()


def add_stack_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments that say which gripper to run (bringup and gripper_container)."""
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument('--sim', dest='sim', action='store_true', default=True,
                      help='simulated gripper (default)')
    mode.add_argument('--hardware', dest='sim', action='store_false',
                      help='the real rig through sensor_driver')
    parser.add_argument('--design', default='design1', choices=DESIGN_NAMES,
                        help='finger design preset (config/<design>.yaml; default design1)')
    parser.add_argument('--port', default='/dev/ttyACM0', help='serial port (hardware)')
    parser.add_argument('--namespace', default='/spa_gripper',
                        help='namespace of every node, topic and service (default '
                        '/spa_gripper; a relative name such as g1 means /g1)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the simulated fingers')
    parser.add_argument('--prefix', default='',
                        help='prefix of every joint and frame name, as the robot description '
                        'gives it (e.g. left_ for <prefix>left_finger_joint; default none)')
    parser.add_argument('--object', default='', choices=[''] + sorted(OBJECTS),
                        metavar='{' + ','.join(sorted(OBJECTS)) + '}',
                        help='simulated object between the fingers (default: none)')
    parser.add_argument('--object-offset', type=float, default=0.0,
                        help='object offset toward the right finger, m (sim)')
    parser.add_argument('--params-file', action='append', default=[],
                        help='ros__parameters file for every node, after the preset '
                        '(repeatable), e.g. the output of identify')
    parser.add_argument('--no-control', dest='control', action='store_false',
                        help='start only sim_plant or sensor_driver (to run record)')
    parser.add_argument('--lifecycle-manager', dest='autostart', action='store_false',
                        help='leave the managed sensor_driver unconfigured, for a lifecycle '
                        'manager to configure and activate (hardware; default: it configures '
                        'and activates itself)')


def check_stack_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse (``parser.error``) what :func:`add_stack_arguments` parsed but cannot run."""
    for path in args.params_file:
        if not Path(path).is_file():
            parser.error(f'--params-file {path}: no such file')
    if not args.namespace.startswith('/'):
        args.namespace = '/' + args.namespace   # the launch file's form, g1, means /g1
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace
    try:   # the root alone is no gripper's namespace
        valid = bool(args.namespace.rstrip('/')) and validate_namespace(
            args.namespace.rstrip('/'))
    except InvalidNamespaceException:
        valid = False
    if not valid:
        parser.error(f'--namespace {args.namespace!r}: not a ROS namespace (names of letters, '
                     'digits and _ separated by /, each not starting with a digit)')
    args.namespace = args.namespace.rstrip('/')
    try:
        check_prefix(args.prefix)
    except ConfigError as err:
        parser.error(f'--prefix: {err}')
    if args.object:
        half_room = FINGER_SPACING / 2.0 - OBJECTS[args.object].width / 2.0
        if not abs(args.object_offset) < half_room:
            parser.error(f'--object-offset {args.object_offset}: the {args.object} fits between '
                         f'the fingers only within +-{half_room:.4f} m of the centre')
    elif args.object_offset:
        parser.error('--object-offset needs --object')


def stack_commands(args: argparse.Namespace) -> Dict[str, List[str]]:
    """:func:`commands` for what :func:`add_stack_arguments` parsed."""
    return commands(args.sim, args.design, args.port, args.namespace, args.seed, args.object,
                    args.object_offset, args.params_file, args.control, args.autostart,
                    args.prefix)


def stack_argv(args: argparse.Namespace) -> List[str]:
    """Return the command-line form of what :func:`add_stack_arguments` parsed."""
    argv = ['--sim' if args.sim else '--hardware', '--design', args.design, '--port', args.port,
            '--namespace', args.namespace, '--seed', str(args.seed), '--prefix', args.prefix]
    if args.object:
        argv += ['--object', args.object, '--object-offset', repr(args.object_offset)]
    for path in args.params_file:
        argv += ['--params-file', str(Path(path).resolve())]
    if not args.control:
        argv.append('--no-control')
    if not args.autostart:
        argv.append('--lifecycle-manager')
    return argv


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``bringup``."""
    parser = argparse.ArgumentParser(prog='bringup', description=__doc__.strip().splitlines()[0])
    add_stack_arguments(parser)
    parser.add_argument('--composed', action='store_true',
                        help='every node in one gripper_container process, on one executor '
                        '(same names, topics and parameters; cheaper, and one DDS participant)')
    parser.add_argument('--nice', type=int, default=-10,
                        help='niceness of the gripper processes (default -10: the control path '
                        'before the rest of the machine; needs root or CAP_SYS_NICE, else 0 '
                        'with a note; 0 leaves them as they are)')
    parser.add_argument('--realtime', type=int, default=0, metavar='PRIORITY',
                        help='run the gripper processes under SCHED_FIFO at this priority '
                        '(1-99; needs root or CAP_SYS_NICE and an RLIMIT_RTPRIO that allows it, '
                        'else a note and the default scheduler; default 0: off)')
    parser.add_argument('--ready-timeout', type=float, default=60.0,
                        help='s to wait for the public ready state (IDLE) before giving up '
                        '(0: do not watch)')
    args = parser.parse_args(argv)
    check_stack_arguments(parser, args)
    if not args.ready_timeout >= 0.0:
        parser.error('--ready-timeout must be >= 0')
    if not -20 <= args.nice <= 19:
        parser.error('--nice must lie in [-20, 19]')
    if not 0 <= args.realtime <= 99:
        parser.error('--realtime must lie in [0, 99] (0: off)')
    nice = usable_niceness(args.nice)
    realtime = usable_realtime(args.realtime)
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    # config/fastdds.xml: UDP only (a first send to a new reader over shared memory can sleep
    # 333 ms in the sending thread; under LOCALHOST rmw_fastrtps adds shared memory, and the
    # profile's UDP default locator keeps it unused), and new participants announced for 2 s,
    # then every 1 s.
    profile = config_dir() / 'fastdds.xml'
    if profile.is_file():
        env.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(profile))
        os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(profile))  # the watcher
    procs: Dict[str, subprocess.Popen] = {}
    stopping = {'flag': False}

    def on_signal(signum, frame) -> None:
        stopping['flag'] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    code = 0
    watcher = None
    try:
        started = time.monotonic()
        plan = ({'gripper_container': [_executable('gripper_container'), *stack_argv(args)]}
                if args.composed else stack_commands(args))
        for label, cmd in plan.items():
            procs[label] = subprocess.Popen(
                cmd, env=env, start_new_session=True,
                preexec_fn=(lambda: _schedule(nice, realtime)) if nice or realtime else None)
            print(f'[bringup] started {label} (pid {procs[label].pid}, nice {nice:+d}'
                  f'{f", SCHED_FIFO {realtime}" if realtime else ""})', flush=True)
        if args.control and args.ready_timeout > 0.0:
            watcher = StateWatcher(args.namespace)
        ready = False
        while not stopping['flag']:
            dead = [(k, p.returncode) for k, p in procs.items() if p.poll() is not None]
            if dead:
                label, rc = dead[0]
                print(f'[bringup] {label} exited with {rc}: stopping the gripper',
                      file=sys.stderr, flush=True)
                code = 1
                break
            if watcher is None:
                time.sleep(0.1)
                continue
            watcher.spin(0.1)
            elapsed = time.monotonic() - started
            if not ready and watcher.state == 'IDLE':
                ready = True
                print(f'[bringup] gripper ready: state IDLE {elapsed:.1f} s after start',
                      flush=True)
            elif not ready and elapsed > args.ready_timeout:
                print(f'[bringup] the gripper is not ready after {args.ready_timeout:g} s '
                      f'(state {watcher.state or "never published"}); see the coordinator\'s '
                      'log above: stopping the gripper', file=sys.stderr, flush=True)
                code = 1
                break
    finally:
        # Stopping now: later signals (a second Ctrl-C, launch's own SIGINT) change nothing,
        # also while the interpreter finalizes.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if watcher is not None:
            watcher.close()
        stop_processes(procs, on_kill=lambda label: print(
            f'[bringup] {label} did not stop: killing it', file=sys.stderr))
        print('[bringup] all processes stopped', flush=True)
    return code


def usable_niceness(wanted: int) -> int:
    """
    Return ``wanted`` if this process may give its children that niceness, else 0.

    A negative niceness (a higher priority than the arm PC's other work: drivers,
    planning, perception) needs root or CAP_SYS_NICE; without it bringup says so
    and runs the gripper at the default priority.
    """
    if wanted >= 0:
        return wanted
    current = os.getpriority(os.PRIO_PROCESS, 0)
    try:
        os.setpriority(os.PRIO_PROCESS, 0, wanted)
    except PermissionError:
        print(f'[bringup] may not raise the priority to nice {wanted} (needs root or '
              'CAP_SYS_NICE): the gripper runs at nice 0, and a busy machine can stall it',
              file=sys.stderr, flush=True)
        return 0
    os.setpriority(os.PRIO_PROCESS, 0, current)
    return wanted


def usable_realtime(priority: int) -> int:
    """
    Return ``priority`` if this process may run its children under SCHED_FIFO at it, else 0.

    Real-time scheduling puts the control path before every normal process (a busy
    arm PC cannot delay a control step); it needs root or CAP_SYS_NICE and an
    RLIMIT_RTPRIO that allows the priority (containers often forbid it).  The nodes
    never busy-wait (every wait has a timeout), so they cannot starve the machine.
    """
    if priority <= 0:
        return 0
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as err:
        print(f'[bringup] may not use SCHED_FIFO {priority} ({err}; needs root or '
              'CAP_SYS_NICE and RLIMIT_RTPRIO): the gripper runs under the default scheduler',
              file=sys.stderr, flush=True)
        return 0
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return priority


def _schedule(nice: int, realtime: int) -> None:
    """In a child before exec: its niceness and, if asked, SCHED_FIFO."""
    if nice:
        os.setpriority(os.PRIO_PROCESS, 0, nice)
    if realtime:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(realtime))


class StateWatcher:
    """The coordinator's ``state`` as an arm program reads it (its own rclpy context)."""

    def __init__(self, namespace: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from spa_gripper.nodes.common import LATCHED
        from std_msgs.msg import String

        self._rclpy = rclpy
        self.context = rclpy.Context()
        # bringup handles SIGINT itself (it stops the children): no rclpy handler.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('bringup_watch', context=self.context)
        self.state = ''
        self.node.create_subscription(String, f'{namespace.rstrip("/")}/state',
                                      self._on_state, LATCHED)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_state(self, msg) -> None:
        if msg.data != self.state:
            self.state = msg.data

    def spin(self, timeout: float) -> None:
        """Handle what arrived, waiting up to ``timeout`` s."""
        self.executor.spin_once(timeout_sec=timeout)

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


if __name__ == '__main__':
    sys.exit(main())
