"""Where the board lies on the robot's table: the rigid map from the program's board frame to
the robot's base frame, given (``origin``, ``rotation_deg``) or fitted to fiducials.

A fiducial is a mark whose board coordinates are known (``nominal``) and whose position the
robot's camera or probe measured in the base frame (``measured``).  Two or three of them give
the rotation and translation in the least-squares sense (the 2-D Kabsch / Procrustes solution,
no scaling); the residual left at each fiducial is reported, never hidden.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Placement:
    """base = origin + R(rotation) board.  ``residuals_m``: per fiducial |fit - measured|
    (empty when the placement was given)."""

    origin: tuple[float, float] = (0.0, 0.0)  # m
    rotation_rad: float = 0.0
    residuals_m: tuple[float, ...] = ()

    def apply(self, xy) -> np.ndarray:
        """Board (n, 2) -> base frame (n, 2), m."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        return np.column_stack([self.origin[0] + c * xy[:, 0] - s * xy[:, 1],
                                self.origin[1] + s * xy[:, 0] + c * xy[:, 1]])

    @property
    def rms_residual_m(self) -> float:
        r = np.asarray(self.residuals_m)
        return float(np.sqrt(np.mean(r * r))) if r.size else 0.0

    def as_dict(self) -> dict:
        return {"origin_m": list(self.origin), "rotation_deg": math.degrees(self.rotation_rad),
                "fiducial_residuals_mm": [1e3 * r for r in self.residuals_m],
                "fiducial_rms_residual_mm": 1e3 * self.rms_residual_m}


def fit_fiducials(nominal, measured) -> Placement:
    """The rotation and translation that best map the nominal (board) points onto the
    measured (base) ones, least squares: rotation from the cross-covariance of the centred
    point sets, translation from the centroids."""
    a = np.asarray(nominal, dtype=float)
    b = np.asarray(measured, dtype=float)
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    da, db = a - ca, b - cb
    # the angle maximizing sum b_i . R a_i: atan2 of the summed cross and dot products
    theta = math.atan2(float(np.sum(da[:, 0] * db[:, 1] - da[:, 1] * db[:, 0])),
                       float(np.sum(da[:, 0] * db[:, 0] + da[:, 1] * db[:, 1])))
    c, s = math.cos(theta), math.sin(theta)
    origin = cb - np.array([c * ca[0] - s * ca[1], s * ca[0] + c * ca[1]])
    fitted = Placement(origin=(float(origin[0]), float(origin[1])), rotation_rad=theta)
    res = np.hypot(*(fitted.apply(a) - b).T)
    return Placement(origin=fitted.origin, rotation_rad=theta,
                     residuals_m=tuple(float(r) for r in res))
