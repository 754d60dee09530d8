"""What inverse kinematics returns, shared by ``kinematics`` (numpy) and ``fastkin`` (compiled
batches): the batch result, the elbow branches and the joint-limit tolerance.  In a module of
their own so that fastkin needs nothing from kinematics, which hands it the large batches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import InputError

#: Joint values this close outside a limit still count as within it (rounding of IK output).
LIMIT_TOL = 1e-9

ELBOWS = ("pos", "neg")


@dataclass(frozen=True)
class IKBatch:
    """IK of a batch of targets.  ``q`` is NaN where unreachable.

    For ``elbow="both"`` the axis before the last indexes the branch, ``[pos, neg]``:
    ``q`` has shape (..., 2, 4) and the masks (..., 2); otherwise (..., 4) and (...,).
    """

    q: np.ndarray
    reachable: np.ndarray
    within_limits: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """Reachable and within every joint limit."""
        return self.reachable & self.within_limits


def elbow_branches(elbow: str) -> tuple[str, ...]:
    """The branches an ``elbow`` argument asks for: "both" -> ("pos", "neg"), else (elbow,)."""
    if elbow == "both":
        return ELBOWS
    if elbow in ELBOWS:
        return (elbow,)
    raise InputError(f"elbow must be 'pos', 'neg' or 'both'; got {elbow!r}")
