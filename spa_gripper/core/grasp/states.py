# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
The states the gripper and its controllers report, and what a finished operation proves.

One definition, imported by the coordinator, the controllers, the fast
simulation, the tools and the tests: the strings on the ``state`` and
``<finger>/controller_state`` topics are these values.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math
from typing import Dict


class GripperState(enum.StrEnum):
    """What the coordinator reports on ``state`` (std_msgs/String, transient_local)."""

    STARTING = 'STARTING'
    """Not ready: the message names what it waits for; command and grasp are refused."""
    IDLE = 'IDLE'
    MOVING = 'MOVING'
    CLOSING = 'CLOSING'
    HOLDING = 'HOLDING'
    OPENING = 'OPENING'
    CALIBRATING = 'CALIBRATING'
    """Measuring each finger's static gain on a free two-level move (``calibrate``)."""
    NO_OBJECT = 'NO_OBJECT'
    FAULT = 'FAULT'
    STOPPED = 'STOPPED'

    @property
    def pumps_stopped(self) -> bool:
        """Whether every controller must hold its pump at zero in this state."""
        return self in PUMPS_STOPPED

    @property
    def active(self) -> bool:
        """Whether an operation is running (the fingers follow the coordinator)."""
        return self in ACTIVE


PUMPS_STOPPED = frozenset({GripperState.FAULT, GripperState.STOPPED})


ACTIVE = frozenset({GripperState.MOVING, GripperState.CLOSING, GripperState.HOLDING,
                    GripperState.OPENING, GripperState.CALIBRATING})


class ControllerState(enum.StrEnum):
    """What a finger's controller reports on ``<finger>/controller_state``."""

    STARTING = 'STARTING'
    """Designing its gains, or not yet measured anything fresh."""
    RUNNING = 'RUNNING'
    """Gains built, measurements fresh, a pump command per sample."""
    STALE = 'STALE'
    """Measurements stale: pump command zero until they return."""
    HELD_AT_ZERO = 'HELD_AT_ZERO'
    """The gripper is in FAULT or STOPPED: pump command zero."""
    TARGET_UNREACHABLE = 'TARGET_UNREACHABLE'
    """
    Running (as RUNNING), but the target is out of reach under the pressure ceiling: the
    finger holds the angle it reaches (its /diagnostics give both angles).
    """

    @property
    def controlling(self) -> bool:
        """Whether the controller is closing its loop on fresh measurements."""
        return self in CONTROLLING


CONTROLLING = frozenset({ControllerState.RUNNING, ControllerState.TARGET_UNREACHABLE})


def parse_state(enum_type: type, text: str):
    """
    Return the member of ``enum_type`` named ``text``.

    Raises
    ------
    ValueError
        For a string that is not one of its states (the message names them).

    """
    try:
        return enum_type(text)
    except ValueError:
        raise ValueError(f'unknown {enum_type.__name__} {text!r}; expected one of '
                         f'{[s.value for s in enum_type]}') from None


@dataclass(frozen=True)
class FingerEvidence:
    """
    What the measurements say about one finger when an operation ends.

    Attributes
    ----------
    contact : bool
        Whether contact was detected (blocked while actuated).
    contact_angle : float
        Measured angle at contact, rad (nan without contact).
    angle : float
        Measured angle now, rad.
    pressure : float
        Measured gauge pressure now, Pa.
    deficit : float
        Bending deficit now: the free bending the measured pressure predicts minus
        the measured angle, rad.
    force : float
        Estimated tip contact force now, N (0 without contact).

    """

    contact: bool
    contact_angle: float
    angle: float
    pressure: float
    deficit: float
    force: float

    def describe(self) -> str:
        """One short human-readable line (degrees, kPa, N)."""
        where = f'contact at {math.degrees(self.contact_angle):.1f} deg' if self.contact \
            else 'no contact'
        return (f'{where}, now {math.degrees(self.angle):.1f} deg at '
                f'{self.pressure / 1e3:.1f} kPa, deficit {math.degrees(self.deficit):.1f} deg, '
                f'force {self.force:.2f} N')


@dataclass(frozen=True)
class Outcome:
    """
    How an operation ended: success, a message saying why, the per-finger evidence.

    Attributes
    ----------
    success : bool
        What a Trigger reply's ``success`` says.
    message : str
        Why (the first line of the reply).
    evidence : dict
        Finger name -> :class:`FingerEvidence` (empty when nothing was measured).

    """

    success: bool
    message: str
    evidence: Dict[str, FingerEvidence] = field(default_factory=dict)

    def text(self) -> str:
        """Return the message followed by the evidence of each finger."""
        parts = [self.message]
        parts += [f'{finger}: {e.describe()}' for finger, e in self.evidence.items()]
        return '; '.join(parts)
