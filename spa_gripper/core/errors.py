# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Typed exceptions raised by the spa_gripper core."""


class SpaGripperError(Exception):
    """Base class of every error the core raises on purpose."""


class ModelParameterError(SpaGripperError, ValueError):
    """A physical parameter is missing, non-finite or out of its sane range."""


class UnitsError(ModelParameterError):
    """A parameter is finite but implausible in SI units (likely mm, MPa, psi...)."""


class ConfigError(SpaGripperError, ValueError):
    """A configuration file or parameter set is malformed."""


class ControllerDesignError(SpaGripperError, RuntimeError):
    """A controller design failed its stability or margin checks."""


class InvalidReferenceError(SpaGripperError, ValueError):
    """A setpoint or reference is not finite or outside the finger's range."""


class NotReadyYet(InvalidReferenceError):
    """
    Refused for now: a spell shorter than the grace (a controller STALE, a sample gap).

    ``until`` is the time (s, the caller's clock) up to which the request may wait and
    be tried again; past it the refusal stands.
    """

    def __init__(self, message: str, until: float) -> None:
        super().__init__(message)
        self.until = until


class IdentificationError(SpaGripperError, ValueError):
    """Recorded data cannot be identified (malformed, no step, a fit that failed)."""


class RobustnessError(SpaGripperError, ValueError):
    """A robustness weight is malformed (unstable, non-minimum-phase) or cannot bound the data."""
