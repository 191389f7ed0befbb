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

Once the gains are accepted, the whole record (the moves to both levels and the
holds) also gives each finger's damping ratio: the bending model is fitted to it
(:func:`~spa_gripper.core.identification.damping.fit_any_start`), the held
stretches pinning the gain and the moves' transients the damping.  The fit takes
20-40 ms per finger; the coordinator runs it on a thread of its own while the
fingers open, so its loop never waits.  The controllers are then tuned on it (a
finger damped at 0.50 against the design's 0.6 otherwise leads its planned move
and lands late).
"""

from __future__ import annotations

from concurrent.futures import Executor, Future
from dataclasses import dataclass, field, replace
import enum
import json
import math
import os
from pathlib import Path
import tempfile
from typing import Dict, Iterable, List, Optional, Tuple

import numpy as np
from spa_gripper.core.errors import IdentificationError
from spa_gripper.core.identification.damping import fit_any_start
from spa_gripper.core.identification.records import StepExperiment
from spa_gripper.core.model.finger import BendingModel, RESPONSE_RESTART_GAP
from spa_gripper.core.parameters import check_fields, param

RESPONSE_SUBSTEP = 0.002
"""s: integration step of the model response."""

DAMPING_RESOLUTION = 0.005
"""The fitted damping ratio is rounded to this: well inside the fit's error (0.003-0.02 on
the simulated families), and a repeat calibration then meets the controllers' design cache."""

MIN_FIT_PERCENT = 90.0
"""%: a fit explaining less of the record's angle (NRMSE) is not taken."""

NATURAL_FREQUENCY_RANGE = 0.3
"""A fit whose wn is more than this fraction off the model's is not taken (not this finger)."""

MAX_RECORD_SAMPLES = 20000
"""Samples kept per finger for the damping fit (200 s at 100 Hz; a calibration takes 6-10 s)."""

__all__ = ['CalibrationConfig', 'CalibrationResult', 'CalibrationStep', 'DampingFit',
           'fit_damping', 'GainCalibration', 'load_calibration', 'load_gains', 'save_gains']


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
    calibration_fit_damping : bool
        Whether an accepted calibration also fits each finger's damping ratio.
    calibration_damping_range : float
        A fitted damping ratio more than this fraction off the design's is not taken.

    """

    calibration_low_angle: float = field(default=math.radians(15.0), metadata=param(
        'First level of the calibration move (below any object you grasp).', 'rad',
        math.radians(2.0), math.radians(90.0)))
    calibration_high_angle: float = field(default=math.radians(35.0), metadata=param(
        'Second level of the calibration move (above calibration_low_angle).', 'rad',
        math.radians(4.0), math.radians(120.0)))
    calibration_settle: float = field(default=0.6, metadata=param(
        "Time at a level before its samples count (on the samples' stamps).", 's', 0.05,
        10.0))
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
    calibration_fit_damping: bool = field(default=True, metadata=param(
        "Fit each finger's damping ratio to the accepted calibration's record and tune its "
        'controller on it (false: the gains only).'))
    calibration_damping_range: float = field(default=0.5, metadata=param(
        "A fitted damping ratio more than this fraction off the design's is not taken (the "
        "finger keeps the design's).", '', 0.05, 0.9))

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
    detail : str
        What each finger's level windows saw: samples, their stretch of stamps, the
        largest gap between them, the angle's range (for the log).

    """

    gains: Dict[str, float]
    level_gains: Dict[str, Tuple[float, ...]]
    refusal: str = ''
    detail: str = ''
    damping_ratios: Dict[str, float] = field(default_factory=dict)
    damping_note: str = ''

    @property
    def accepted(self) -> bool:
        """Whether the gains may be used."""
        return not self.refusal

    def describe(self, nominal: float) -> str:
        """One line: each finger's gain against the design's ``nominal`` (rad/Pa), its damping."""
        parts = []
        for f, k in self.gains.items():
            text = f'{f} {k * 1e6:.2f} urad/Pa ({100.0 * (k / nominal - 1.0):+.1f} %)'
            if f in self.damping_ratios:
                text += f' zeta {self.damping_ratios[f]:.3f}'
            parts.append(text)
        line = ', '.join(parts)
        return f'{line}; {self.damping_note}' if self.damping_note else line


