# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Simulated grasp objects, finger contact, and the rule that decides whether a grasp holds.

Geometry (ASSUMPTION, documented in the README): the two fingers hang from
the palm ``FINGER_SPACING`` apart and bend toward each other with constant
curvature, so a finger of length L bent by theta moves its tip inward by
``L (1 - cos theta) / theta``.  An object of width w, placed ``offset`` off
centre, is touched by a finger when that inward travel reaches the gap
between the finger and the object's near side.

Contact force (the finger as a spring at its tip, ``FINGER_TIP_STIFFNESS``):
``F = k_tip L (theta_free - theta)``, where ``theta_free = k_s P`` is where the
pressure would bend the unobstructed finger.  The object is a spring of
stiffness ``k_obj`` at the contact, so in contact the finger obeys its free
dynamics plus ``-(k_obj / k_tip) wn**2 (theta - theta_contact)``.

The hold rule (fixed before anything was tuned against it), evaluated on the
true contact forces:

1. **Pushed away.** The object is free to slide on the table: while the net
   lateral force ``F_left - F_right`` exceeds the table friction
   ``mu_table m g`` it slides, at ``(|net| - mu_table m g) / SLIDE_DAMPING``,
   toward the weaker side until the forces balance (the plant integrates this:
   contact angles move with it).  A slide of more than ``SLIDE_TOLERANCE`` of
   the object's width pushes it out of the grasp: this is what asynchronous
   fingers do, one closing alone pushes the object into the other.
2. **Crushed.** A contact force above the object's ``crush_force`` fails it.
3. **Held.** Over the lift window both fingers must touch and friction must
   carry the weight with a safety factor: ``2 mu min(F_left, F_right) >=
   SAFETY_FACTOR m g``.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Dict, Optional, Tuple

from spa_gripper.core.model.units import STANDARD_GRAVITY

FINGER_SPACING = 0.090          # m, ASSUMPTION: finger bases 90 mm apart


FINGER_TIP_STIFFNESS = 25.0     # N/m, ASSUMPTION: a soft silicone finger's tip stiffness


SLIDE_DAMPING = 20.0            # N s/m, ASSUMPTION: viscous sliding of an object on a table


SLIDE_TOLERANCE = 0.25          # fraction of the width a push may move the object


SAFETY_FACTOR = 1.5             # friction must carry 1.5 x the weight


TABLE_FRICTION = 0.4            # mu between object and table, ASSUMPTION


@dataclass(frozen=True)
class GraspObject:
    """
    A graspable object (ASSUMPTION: typical produce and foam, the paper's "food and vegetables").

    Attributes
    ----------
    name : str
        Label.
    width : float
        Size between the fingers, m.
    stiffness : float
        Contact stiffness, N/m.
    mass : float
        kg.
    friction : float
        Finger-object friction coefficient.
    crush_force : float
        Contact force that damages it, N.

    """

    name: str
    width: float
    stiffness: float
    mass: float
    friction: float
    crush_force: float

    @property
    def weight(self) -> float:
        """Return the weight, N."""
        return self.mass * STANDARD_GRAVITY

    def required_squeeze_force(self) -> float:
        """Return the least per-finger normal force that carries the weight by the rule, N."""
        return SAFETY_FACTOR * self.weight / (2.0 * self.friction)


OBJECTS: Dict[str, GraspObject] = {
    obj.name: obj for obj in (
        GraspObject('tomato', 0.060, 400.0, 0.090, 0.60, 6.0),
        GraspObject('strawberry', 0.032, 250.0, 0.025, 0.50, 2.5),
        GraspObject('egg', 0.045, 3000.0, 0.060, 0.40, 4.0),
        GraspObject('sponge', 0.070, 40.0, 0.015, 0.90, math.inf),
    )
}


def tip_travel(theta: float, length: float) -> float:
    """Return the inward tip travel (m) of a constant-curvature finger bent by ``theta`` (rad)."""
    if abs(theta) < 1e-9:
        return 0.0
    return length * (1.0 - math.cos(theta)) / theta


def contact_angle(obj: GraspObject, length: float, offset: float,
                  side: int) -> Optional[float]:
    """
    Return the bending angle (rad) at which a finger touches ``obj``, or None if never.

    Parameters
    ----------
    obj : GraspObject
        The object.
    length : float
        Finger length, m.
    offset : float
        Object centre offset toward the right finger, m.
    side : int
        -1 for the left finger, +1 for the right one.

    """
    gap = (FINGER_SPACING - obj.width) / 2.0 - side * offset
    if gap <= 0.0:
        return 0.0
    peak_theta = 2.3311  # maximiser of (1 - cos t) / t
    if tip_travel(peak_theta, length) < gap:
        return None
    from scipy.optimize import brentq  # lazily: ~20 MB the node processes do not need
    return float(brentq(lambda t: tip_travel(t, length) - gap, 1e-6, peak_theta))


class HoldOutcome(enum.StrEnum):
    """The hold rule's verdict on one grasp (the text is what sim_plant publishes)."""

    HELD = 'held'
    CRUSHED = 'crushed'
    """A finger's force went over the object's crush force."""
    PUSHED_OUT = 'pushed_out'
    """The object slid more than SLIDE_TOLERANCE of its width."""
    NOT_LIFTED = 'not_lifted'
    SLIPPED = 'slipped'
    """The least force of the lift could not carry SAFETY_FACTOR x the weight."""


@dataclass
class GraspJudge:
    """Applies the hold rule to the plant's true contact forces and object position."""

    obj: GraspObject
    start_offset: float = 0.0
    max_slide: float = 0.0
    peak_force: float = 0.0
    crushed: bool = False
    lift_min_force: float = math.inf
    lift_samples: int = 0

    def update(self, forces: Tuple[float, float], offset: float, lifting: bool) -> None:
        """Account one sample: contact forces (N) of both fingers and the object offset (m)."""
        left, right = forces
        self.peak_force = max(self.peak_force, left, right)
        if max(left, right) > self.obj.crush_force:
            self.crushed = True
        if not lifting:
            self.max_slide = max(self.max_slide, abs(offset - self.start_offset))
        else:
            self.lift_samples += 1
            self.lift_min_force = min(self.lift_min_force, left, right)

    @property
    def pushed_out(self) -> bool:
        """Whether the object slid out of the grasp."""
        return self.max_slide > SLIDE_TOLERANCE * self.obj.width

    def outcome(self) -> HoldOutcome:
        """Return the verdict so far (crushed and pushed out win over the lift's)."""
        if self.crushed:
            return HoldOutcome.CRUSHED
        if self.pushed_out:
            return HoldOutcome.PUSHED_OUT
        if self.lift_samples == 0:
            return HoldOutcome.NOT_LIFTED
        if 2.0 * self.obj.friction * self.lift_min_force < SAFETY_FACTOR * self.obj.weight:
            return HoldOutcome.SLIPPED
        return HoldOutcome.HELD
