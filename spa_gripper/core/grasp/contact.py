# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""
Contact detection and contact-force estimation for one soft finger, without tactile sensors.

The physics: a free finger driven by the measured gauge pressure ``P`` bends
as the bending model says (``theta'' + 2 zeta wn theta' + wn^2 theta = b P``).
A finger that an object blocks bends less: the *bending deficit*
``d = theta_free - theta`` (the model driven by the measured pressure, minus
the measured angle) is the evidence of contact.  A lack of progress alone is
not: a finger whose controller does not act, or which has reached the
pressure ceiling, also stops, with no deficit.

:class:`ContactDetector` turns one finger's measurements into a
:class:`Verdict` per control period:

* ``CONTACT`` (after ``SUSPECT``): the deficit, led by its rate over ``lead``
  of the finger's damping time ``2 zeta / wn``, exceeds ``deficit`` plus
  ``deficit_fraction`` of the predicted bending (led alike), sustained for
  ``confirm``.  Since the prediction is driven by the measured pressure, the
  finger is being actuated (its pressure is well above what the free finger
  needs at its angle) and it is blocked.  The lead: the prediction follows the
  pressure through the finger's own slow dynamics, so the deficit of a blocked
  finger grows from zero while its force already rises; its rate says sooner
  (calibrated strawberry detected 303 -> 170 ms p50 after the touch, peak 69 ->
  64 % of its crush force: benchmarks/README.md, "Contact sooner");
* ``AT_CEILING``: the finger is free (no deficit) but its pressure is at the
  controllers' ceiling and it has stopped: it cannot close further;
* ``NOT_RESPONDING``: the finger lags its reference but neither its pressure
  nor its angle has progressed for ``response_timeout``: nobody is driving it;
* ``FREE`` otherwise.

**Contact-force model** (:meth:`ContactDetector.force`).  The finger is a
linear spring at its tip, of stiffness ``tip_stiffness`` (N/m): an obstacle
that holds the tip back by the arc ``L d`` from where the pressure would bend
it pushes on it with ``F = k_tip L d``, with the quasi-static deficit
``d = k_s P - theta - 2 zeta / wn theta'``: a finger pressed on an object is
stiffened by it and moves slowly, so its inertia matters little, but a soft object
that yields lets it bend on for seconds, and the part of the deficit the finger's
own damping takes then presses on nothing (without it the sponge read 24 % over its
true force at the end of a lift; with it 9.5 %: benchmarks/README.md, "Force while
an object yields").  The full free-finger dynamics (used for detection, where the
finger still moves freely) would lag every pressure change and under-read the force
by 20-30 % (measured; an inverse-dynamics estimate low-passed at 2-5 wn was tried
and was no better: it is noisier and the simulated contact's damping is not the
finger's).  Assumptions: contact at the tip; the object's own damping (a viscous
foam) is read as force; a linear
finger; the finger's static gain, the design's until :meth:`ContactDetector.calibrate`
sets a measured one (see :mod:`spa_gripper.core.grasp.calibration`: the gain error
times the free bending is the main error otherwise, 15 % of 90 deg is 13 deg, 0.5 N
on Design 1); the tip stiffness
is the finger's (an ASSUMPTION to calibrate on a rig with a force gauge).
Measured against the simulated plant's contact force: see
``test/test_contact.py`` and ``benchmarks/grasp_success.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional, Tuple

from spa_gripper.core.model.finger import BendingModel, RESPONSE_RESTART_GAP

DEFICIT_RATE_FILTER = 0.05
"""s: time constant of the low-pass on the deficit's rate (the coordinator's speed filter)."""

PREDICTION_STEP = 0.01
"""s: the longest Euler step of the free-bending prediction (a longer sample interval is
split; semi-implicit Euler on the finger's model stays accurate well below 1 / omega_n)."""


class Verdict(enum.StrEnum):
    """What one finger's measurements say in one control period."""

    FREE = 'FREE'
    SUSPECT = 'SUSPECT'
    CONTACT = 'CONTACT'
    AT_CEILING = 'AT_CEILING'
    NOT_RESPONDING = 'NOT_RESPONDING'


@dataclass(frozen=True)
class ContactConfig:
    """
    Thresholds of the contact rules (angles in rad, pressures in Pa, times in s).

    Attributes
    ----------
    length : float
        Finger length, m.
    ceiling_pressure : float
        The highest gauge pressure the controllers drive a finger to, Pa.
    deficit, deficit_fraction, confirm : float
        Contact: deficit over ``deficit`` + ``deficit_fraction`` x the predicted
        bending, for ``confirm`` s.
    lead : float
        Share of the finger's damping time ``2 zeta / wn`` over which the rule
        leads the deficit and the predicted bending by their rates (0: no lead).
    calibrated_deficit_fraction : float
        ``deficit_fraction`` of a calibrated finger (its prediction has no gain error
        to cover, so contact is seen sooner).
    tip_stiffness : float
        Finger tip stiffness, N/m (force model).
    ceiling_margin : float
        A pressure within this of the ceiling is "at the ceiling", Pa.
    stall_speed : float
        Slower than this is stopped, rad/s.
    ceiling_confirm : float
        At the ceiling and stopped for this long: cannot close further, s.
    response_lag : float
        A lag behind the reference over this asks for progress, rad.
    response_timeout : float
        No progress for this long while lagging: not responding, s.
    response_pressure, response_angle : float
        Progress: the pressure rose by this (Pa) or the angle by this (rad).

    """

    length: float
    ceiling_pressure: float
    deficit: float = math.radians(3.0)
    deficit_fraction: float = 0.2
    calibrated_deficit_fraction: float = 0.05
    confirm: float = 0.04
    lead: float = 0.5
    tip_stiffness: float = 25.0
    ceiling_margin: float = 3000.0
    stall_speed: float = 0.3
    ceiling_confirm: float = 0.3
    response_lag: float = math.radians(2.0)
    response_timeout: float = 1.0
    response_pressure: float = 2000.0
    response_angle: float = math.radians(1.0)

    def __post_init__(self) -> None:
        for name in ('length', 'ceiling_pressure', 'deficit', 'confirm', 'tip_stiffness',
                     'ceiling_margin', 'stall_speed', 'ceiling_confirm', 'response_lag',
                     'response_timeout', 'response_pressure', 'response_angle'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f'{name} must be positive and finite, got {value}')
        for name in ('deficit_fraction', 'calibrated_deficit_fraction'):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f'{name} must lie in [0, 1)')
        if not 0.0 <= self.lead <= 2.0:
            raise ValueError(f'lead must lie in [0, 2], got {self.lead}')


class ContactDetector:
    """
    One finger's free-bending prediction, contact rules and force estimate.

    Parameters
    ----------
    config : ContactConfig
        Thresholds.
    model : BendingModel
        The finger's nominal bending model (the controller's).

    """

    def __init__(self, config: ContactConfig, model: BendingModel) -> None:
        self.config = config
        self.model = model
        self.static_gain = model.static_gain
        """This finger's static gain, rad/Pa: the model's until :meth:`calibrate` sets it."""
        self.predicted = 0.0        # free bending driven by the measured pressure, rad
        self.predicted_rate = 0.0   # rad/s
        self.deficit_rate = 0.0     # low-passed rate of the deficit, rad/s
        self.theta = 0.0
        self.pressure = 0.0
        self.stamp: Optional[float] = None
        self.reset_rules()

    # -- prediction ---------------------------------------------------------------------
    def measure(self, theta: float, pressure: float, t: float) -> None:
        """
        Take one measurement: angle (rad), gauge pressure (Pa), time (s).

        Advances the free-bending model with the measured pressure (semi-implicit
        Euler over the sample interval, in steps of at most :data:`PREDICTION_STEP`; the
        first sample, and the first after a gap longer than ``RESPONSE_RESTART_GAP``
        (:mod:`~spa_gripper.core.model.finger`), starts it at rest at the measured
        angle).  ``t`` is when the sample was taken.  The deficit's rate is low-passed
        over :data:`DEFICIT_RATE_FILTER`.
        """
        if self.stamp is not None and t > self.stamp + RESPONSE_RESTART_GAP:
            self.stamp = None   # nothing known of the gap: start again from the finger
        if self.stamp is not None and t > self.stamp:
            before, dt = self.deficit, t - self.stamp
            self.predicted, self.predicted_rate = self.model.advance_response(
                self.predicted, self.predicted_rate, self.static_gain * pressure,
                dt, PREDICTION_STEP)
            rate = (self.predicted - theta - before) / dt
            self.deficit_rate += min(1.0, dt / DEFICIT_RATE_FILTER) * (rate - self.deficit_rate)
        elif self.stamp is None:
            self.predicted = theta
            self.predicted_rate = 0.0
            self.deficit_rate = 0.0
        self.theta, self.pressure, self.stamp = theta, pressure, t

    def calibrate(self, static_gain: float) -> None:
        """
        Use ``static_gain`` (rad/Pa, measured on this finger) for prediction and force.

        Raises
        ------
        ValueError
            For a non-finite or non-positive gain; nothing changes.

        """
        if not math.isfinite(static_gain) or static_gain <= 0.0:
            raise ValueError(f'static gain must be positive and finite, got {static_gain}')
        self.static_gain = float(static_gain)

    @property
    def calibrated(self) -> bool:
        """Whether the gain in use is a measured one, not the model's."""
        return self.static_gain != self.model.static_gain

    @property
    def free_bending(self) -> float:
        """Where the measured pressure would bend the free finger, rad."""
        return self.predicted

    @property
    def deficit(self) -> float:
        """Bending deficit: free bending minus measured angle, rad."""
        return self.free_bending - self.theta

    @property
    def lead_time(self) -> float:
        """How far ahead the contact rule looks, s: ``lead`` x ``2 zeta / wn``."""
        return self.config.lead * 2.0 * self.model.damping_ratio / self.model.omega_n

    @property
    def led_deficit(self) -> float:
        """Deficit led by its rate over :attr:`lead_time`, rad (what the rule judges)."""
        return self.deficit + self.lead_time * self.deficit_rate

    @property
    def threshold(self) -> float:
        """
        Led deficit above which the finger is blocked, rad.

        ``deficit`` plus the gain error's share (``deficit_fraction``, or the calibrated
        one) of the predicted bending led alike: a free finger whose gain is off shows
        that share of its bending as deficit, and of its bending rate as deficit rate.
        """
        cfg = self.config
        fraction = cfg.calibrated_deficit_fraction if self.calibrated else cfg.deficit_fraction
        led = self.free_bending + self.lead_time * max(self.predicted_rate, 0.0)
        return cfg.deficit + fraction * max(led, 0.0)

    @property
    def static_deficit(self) -> float:
        """Quasi-static bending deficit ``k_s P - theta``, rad."""
        return self.static_gain * self.pressure - self.theta

    def damping_deficit(self, speed: float) -> float:
        """
        Deficit the finger's own damping takes while it bends at ``speed``, rad.

        ``2 zeta / wn * speed`` (the model's damping): part of ``k_s P - theta`` that
        moves the finger and presses on nothing.

        Parameters
        ----------
        speed : float
            The finger's filtered angular speed, rad/s (> 0 closing).

        """
        return 2.0 * self.model.damping_ratio / self.model.omega_n * speed

    def force(self, speed: float = 0.0) -> float:
        """
        Estimated tip contact force, N: ``k_tip L max(k_s P - theta - damping, 0)``.

        Parameters
        ----------
        speed : float
            The finger's filtered angular speed, rad/s: its damping's share of the
            deficit (:meth:`damping_deficit`) is not force.

        """
        deficit = self.static_deficit - self.damping_deficit(speed)
        return self.config.tip_stiffness * self.config.length * max(deficit, 0.0)

    def static_pressure(self, angle: float) -> float:
        """Gauge pressure that holds the free finger at ``angle`` (this finger's gain), Pa."""
        return angle / self.static_gain

    # -- the rules ----------------------------------------------------------------------
    def reset_rules(self) -> None:
        """Forget suspicion and progress windows (a new grasp starts)."""
        self.verdict = Verdict.FREE
        self.suspect_since: Optional[float] = None
        self.contact_time: Optional[float] = None
        self.contact_angle: Optional[float] = None
        self._ceiling_since: Optional[float] = None
        self._window: Optional[Tuple[float, float, float]] = None

    def assess(self, t: float, speed: float, lag: float) -> Verdict:
        """
        Apply the rules to the latest measurement.

        Parameters
        ----------
        t : float
            Time, s.
        speed : float
            Filtered angular speed, rad/s.
        lag : float
            How far the finger is behind its reference, in the closing direction, rad.

        Returns
        -------
        Verdict
            ``CONTACT`` stays until :meth:`reset_rules`.

        """
        if self.verdict == Verdict.CONTACT:
            return self.verdict
        cfg = self.config
        # Only a finger in front of rest can be held back by an object between the fingers:
        # one bent back (a syringe below ambient, which the gauge sensor reads as 0 Pa) has
        # a deficit but touches nothing.
        blocked = self.theta > 0.0 and self.led_deficit > self.threshold
        if blocked:
            if self.suspect_since is None:
                self.suspect_since = t
            if t - self.suspect_since >= cfg.confirm:
                self.verdict = Verdict.CONTACT
                self.contact_time = self.suspect_since
                self.contact_angle = self.theta
                return self.verdict
            self.verdict = Verdict.SUSPECT
            return self.verdict
        self.suspect_since = None
        at_ceiling = self.pressure >= cfg.ceiling_pressure - cfg.ceiling_margin and \
            abs(speed) < cfg.stall_speed
        if at_ceiling:
            if self._ceiling_since is None:
                self._ceiling_since = t
            if t - self._ceiling_since >= cfg.ceiling_confirm:
                self.verdict = Verdict.AT_CEILING
                return self.verdict
        else:
            self._ceiling_since = None
        if lag <= cfg.response_lag:
            self._window = None
        elif self._window is None or self.pressure - self._window[1] >= cfg.response_pressure \
                or self.theta - self._window[2] >= cfg.response_angle:
            self._window = (t, self.pressure, self.theta)   # progress: a new window
        elif t - self._window[0] >= cfg.response_timeout:
            self.verdict = Verdict.NOT_RESPONDING
            return self.verdict
        self.verdict = Verdict.FREE
        return self.verdict

    def describe(self) -> str:
        """Angle, pressure and deficit in degrees and kPa, for messages."""
        return (f'{math.degrees(self.theta):.1f} deg at {self.pressure / 1e3:.1f} kPa, '
                f'deficit {math.degrees(self.deficit):.1f} deg, led '
                f'{math.degrees(self.led_deficit):.1f} deg (threshold '
                f'{math.degrees(self.threshold):.1f} deg)')