@dataclass(frozen=True)
class DampingFit:
    """
    The damping ratios fitted to a calibration's record.

    Attributes
    ----------
    damping_ratios : dict
        Each finger whose fit was taken: its damping ratio, rounded to
        :data:`DAMPING_RESOLUTION`.
    note : str
        Why a finger has none ('' when every finger has one).

    """

    damping_ratios: Dict[str, float]
    note: str = ''


def fit_damping(records: Dict[str, np.ndarray], model: BendingModel,
                damping_range: float) -> DampingFit:
    """
    Fit each finger's damping ratio to its calibration record.

    Pure (a thread may run it while the loop goes on).

    Parameters
    ----------
    records : dict
        Per finger, an (n, 3) array of samples: time s, angle rad, gauge pressure Pa.
    model : BendingModel
        The design's bending model: the fit's starting wn and gain, and the reference of
        ``damping_range`` and :data:`NATURAL_FREQUENCY_RANGE`.
    damping_range : float
        A fitted damping more than this fraction off the model's is not taken.

    Returns
    -------
    DampingFit
        The ratios taken and why any finger has none.

    """
    taken: Dict[str, float] = {}
    problems: List[str] = []
    zeta0 = model.damping_ratio
    for finger, record in records.items():
        try:
            run = StepExperiment(finger, record[:, 0] - record[0, 0], record[:, 2],
                                 record[:, 1], record[:, 2], 'pressure')
            # The run may start while the fingers still move (a calibration right after a
            # release), and its first samples are no rest: the fit takes both.
            fit = fit_any_start(run, model.omega_n)
        except (IdentificationError, IndexError, ValueError, np.linalg.LinAlgError) as err:
            problems.append(f'{finger} damping not fitted ({err})')
            continue
        zeta, wn = fit.damping_ratio, fit.natural_frequency
        if not abs(zeta / zeta0 - 1.0) <= damping_range:
            problems.append(f'{finger} damping fit {zeta:.2f} is over '
                            f"{100 * damping_range:.0f} % off the design's {zeta0:.2f}")
        elif not abs(wn / model.omega_n - 1.0) <= NATURAL_FREQUENCY_RANGE:
            problems.append(f'{finger} damping fit not taken: its wn {wn:.2f} rad/s is over '
                            f"{100 * NATURAL_FREQUENCY_RANGE:.0f} % off the model's "
                            f'{model.omega_n:.2f}')
        elif not fit.fit_percent >= MIN_FIT_PERCENT:
            problems.append(f'{finger} damping fit explains {fit.fit_percent:.0f} % of the '
                            f'record (under {MIN_FIT_PERCENT:.0f} %)')
        else:
            # round() again: 114 * 0.005 is 0.5700000000000001, which no text shows.
            taken[finger] = round(round(zeta / DAMPING_RESOLUTION) * DAMPING_RESOLUTION, 6)
    note = '; '.join(problems)
    if problems:
        note += ": the design's damping for " + \
            ', '.join(f for f in records if f not in taken)
    return DampingFit(taken, note)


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
        if self.stamp is None or not 0.0 < t - self.stamp <= RESPONSE_RESTART_GAP:
            # The first sample, or after a gap: start at rest at this pressure.
            self.y, self.rate = pressure, 0.0
        else:
            self.y, self.rate = m.advance_response(self.y, self.rate, pressure,
                                                   t - self.stamp, RESPONSE_SUBSTEP)
        self.stamp = t


