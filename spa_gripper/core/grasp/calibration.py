# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Each finger's static gain, measured on a free two-level calibration move.

The contact-force estimate ``F = k_tip L (k_s P - theta)`` (see
:mod:`spa_gripper.core.grasp.contact`) rests on each finger's static gain
``k_s``; a finger whose true gain is 15 % off the design's reads a held
strawberry's force 30-40 % off, because the deficit is a small difference of
two large angles.  A calibration bends both fingers, in sync, to two angles
(the *levels*) and holds each; once a level has settled, the least-squares fit
of ``theta = k_s y`` over a window is the finger's gain there, ``y`` being the
design's bending model with unit gain driven by the finger's measured pressure.
The plain ratio of mean angle to mean pressure was tried first: under position
control the pressure wanders by 20-25 % at 15 deg, and a slow finger (Design 2,
wn 1.1 rad/s) does not average that out in a second (levels 5-26 % apart on
free fingers, against 2-3 % with the model response).

A free linear finger shows one gain at both levels.  A finger that touched
something on the way shows a lower gain at the higher level (the object's
stiffness adds to the finger's: ``theta / P`` falls as the object is pressed),
and one held back by its bending deficit says so while it moves: then the
calibration is refused, with the reason, and the gains in use stay as they
were.  Learning from the approach of a grasp instead was tried and dropped: it
takes a soft object's first touch for a low gain.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import enum
import json
import math
import os
from pathlib import Path
import tempfile
from typing import Dict, Iterable, Optional, Tuple

from spa_gripper.core.model.finger import BendingModel
from spa_gripper.core.parameters import check_fields, param

MAX_RESPONSE_GAP = 0.1
"""s: a longer gap between samples restarts the model response at rest."""

RESPONSE_SUBSTEP = 0.002
"""s: integration step of the model response."""

__all__ = ['CalibrationConfig', 'CalibrationResult', 'CalibrationStep', 'GainCalibration',
           'load_gains', 'save_gains']


@dataclass(frozen=True)
class CalibrationConfig:
    """
    How a calibration moves and judges (angles in rad, times in s).

    Attributes
    ----------
    calibration_low_angle, calibration_high_angle : float
        The two levels the fingers are bent to and held at.
    calibration_settle : float
        Time at a level before its samples count (the controllers settle).
    calibration_window : float
        Time over which a level's angle and pressure are averaged.
    calibration_linearity : float
        Largest relative difference of a finger's gains at the two levels.
    calibration_gain_range : float
        A measured gain more than this fraction off the design's is refused.
    calibration_blocked_fraction : float
        While moving, a bending deficit over this fraction of the free bending (with
        the gain in use) means the finger is held back: refused at once.

    """

    calibration_low_angle: float = field(default=math.radians(15.0), metadata=param(
        'First level of the calibration move (below any object you grasp).', 'rad',
        math.radians(2.0), math.radians(90.0)))
    calibration_high_angle: float = field(default=math.radians(35.0), metadata=param(
        'Second level of the calibration move (above calibration_low_angle).', 'rad',
        math.radians(4.0), math.radians(120.0)))
    calibration_settle: float = field(default=0.6, metadata=param(
        'Time at a level before its samples count.', 's', 0.05, 10.0))
    calibration_window: float = field(default=1.0, metadata=param(
        "Time a level's angle and pressure are averaged over.", 's', 0.02, 10.0))
    calibration_linearity: float = field(default=0.06, metadata=param(
        "Largest relative difference of a finger's gains at the two levels (more: it "
        'touched something).', '', 0.005, 0.5))
    calibration_gain_range: float = field(default=0.5, metadata=param(
        "A measured gain more than this fraction off the design's is refused.", '', 0.05,
        0.9))
    calibration_blocked_fraction: float = field(default=0.45, metadata=param(
        'While moving, a bending deficit over this fraction of the free bending means the '
        'finger is held back (refused at once).', '', 0.05, 0.95))

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.calibration_low_angle < self.calibration_high_angle:
            raise ValueError('calibration_low_angle must be below calibration_high_angle')

    @property
    def levels(self) -> Tuple[float, float]:
        """Return the two calibration angles, rad."""
        return (self.calibration_low_angle, self.calibration_high_angle)


class CalibrationStep(enum.Enum):
    """What a calibration asks of the coordinator after one period."""

    WAIT = 'wait'
    """Keep the fingers where the current move takes them."""
    NEXT_LEVEL = 'next_level'
    """Plan the move to :attr:`GainCalibration.target`."""
    DONE = 'done'
    """The verdict is in :attr:`GainCalibration.result`: open the fingers."""


@dataclass(frozen=True)
class CalibrationResult:
    """
    A calibration's verdict.

    Attributes
    ----------
    gains : dict
        Each finger's measured static gain, rad/Pa (mean of its two levels).
    level_gains : dict
        Each finger's gain at each level, rad/Pa.
    refusal : str
        Why the gains were not taken ('' when they were).

    """

    gains: Dict[str, float]
    level_gains: Dict[str, Tuple[float, ...]]
    refusal: str = ''

    @property
    def accepted(self) -> bool:
        """Whether the gains may be used."""
        return not self.refusal

    def describe(self, nominal: float) -> str:
        """One line: each finger's gain against the design's ``nominal`` (rad/Pa)."""
        parts = [f'{f} {k * 1e6:.2f} urad/Pa ({100.0 * (k / nominal - 1.0):+.1f} %)'
                 for f, k in self.gains.items()]
        return ', '.join(parts)


class _UnitResponse:
    """
    The design's bending model with unit static gain, driven by a finger's measured pressure.

    ``y'' + 2 zeta wn y' + wn^2 y = wn^2 P`` (y in Pa).  A linear finger of gain ``k``
    follows ``theta = k y`` whatever the pressure does: a least-squares ``k`` over a
    window is not fooled by the pressure's wander under position control (a slow finger
    does not average it out in a second).
    """

    def __init__(self, model: BendingModel) -> None:
        self.model = model
        self.y = 0.0        # Pa: the pressure's static equivalent, filtered as the finger
        self.rate = 0.0     # Pa/s
        self.stamp: Optional[float] = None

    def update(self, t: float, pressure: float) -> None:
        m = self.model
        if self.stamp is None or not 0.0 < t - self.stamp <= MAX_RESPONSE_GAP:
            # The first sample, or after a gap: start at rest at this pressure.
            self.y, self.rate = pressure, 0.0
        else:
            steps = max(1, int(math.ceil((t - self.stamp) / RESPONSE_SUBSTEP)))
            dt = (t - self.stamp) / steps
            for _ in range(steps):   # semi-implicit Euler: stable, no energy drift
                acc = m.omega_n ** 2 * (pressure - self.y) - \
                    2.0 * m.damping_ratio * m.omega_n * self.rate
                self.rate += acc * dt
                self.y += self.rate * dt
        self.stamp = t


@dataclass
class _Level:
    """One finger's sums at one level for the least-squares gain ``theta = k y``."""

    theta_y: float = 0.0    # rad Pa
    y_y: float = 0.0        # Pa^2
    count: int = 0

    def add(self, theta: float, y: float) -> None:
        self.theta_y += theta * y
        self.y_y += y * y
        self.count += 1

    def gain(self) -> float:
        """Return the least-squares static gain of these samples, rad/Pa (nan without any)."""
        if self.count < 2 or not self.y_y > 0.0:
            return math.nan
        return self.theta_y / self.y_y


class GainCalibration:
    """
    One calibration run: which level, its samples, the verdict.

    Parameters
    ----------
    config : CalibrationConfig
        Levels, times and limits.
    model : BendingModel
        The design's nominal bending model (its static gain is the reference).
    fingers : iterable of str
        The fingers calibrated.

    """

    def __init__(self, config: CalibrationConfig, model: BendingModel,
                 fingers: Iterable[str]) -> None:
        self.config = config
        self.model = model
        self.nominal_gain = model.static_gain
        self.fingers = tuple(fingers)
        self.level = 0
        self.arrived_at: Optional[float] = None
        self._sums = {f: [_Level() for _ in config.levels] for f in self.fingers}
        self._responses = {f: _UnitResponse(model) for f in self.fingers}
        self.result: Optional[CalibrationResult] = None

    @property
    def target(self) -> float:
        """Return the angle the fingers go to now, rad."""
        return self.config.levels[self.level]

    def refuse(self, reason: str) -> CalibrationStep:
        """End the run without gains, saying why."""
        self.result = CalibrationResult({}, {}, reason)
        return CalibrationStep.DONE

    def check_free(self, finger: str, deficit: float, free_bending: float) -> Optional[str]:
        """
        Return why ``finger`` is held back while moving, or None while it is free.

        ``deficit`` and ``free_bending`` are the contact detector's, rad.
        """
        limit = self.config.calibration_blocked_fraction * max(free_bending, 0.0) + \
            math.radians(3.0)
        if deficit > limit:
            return (f'{finger} finger held back on the way to '
                    f'{math.degrees(self.target):.0f} deg (bending deficit '
                    f'{math.degrees(deficit):.1f} deg over {math.degrees(limit):.1f} deg): '
                    'something is between the fingers')
        return None

    def step(self, t: float, at_level: bool,
             samples: Dict[str, Tuple[float, float]]) -> CalibrationStep:
        """
        Take one period's measurements and say what comes next.

        Parameters
        ----------
        t : float
            Time, s.
        at_level : bool
            Whether the move to :attr:`target` is over and both fingers are there.
        samples : dict
            Each finger's (angle rad, gauge pressure Pa) now.

        """
        if self.result is not None:
            return CalibrationStep.DONE
        for f in self.fingers:
            self._responses[f].update(t, samples[f][1])
        if not at_level:
            self.arrived_at = None
            return CalibrationStep.WAIT
        if self.arrived_at is None:
            self.arrived_at = t
        since = t - self.arrived_at
        cfg = self.config
        if since < cfg.calibration_settle:
            return CalibrationStep.WAIT
        for f in self.fingers:
            self._sums[f][self.level].add(samples[f][0], self._responses[f].y)
        if since < cfg.calibration_settle + cfg.calibration_window:
            return CalibrationStep.WAIT
        if self.level + 1 < len(cfg.levels):
            self.level += 1
            self.arrived_at = None
            return CalibrationStep.NEXT_LEVEL
        self.result = self._verdict()
        return CalibrationStep.DONE

    def _verdict(self) -> CalibrationResult:
        cfg = self.config
        level_gains: Dict[str, Tuple[float, ...]] = {}
        problems = []
        for f in self.fingers:
            gains = []
            for level, acc in zip(cfg.levels, self._sums[f]):
                gain = acc.gain()
                if not gain > 0.0:
                    problems.append(f'{f} finger held {math.degrees(level):.0f} deg with no '
                                    'gauge pressure (a pressure sensor fault?)')
                    gain = math.nan
                gains.append(gain)
            level_gains[f] = tuple(gains)
            if any(math.isnan(k) for k in gains):
                continue
            low, high = gains
            spread = abs(high / low - 1.0)
            if spread > cfg.calibration_linearity:
                problems.append(
                    f'{f} finger gain {low * 1e6:.2f} urad/Pa at '
                    f'{math.degrees(cfg.levels[0]):.0f} deg but {high * 1e6:.2f} at '
                    f'{math.degrees(cfg.levels[1]):.0f} deg ({100 * spread:.0f} % apart, over '
                    f'{100 * cfg.calibration_linearity:.0f} %): it touched something')
                continue
            mean = 0.5 * (low + high)
            off = mean / self.nominal_gain - 1.0
            if abs(off) > cfg.calibration_gain_range:
                problems.append(f'{f} finger gain {mean * 1e6:.2f} urad/Pa is '
                                f'{100 * off:+.0f} % off the design (limit '
                                f'{100 * cfg.calibration_gain_range:.0f} %)')
        gains = {f: 0.5 * sum(level_gains[f]) for f in self.fingers}
        return CalibrationResult(gains, level_gains, '; '.join(problems))


def save_gains(path: str, design: str, gains: Dict[str, float]) -> None:
    """
    Write each finger's static gain (rad/Pa) for ``design`` to the JSON file ``path``.

    Written to a temporary file beside it and renamed, so a reader never sees half a file.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    payload = {'design': design, 'unit': 'rad/Pa',
               'static_gains': {f: float(k) for f, k in gains.items()}}
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=target.name, suffix='.tmp')
    with os.fdopen(fd, 'w') as out:
        json.dump(payload, out, indent=2)
        out.write('\n')
    os.replace(tmp, target)


def load_gains(path: str, design: str) -> Dict[str, float]:
    """
    Read the static gains :func:`save_gains` wrote for ``design``.

    Raises
    ------
    ValueError
        If the file is missing, malformed, or holds another design's gains.

    """
    try:
        with open(path) as src:
            payload = json.load(src)
    except OSError as err:
        raise ValueError(f'cannot read {path}: {err.strerror}') from None
    except json.JSONDecodeError as err:
        raise ValueError(f'{path} is not JSON: {err}') from None
    if not isinstance(payload, dict) or not isinstance(payload.get('static_gains'), dict):
        raise ValueError(f'{path} has no static_gains mapping')
    if payload.get('design') != design:
        raise ValueError(f"{path} holds design {payload.get('design')!r}'s gains, not "
                         f"{design!r}'s")
    gains = payload['static_gains']
    if not all(isinstance(k, (int, float)) and not isinstance(k, bool) for k in gains.values()):
        raise ValueError(f'{path}: every static gain must be a number, got {gains}')
    return {str(f): float(k) for f, k in gains.items()}
