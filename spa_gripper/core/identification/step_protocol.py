# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The open-loop step experiment the ``record`` tool runs (ROS-free).

One run: the pump holds at rest for ``pre_time``, the pressure servo steps to
``step_pressure`` for ``step_duration``, then vents to ambient for at least
``rest_time`` (and until it has stayed vented for ``settle_time``) before the
next run.  Every sample of the ``pre_time + step_duration`` window is kept as
time-stamped streams (angle, absolute pressure, pump command), the same
streams a bag holds, so CSV and bag of one run come from identical data.

Safety: the pressure servo never targets more than 90 % of the safe pressure, a
measured pressure above 95 % of it aborts the run (the pump vents), and so does a
gap in the measurements longer than ``stale_timeout``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import List, Optional, Tuple

from spa_gripper.core.control.baselines import OpenLoopController
from spa_gripper.core.control.finger_controller import ControllerConfig
from spa_gripper.core.errors import IdentificationError
from spa_gripper.core.model.finger import FINGERS
from spa_gripper.core.parameters import ParameterSpec


PRE, STEP, REST, DONE, ABORTED = 'PRE', 'STEP', 'REST', 'DONE', 'ABORTED'


VENTED_PRESSURE = 1.0e3
"""Pa gauge: below this the finger counts as vented."""


@dataclass(frozen=True)
class StepProtocolConfig:
    """
    Timing and size of the step runs.

    Attributes
    ----------
    step_pressure : float
        Gauge pressure of the step, Pa.
    pre_time, step_duration, rest_time : float
        Phase lengths, s.
    repeats : int
        Number of runs.
    stale_timeout : float
        Longest gap between measurements before a run aborts, s.
    settle_time : float
        Between runs, how long the finger must stay vented before the next, s.

    """

    step_pressure: float
    pre_time: float = 0.5
    step_duration: float = 8.0
    rest_time: float = 4.0
    repeats: int = 1
    stale_timeout: float = 0.2
    settle_time: float = 2.0

    def check(self, safe_pressure: float) -> None:
        """
        Validate against the finger's safe pressure.

        Raises
        ------
        IdentificationError
            For a non-finite or out-of-range value.

        """
        for name in ('step_pressure', 'pre_time', 'step_duration', 'rest_time',
                     'stale_timeout', 'settle_time'):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
                raise IdentificationError(f'{name} must be a finite number >= 0, got {value!r}')
        if not 0.0 < self.step_pressure <= 0.9 * safe_pressure:
            raise IdentificationError(
                f'step_pressure {self.step_pressure:.0f} Pa must lie in (0, 90 % of the safe '
                f'{safe_pressure:.0f} Pa]')
        if self.step_duration < 1.0:
            raise IdentificationError('step_duration must be >= 1 s to see the response settle')
        if not isinstance(self.repeats, int) or not 1 <= self.repeats <= 100:
            raise IdentificationError(f'repeats must be an integer in [1, 100], got '
                                      f'{self.repeats!r}')


@dataclass
class RunRecord:
    """The streams of one run (stamps in s)."""

    name: str
    joints: List[Tuple[float, float]] = field(default_factory=list)     # (stamp, rad)
    pressures: List[Tuple[float, float]] = field(default_factory=list)  # (stamp, Pa absolute)
    commands: List[Tuple[float, float]] = field(default_factory=list)   # (time, rad/s)