@dataclass
class _Level:
    """One finger's sums at one level for the least-squares gain ``theta = k y``."""

    theta_y: float = 0.0    # rad Pa
    y_y: float = 0.0        # Pa^2
    count: int = 0
    # What the window saw (for the verdict's detail): sample stamps s, angles rad.
    first_stamp: float = math.nan
    last_stamp: float = math.nan
    largest_gap: float = 0.0
    theta_low: float = math.inf
    theta_high: float = -math.inf

    def add(self, theta: float, y: float, stamp: float) -> None:
        self.theta_y += theta * y
        self.y_y += y * y
        self.count += 1
        if self.count == 1:
            self.first_stamp = stamp
        else:
            self.largest_gap = max(self.largest_gap, stamp - self.last_stamp)
        self.last_stamp = stamp
        self.theta_low, self.theta_high = min(self.theta_low, theta), max(self.theta_high, theta)

    def gain(self) -> float:
        """Return the least-squares static gain of these samples, rad/Pa (nan without any)."""
        if self.count < 2 or not self.y_y > 0.0:
            return math.nan
        return self.theta_y / self.y_y

    def describe(self) -> str:
        """One line: the gain, the samples, the stretch of stamps and the angle's range."""
        return (f'{self.gain() * 1e6:.2f} urad/Pa from {self.count} samples over '
                f'{self.last_stamp - self.first_stamp:.2f} s (largest gap '
                f'{self.largest_gap:.3f} s), angle {math.degrees(self.theta_low):.2f}-'
                f'{math.degrees(self.theta_high):.2f} deg')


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
    fitter : concurrent.futures.Executor, optional
        Where the damping fit runs (a node passes a one-thread pool, so the loop never
        waits for it); None fits inside the call that ends the run.

    """

    def __init__(self, config: CalibrationConfig, model: BendingModel,
                 fingers: Iterable[str], fitter: Optional[Executor] = None) -> None:
        self.config = config
        self.model = model
        self.nominal_gain = model.static_gain
        self.fingers = tuple(fingers)
        self.fitter = fitter
        self.level = 0
        # The current level's window per finger, (from, until) on its samples' stamps (s):
        # settle and window are the plant's time, so a plant or a loop held up (start-up)
        # does not shorten the settle.  None until the fingers are at the level.
        self._windows: Optional[Dict[str, Tuple[float, float]]] = None
        self._sums = {f: [_Level() for _ in config.levels] for f in self.fingers}
        self._responses = {f: _UnitResponse(model) for f in self.fingers}
        self._newest: Dict[str, float] = {}     # each finger's newest sample stamp, s
        # Every sample of the run (stamp, angle, pressure) per finger, for the damping fit.
        self._records: Dict[str, List[Tuple[float, float, float]]] = {
            f: [] for f in self.fingers}
        self._fit: Optional[Future] = None
        self.result: Optional[CalibrationResult] = None

    @property
    def fit_pending(self) -> bool:
        """Whether the damping fit is still running (the result then has no damping yet)."""
        return self._fit is not None and not self._fit.done()

    def take_fit(self) -> Optional[CalibrationResult]:
        """
        Return the result with the fitted damping once the fit is done (None before).

        Without a fit under way it is the result as it stands.
        """
        if self.result is None or self.fit_pending:
            return None
        if self._fit is not None:
            future, self._fit = self._fit, None
            try:
                fit = future.result()
            except Exception as err:  # noqa: B902 - a thread's failure is a note, not a crash
                fit = DampingFit({}, f'damping fit failed ({type(err).__name__}: {err})')
            self.result = replace(self.result, damping_ratios=fit.damping_ratios,
                                  damping_note=fit.note)
        return self.result

    def abandon_fit(self, why: str) -> CalibrationResult:
        """Give up on a fit still running: the result keeps the gains, with ``why`` noted."""
        if self._fit is not None:
            self._fit.cancel()
            self._fit = None
            self.result = replace(self.result, damping_note=f'damping not fitted ({why})')
        return self.result

    @property
    def target(self) -> float:
        """Return the angle the fingers go to now, rad."""
        return self.config.levels[self.level]

    def refuse(self, reason: str) -> CalibrationStep:
        """End the run without gains, saying why."""
        self.result = CalibrationResult({}, {}, reason)
        return CalibrationStep.DONE

    def record(self, finger: str, t: float, theta: float, pressure: float) -> None:
        """
        Take one sample: when it was taken (s, its own stamp), angle rad, gauge pressure Pa.

        It advances the level fit's model response and joins the damping fit's record
        (every sample until the verdict, moves included: their transients carry the
        damping); a sample not newer than the last is dropped.
        """
        record = self._records.get(finger)
        if record is None or self.result is not None:
            return
        if not t > self._newest.get(finger, -math.inf):
            return
        self._newest[finger] = t
        # The level fit's model response runs on the samples' own stamps too: on the loop's
        # clock, a coordinator held up over 0.1 s (the start-up gap, right when
        # calibrate_on_start runs) restarted it at rest mid-level and biased that level's
        # gain (a free finger refused, its levels 7 % apart, in a fresh-clone CI run).
        response = self._responses[finger]
        response.update(t, pressure)
        if self._windows is not None:
            start, end = self._windows[finger]
            if start <= t < end:
                self._sums[finger][self.level].add(theta, response.y, t)
        if len(record) < MAX_RECORD_SAMPLES:
            record.append((t, theta, pressure))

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

    def step(self, at_level: bool) -> CalibrationStep:
        """
        Say what comes next, once a period.

        ``at_level``: whether the move to :attr:`target` is over and both fingers are
        there.  From then on, each finger's samples stamped from ``calibration_settle`` to
        ``calibration_settle + calibration_window`` after its newest one count for the
        level (:meth:`record`); the level is over when both have a sample past that.  A
        finger that leaves the level meanwhile starts it again.
        """
        if self.result is not None:
            return CalibrationStep.DONE
        cfg = self.config
        if not at_level:
            if self._windows is not None:
                self._windows = None
                for f in self.fingers:
                    self._sums[f][self.level] = _Level()
            return CalibrationStep.WAIT
        if self._windows is None:
            if len(self._newest) < len(self.fingers):
                return CalibrationStep.WAIT   # a finger not measured yet
            self._windows = {f: (self._newest[f] + cfg.calibration_settle,
                                 self._newest[f] + cfg.calibration_settle +
                                 cfg.calibration_window) for f in self.fingers}
        if any(self._newest[f] < end for f, (_, end) in self._windows.items()):
            return CalibrationStep.WAIT
        self._windows = None
        if self.level + 1 < len(cfg.levels):
            self.level += 1
            return CalibrationStep.NEXT_LEVEL
        self.result = self._verdict()
        if self.result.accepted and cfg.calibration_fit_damping:
            records = {f: np.array(r) for f, r in self._records.items()}
            args = (records, self.model, cfg.calibration_damping_range)
            if self.fitter is None:
                fit = fit_damping(*args)
                self.result = replace(self.result, damping_ratios=fit.damping_ratios,
                                      damping_note=fit.note)
            else:
                self._fit = self.fitter.submit(fit_damping, *args)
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
        detail = '; '.join(f'{f} at {math.degrees(level):.0f} deg: {acc.describe()}'
                           for f in self.fingers
                           for level, acc in zip(cfg.levels, self._sums[f]))
        return CalibrationResult(gains, level_gains, '; '.join(problems), detail)


def save_gains(path: str, design: str, gains: Dict[str, float],
               damping_ratios: Optional[Dict[str, float]] = None) -> None:
    """
    Write each finger's static gain (rad/Pa) and damping ratio for ``design`` to ``path``.

    JSON, written to a temporary file beside it and renamed, so a reader never sees half a
    file.  ``damping_ratios`` may name only some fingers (or none).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    payload = {'design': design, 'unit': 'rad/Pa',
               'static_gains': {f: float(k) for f, k in gains.items()},
               'damping_ratios': {f: float(z) for f, z in (damping_ratios or {}).items()}}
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
    return load_calibration(path, design)[0]


def load_calibration(path: str, design: str) -> Tuple[Dict[str, float], Dict[str, float]]:
    """
    Read the static gains (rad/Pa) and damping ratios :func:`save_gains` wrote for ``design``.

    A file written before damping ratios were kept gives none.

    Raises
    ------
    ValueError
        If the file is missing, malformed, or holds another design's calibration.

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
    damping = payload.get('damping_ratios', {})
    if not isinstance(damping, dict):
        raise ValueError(f'{path}: damping_ratios must be a mapping, got {damping!r}')
    for what, values in (('static gain', gains), ('damping ratio', damping)):
        if not all(isinstance(k, (int, float)) and not isinstance(k, bool)
                   for k in values.values()):
            raise ValueError(f'{path}: every {what} must be a number, got {values}')
    return ({str(f): float(k) for f, k in gains.items()},
            {str(f): float(z) for f, z in damping.items()})
