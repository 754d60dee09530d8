"""Errors a user can cause and fix. The CLI prints them as one line and exits 2.

Every error names what is wrong and what is allowed; none of them is a bug in scarasim.
"""

from __future__ import annotations


class ScarasimError(Exception):
    """Base class of every user-facing error (bad input, unreachable target, ...)."""


class RobotFileError(ScarasimError, ValueError):
    """A robot file is missing a key, has a wrong type or an out-of-range value."""


class MissingDataError(ScarasimError):
    """The robot lacks a section a computation needs (e.g. inertial data for dynamics)."""


class UnreachableError(ScarasimError, ValueError):
    """An IK target lies outside the reachable workspace."""


class JointLimitError(ScarasimError, ValueError):
    """Every solution (or a reference) breaks a joint limit."""


class SingularityError(ScarasimError, ValueError):
    """The Jacobian is singular (arm stretched or folded: sin(theta2) ~ 0)."""


class InputError(ScarasimError, ValueError):
    """A malformed argument: wrong shape, NaN, non-positive time, unreadable file ..."""


class SimulationError(ScarasimError, RuntimeError):
    """A simulation failed (diverged, or the integrator gave up)."""
