# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Each finger's angle paired with the pressure of the same sample.

The angle (``joint_states``) and the pressure (``<finger>/pressure``) of one sample
travel on different topics and may be read in either order.  Paired with whatever
pressure came last, an angle read before its own pressure meets the previous sample's:
10 ms late at 100 Hz, a bending prediction 0.4 deg behind the finger on a 0.7 rad/s
approach (the contact threshold is 3 deg plus a fraction of the prediction).  sim_plant
and the driver publish the pressures first and the coordinator nearly always reads them
first (live: 4 of about 3000 angles came first, at start-up; none beside two CPU hogs),
but a source that publishes the angle first would be a sample late on every one.  Here
a stamped angle waits for the pressure of its own stamp; one whose pressure does not come
(lost, or a source that stamps its two streams apart) goes out with the newest pressure
not newer than it as soon as a newer sample of either shows that its own will not come,
so the pairing is never more than one sample late.  An unstamped angle takes the newest
pressure at once.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Deque, Dict, Iterable, List, Optional, Tuple

__all__ = ['PairedSample', 'SamplePairing']

PRESSURES_KEPT = 16
"""Recent pressures kept per finger for the angles still to come (0.16 s at 100 Hz)."""


@dataclass(frozen=True)
class PairedSample:
    """One finger's angle (rad) and gauge pressure (Pa) of one sample (stamp s, or None)."""

    finger: str
    theta: float
    pressure: float
    stamp: Optional[float]


class SamplePairing:
    """
    Pairs each finger's angle with the pressure of the same stamp.

    Parameters
    ----------
    fingers : iterable of str
        The fingers whose samples are paired.

    """

    def __init__(self, fingers: Iterable[str]) -> None:
        self._pressures: Dict[str, Deque[Tuple[Optional[float], float]]] = {
            f: deque(maxlen=PRESSURES_KEPT) for f in fingers}
        self._waiting: Dict[str, Optional[Tuple[float, float]]] = dict.fromkeys(
            self._pressures)
        self.waited = 0
        """Angles that came before their pressure and waited for it."""
        self.unmatched = 0
        """Angles whose own pressure never came (lost, or a source stamping its streams apart)."""

    def pressure(self, finger: str, pressure: float,
                 stamp: Optional[float]) -> List[PairedSample]:
        """
        Take a gauge pressure of ``finger`` (Pa), stamped ``stamp`` (s; None: unstamped).

        Returns the angle it completes, if one waited for it (or for a sample past it).
        """
        self._pressures[finger].append((stamp, pressure))
        waiting = self._waiting[finger]
        if waiting is None or stamp is None or stamp < waiting[0]:
            return []
        return [self._flush(finger)]

    def angle(self, finger: str, theta: float, stamp: Optional[float]) -> List[PairedSample]:
        """
        Take a bending angle of ``finger`` (rad), stamped ``stamp`` (s; None: unstamped).

        Returns the samples now complete, oldest first: an angle still waiting (its own
        pressure did not come) and this one once its pressure is in.  Nothing before the
        finger's first pressure.
        """
        out = []
        if self._waiting[finger] is not None:
            out.append(self._flush(finger))
        pressures = self._pressures[finger]
        if not pressures:
            return out
        if stamp is None:
            out.append(PairedSample(finger, theta, pressures[-1][1], None))
            return out
        for seen, pressure in reversed(pressures):
            if seen == stamp:
                out.append(PairedSample(finger, theta, pressure, stamp))
                return out
        self._waiting[finger] = (stamp, theta)
        self.waited += 1
        return out

    def _flush(self, finger: str) -> PairedSample:
        """Send the waiting angle with its own pressure, or the newest not newer than it."""
        stamp, theta = self._waiting[finger]
        self._waiting[finger] = None
        pressures = self._pressures[finger]
        stamped = [(seen, pressure) for seen, pressure in pressures if seen is not None]
        before = [sample for sample in stamped if sample[0] <= stamp]
        if before:
            seen, chosen = max(before, key=lambda sample: sample[0])
            if seen == stamp:
                return PairedSample(finger, theta, chosen, stamp)
        elif stamped:       # every pressure kept is newer: the nearest of them
            chosen = min(stamped, key=lambda sample: sample[0])[1]
        else:
            chosen = pressures[-1][1]
        self.unmatched += 1
        return PairedSample(finger, theta, chosen, stamp)
