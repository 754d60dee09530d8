"""Single-pose fast paths of ``kinematics.fk`` and ``kinematics.ik`` in plain Python floats.

One pose through numpy costs 16 µs (fk) and 136 µs (ik) of array set-up; the same formulas on
floats cost a few µs.  Each function returns None for anything but the plain case (a sequence or
1-D array of four finite numbers; for IK a reachable target), and the caller then takes the numpy
path, so bad input meets the same errors as before.  The arithmetic is the numpy code's, operation
for operation: math.cos/sin/sqrt round as numpy's do here, and the atan2 calls go through
np.arctan2 (numpy's SIMD arctan2 differs from math.atan2 by up to 1 ulp), so IK agrees with the
batch path bit for bit (tests/test_speed_kinematics.py).
"""

from __future__ import annotations

import math

import numpy as np

from .ik_types import LIMIT_TOL

_TWO_PI = 2.0 * math.pi
_FK_CONSTANT = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0],
                         [0.0, 0.0, 0.0, 1.0]])


def four_floats(v) -> tuple[float, float, float, float] | None:
    """A single pose as four Python floats, or None for anything else (batches, 4x4, bad)."""
    if type(v) is np.ndarray:
        if v.shape != (4,) or v.dtype.kind not in "fiub":
            return None
        v = v.tolist()
    elif type(v) not in (list, tuple) or len(v) != 4:
        return None
    try:
        a, b, c, d = v
        return float(a), float(b), float(c), float(d)
    except (TypeError, ValueError):
        return None


def fk_single(robot, q) -> np.ndarray | None:
    """Eq. 5 for one q, as ``kinematics._fk_numpy``; None where the numpy path must decide."""
    v = four_floats(q)
    if v is None:
        return None
    t1, t2, d3, t4 = v
    t12 = t1 + t2
    phi = t12 + t4
    g = robot.geometry
    try:
        c, s = math.cos(phi), math.sin(phi)
        x = g.L1 * math.cos(t1) + g.L2 * math.cos(t12)
        y = g.L1 * math.sin(t1) + g.L2 * math.sin(t12)
    except ValueError:  # an infinite angle: numpy answers NaN with a warning
        return None
    T = _FK_CONSTANT.copy()  # setting 7 entries of a copy is twice as fast as np.array(lists)
    T[0, 0] = c
    T[0, 1] = s
    T[0, 3] = x
    T[1, 0] = s
    T[1, 1] = -c
    T[1, 3] = y
    T[2, 3] = g.d1 - d3 - g.d4
    return T


def _wrap_theta4(t4: float, lo: float, hi: float) -> float:
    """As ``kinematics._wrap_theta4`` for one value."""
    base = math.pi - (math.pi - t4) % _TWO_PI
    if lo - LIMIT_TOL <= base <= hi + LIMIT_TOL:
        return base
    for cand in (base + _TWO_PI, base - _TWO_PI):
        if lo - LIMIT_TOL <= cand <= hi + LIMIT_TOL:
            return cand
    return base


def ik_single(robot, target, signs) -> list[tuple[float, float, float, float]] | None:
    """Eq. 12-27 for one reachable target and each elbow sign (+1 pos, -1 neg); None where the
    numpy path must decide (not a plain four-number target, not finite, or unreachable)."""
    p = four_floats(target)
    if p is None:
        return None
    x, y, z, phi = p
    if not (math.isfinite(x + y) and math.isfinite(z + phi)):  # inf - inf is NaN: not finite
        return None
    g = robot.geometry
    L1, L2 = g.L1, g.L2
    c2 = (x * x + y * y - L1 ** 2 - L2 ** 2) / (2.0 * L1 * L2)  # (12)
    if not abs(c2) <= 1.0 + 1e-12:
        return None
    c2 = min(max(c2, -1.0), 1.0)
    a = L1 + L2 * c2
    root = math.sqrt(1.0 - c2 * c2)
    num, den = [], []  # the atan2 arguments of (14), then of (20-22), per branch
    for sign in signs:
        s2 = sign * root  # (13)
        num.append(s2)
        den.append(c2)
    for s2 in num[:]:
        num.append(a * y - L2 * s2 * x)
        den.append(a * x + L2 * s2 * y)
    angles = np.arctan2(num, den).tolist()
    n = len(signs)
    d3 = g.d1 - z - g.d4  # (23)
    lo, hi = robot.limits.theta4
    return [(t1, t2, d3, _wrap_theta4(phi - t1 - t2, lo, hi))  # (25-27)
            for t2, t1 in zip(angles[:n], angles[n:])]


def within(robot, q) -> bool:
    """Every joint of one q (four floats) within its limits, as ``kinematics.within_limits``."""
    lim = robot.limits
    t1, t2, d3, t4 = q
    return (lim.theta1[0] - LIMIT_TOL <= t1 <= lim.theta1[1] + LIMIT_TOL
            and lim.theta2[0] - LIMIT_TOL <= t2 <= lim.theta2[1] + LIMIT_TOL
            and lim.d3[0] - LIMIT_TOL <= d3 <= lim.d3[1] + LIMIT_TOL
            and lim.theta4[0] - LIMIT_TOL <= t4 <= lim.theta4[1] + LIMIT_TOL)