class StepProtocol:
    """
    Sequencer of the step runs; call :meth:`sample` on every measurement.

    Parameters
    ----------
    config : StepProtocolConfig
        The runs.
    controller_config : ControllerConfig
        The finger and pump (the servo's pump gain, the safe pressure).
    atmospheric_pressure : float
        Pa, to report absolute pressure in the streams like the topic does.
    prefix : str
        Run names are ``prefix1``, ``prefix2``, ...

    """

    def __init__(self, config: StepProtocolConfig, controller_config: ControllerConfig,
                 atmospheric_pressure: float, prefix: str = 'P') -> None:
        config.check(controller_config.design.safe_pressure)
        self.config = config
        self.safe_pressure = controller_config.design.safe_pressure
        self.atmospheric = atmospheric_pressure
        self.servo = OpenLoopController(controller_config)
        self.prefix = prefix
        self.phase = PRE
        self.run_index = 0
        self.phase_start: Optional[float] = None
        self.last_time: Optional[float] = None
        self.vented_since: Optional[float] = None
        self.current = RunRecord(f'{prefix}1')
        self.finished: List[RunRecord] = []
        self.message = 'waiting for the first measurement'

    def sample(self, t: float, theta: float, pressure: float) -> float:
        """
        Take one measurement (time s, angle rad, gauge pressure Pa); return the motor speed.

        Completed runs appear in :attr:`finished`; :attr:`phase` is DONE after the
        last one and ABORTED after a safety stop (the command is then venting or zero).
        """
        cfg = self.config
        if self.phase in (DONE, ABORTED):
            return self._vent(pressure)
        if not (math.isfinite(theta) and math.isfinite(pressure)):
            return self._abort(f'non-finite measurement ({theta}, {pressure})', pressure)
        if self.last_time is not None and t - self.last_time > cfg.stale_timeout:
            return self._abort(f'measurements stopped for {t - self.last_time:.2f} s', pressure)
        self.last_time = t
        if pressure > 0.95 * self.safe_pressure:
            return self._abort(f'pressure {pressure / 1e3:.1f} kPa above 95 % of the safe '
                               f'{self.safe_pressure / 1e3:.1f} kPa', pressure)
        if self.phase_start is None:
            self.phase_start = t
        elapsed = t - self.phase_start
        if self.phase == PRE and elapsed >= cfg.pre_time:
            self.phase, self.phase_start = STEP, t
        elif self.phase == STEP and elapsed >= cfg.step_duration:
            self.finished.append(self.current)
            self.run_index += 1
            if self.run_index >= cfg.repeats:
                self.phase = DONE
                self.message = f'{self.run_index} run(s) recorded'
                return self._vent(pressure)
            self.phase, self.phase_start = REST, t
            self.current = RunRecord(f'{self.prefix}{self.run_index + 1}')
        elif self.phase == REST:
            # The next run must start from rest: vented, and the finger's own return over.
            if pressure > VENTED_PRESSURE:
                self.vented_since = None
            elif self.vented_since is None:
                self.vented_since = t
            if elapsed >= cfg.rest_time and self.vented_since is not None and \
                    t - self.vented_since >= cfg.settle_time:
                self.phase, self.phase_start = PRE, t
        self.servo.target_pressure = min(cfg.step_pressure, 0.9 * self.safe_pressure) \
            if self.phase == STEP else 0.0
        command = self.servo.step(theta, pressure, t)
        if self.phase in (PRE, STEP):
            self.current.joints.append((t, theta))
            self.current.pressures.append((t, pressure + self.atmospheric))
            self.current.commands.append((t, command))
        self.message = f'run {self.run_index + 1}/{cfg.repeats}: {self.phase}'
        return command

    def _vent(self, pressure: float) -> float:
        self.servo.target_pressure = 0.0
        return self.servo.step(0.0, pressure, 0.0) if math.isfinite(pressure) else 0.0

    def _abort(self, reason: str, pressure: float) -> float:
        self.phase = ABORTED
        self.message = f'aborted: {reason}'
        return self._vent(pressure)


RECORD_PARAMETERS = (
    ParameterSpec('finger', 'string', 'left', '', 'The finger to step.', choices=FINGERS,
                  read_only=True),
    ParameterSpec('step_pressure', 'double', 0.0, 'Pa', 'Gauge pressure of the step; 0: the '
                  'pressure of 60 deg on the nominal gain.', 0.0, 2.0e6, read_only=True),
    ParameterSpec('pre_time', 'double', 0.5, 's', 'Rest before each step.', 0.0, 60.0,
                  read_only=True),
    ParameterSpec('step_duration', 'double', 0.0, 's', 'Length of each step; 0: max(8 s, '
                  '10 / (zeta wn)) of the design.', 0.0, 600.0, read_only=True),
    ParameterSpec('rest_time', 'double', 4.0, 's', 'Venting between runs.', 0.0, 600.0,
                  read_only=True),
    ParameterSpec('repeats', 'int', 1, '', 'Number of runs.', 1, 100, read_only=True),
    ParameterSpec('settle_time', 'double', 0.0, 's', 'Between runs the finger stays vented '
                  'this long first; 0: 5 / (zeta wn) of the design.', 0.0, 600.0,
                  read_only=True),
    ParameterSpec('output_dir', 'string', 'experiments', '', 'Folder of the recorded runs.',
                  read_only=True),
    ParameterSpec('run_prefix', 'string', 'P', '', 'Runs are written as <run_prefix>N.csv.',
                  read_only=True),
    ParameterSpec('write_bag', 'bool', True, '', 'Also write <run_prefix>N_bag (rosbag2, '
                  'sqlite3).',
                  read_only=True),
    ParameterSpec('wait_timeout', 'double', 5.0, 's', 'Give up when no measurements arrive '
                  'this long.', 0.1, 600.0, read_only=True),
)
"""The record node's own parameters (besides ``design_preset``, ``design.*``, ``pump.*``)."""
