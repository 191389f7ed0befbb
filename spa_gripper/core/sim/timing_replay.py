# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
A live run's timing, recorded and replayed in the core simulation.

``sim_plant`` (parameter ``timing_log``) records when, in plant time, it took each sample and
when each pump command arrived, with the sample that command followed.  :func:`replay`
drives the core plant and controllers on that schedule: samples at the recorded times, each
command applied when its live twin arrived.  What the live loop adds to the in-process one
(DDS, executors, a shared machine) is then only its timing, and a replay that reproduces the
live settling says the simulation explains the live run; one that does not points at
something else.  (Replaying Design 4's live runs found the plant's sub-step rounding and the
setpoint planning that held commands: ``benchmarks/README.md``.)

The log is a CSV: a ``# epoch_monotonic=<s>`` line (the monotonic time of plant time 0 in
the ``sim_plant`` process), a header, and one row per event: ``sample,,<t>,,`` or
``command,<finger>,<t>,<rad/s>,<t of the sample before>``.  It needs numpy only.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
import heapq
import math
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from spa_gripper.core.sim.closed_loop import Trace
from spa_gripper.core.sim.plant import GripperPlant

HEADER = ('event', 'finger', 'plant_time_s', 'command_rad_s', 'after_sample_s')


@dataclass
class TimingLog:
    """
    A live run's schedule.

    Attributes
    ----------
    epoch : float
        Monotonic time of plant time 0 in the recording process, s.
    samples : numpy.ndarray
        Plant times of the samples, s, increasing.
    arrivals : dict
        Finger to ``{sample time: (arrival time, command)}`` (plant time s, rad/s): the
        first command that arrived after that sample.

    """

    epoch: float
    samples: np.ndarray
    arrivals: Dict[str, Dict[float, Tuple[float, float]]] = field(default_factory=dict)

    def _arrival(self, finger: str, sample: float) -> Optional[Tuple[float, float]]:
        return self.arrivals.get(finger, {}).get(_key(sample))

    def latency(self, finger: str, sample: float) -> Optional[float]:
        """Return how long after ``sample`` (s) its command arrived, s (None: none came)."""
        found = self._arrival(finger, sample)
        return None if found is None else found[0] - sample

    def command(self, finger: str, sample: float) -> float:
        """Return the live command that followed ``sample``, rad/s (nan: none came)."""
        found = self._arrival(finger, sample)
        return math.nan if found is None else found[1]


def _key(t: float) -> float:
    return round(t, 9)


def write_timing_log(path: Path, epoch: float,
                     events: Iterable[Tuple[str, str, float, float, float]]) -> None:
    """
    Write events ``(event, finger, plant time, command, after sample)`` as a timing log.

    Parameters
    ----------
    path : Path
        File to write.
    epoch : float
        Monotonic time of plant time 0, s.
    events : iterable
        ``('sample', '', t, nan, nan)`` and ``('command', finger, t, value, sample_t)``.

    """
    with open(path, 'w', newline='') as out:
        out.write(f'# epoch_monotonic={epoch!r}\n')
        writer = csv.writer(out)
        writer.writerow(HEADER)
        for event, finger, t, value, after in events:
            writer.writerow((event, finger, repr(t), '' if math.isnan(value) else repr(value),
                             '' if math.isnan(after) else repr(after)))


def read_timing_log(path: Path) -> TimingLog:
    """
    Read a timing log written by :func:`write_timing_log`.

    Raises
    ------
    ValueError
        If the file is not a timing log (no epoch line or header, a malformed row).

    """
    with open(path, newline='') as src:
        first = src.readline().strip()
        if not first.startswith('# epoch_monotonic='):
            raise ValueError(f'{path}: not a timing log (no epoch line)')
        epoch = float(first.partition('=')[2])
        reader = csv.reader(src)
        if tuple(next(reader, ())) != HEADER:
            raise ValueError(f'{path}: not a timing log (header)')
        samples: List[float] = []
        arrivals: Dict[str, Dict[float, Tuple[float, float]]] = {}
        for row in reader:
            if len(row) != len(HEADER):
                raise ValueError(f'{path}: malformed row {row}')
            event, finger, t = row[0], row[1], float(row[2])
            if event == 'sample':
                samples.append(t)
            elif event == 'command' and row[4]:
                arrivals.setdefault(finger, {}).setdefault(_key(float(row[4])),
                                                           (t, float(row[3])))
            elif event != 'command':
                raise ValueError(f'{path}: unknown event {event!r}')
    return TimingLog(epoch, np.array(samples), arrivals)


def replay(plant: GripperPlant, controllers: Mapping[str, object], log: TimingLog,
           setpoints: Sequence[Tuple[float, float]], until: float = math.inf
           ) -> Dict[str, Trace]:
    """
    Drive ``controllers`` on ``plant`` at the logged sample and command times.

    Each logged sample is taken at its time; each finger's command for it is applied when
    the live one arrived, and the controller is told how late that was (``late``, as the
    node tells it).  A sample whose command never came (the live controller skipped or
    merged it) leaves the last command applied.

    Parameters
    ----------
    plant : GripperPlant
        The truth, at plant time 0 (the same seed as the live run's).
    controllers : mapping
        Finger name to a controller with ``set_setpoint`` and ``step(..., late=)``.
    log : TimingLog
        The live schedule.
    setpoints : sequence of (plant time s, angle rad)
        When each setpoint reached the controllers; given at the first sample from then.
    until : float
        Plant time to stop at, s.

    Returns
    -------
    dict
        Finger name to its :class:`~spa_gripper.core.sim.closed_loop.Trace` (one row per
        logged sample).

    """
    names = list(controllers)
    idx = [plant.index(name) for name in names]
    pending = sorted(setpoints)
    rows: Dict[str, List[Tuple[float, ...]]] = {name: [] for name in names}
    due: List[Tuple[float, int, str, float]] = []   # (arrival, order, finger, command) heap
    order = 0
    current = math.nan

    def apply_until(t: float) -> None:
        # Commands in the order they arrived, each at its time (one later than the next
        # sample, live a queued callback, lands after it).
        while due and due[0][0] <= t:
            arrival, _, name, command = heapq.heappop(due)
            if arrival > plant.time:
                plant.advance(arrival - plant.time)
            plant.set_command(name, command)
        if t > plant.time:
            plant.advance(t - plant.time)

    for sample in log.samples:
        if sample > until:
            break
        apply_until(sample)
        while pending and pending[0][0] <= sample:
            current = pending.pop(0)[1]
            for c in controllers.values():
                c.set_setpoint(current, sample)
        meas = plant.measure()
        for name, i in zip(names, idx):
            latency = log.latency(name, sample)
            late = 0.0 if latency is None else latency
            command = controllers[name].step(meas[i].theta, meas[i].pressure, sample, late=late)
            finger = plant.fingers[i]
            rows[name].append((sample, finger.state.theta, meas[i].theta, finger.pressure,
                               command, current))
            if latency is not None:
                heapq.heappush(due, (sample + latency, order, name, float(command)))
                order += 1
    return {name: Trace(*np.array(rows[name], dtype=float).reshape(-1, 6).T) for name in names}
