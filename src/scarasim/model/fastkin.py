"""Compiled batch kinematics: FK to 4x4 and closed-form IK for large batches.

``kinematics.fk`` and ``kinematics.ik`` hand batches of at least :data:`MIN_BATCH` items to
these; results equal the numpy code's to rounding (tests).  FK uses a polynomial sincos that
the compiler vectorizes; IK computes its two atan2 calls with numpy's SIMD arctan2 on chunks
that stay in cache, between two compiled passes.
"""

from __future__ import annotations

import math

import numpy as np

from ..common.jit import jit_exact, jit_exact_inline
from .ik_types import LIMIT_TOL, IKBatch, elbow_branches

MIN_BATCH = 2048  # below this the numpy code is as fast and needs no compiler
CHUNK = 16384  # IK chunk: six float64 buffers of this size stay in L2 cache

# sin and cos together: Cody-Waite reduction by pi/2 and the fdlibm kernels (error <= 1 ulp for
# |x| < 1e5 rad).  Pure arithmetic, so it inlines and vectorizes where libm calls cannot.
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_INVPIO2 = 6.36619772367581382433e-01
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@jit_exact_inline
def sincos(x):
    """(sin x, cos x) to within 1 ulp for |x| < 1e5."""
    k = np.rint(x * _INVPIO2)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_2T
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    q = np.int64(k) & 3
    ss = c if q & 1 else s
    cc = s if q & 1 else c
    return ss * (1.0 - 2.0 * ((q >> 1) & 1)), cc * (1.0 - 2.0 * (((q + 1) >> 1) & 1))



@jit_exact
def _fk_kernel(q, L1, L2, d1, d4, T):
    for n in range(q.shape[0]):
        t1 = q[n, 0]
        t12 = t1 + q[n, 1]
        s1, c1 = sincos(t1)
        s12, c12 = sincos(t12)
        sp, cp = sincos(t12 + q[n, 3])
        T[n, 0, 0] = cp
        T[n, 0, 1] = sp
        T[n, 0, 2] = 0.0
        T[n, 0, 3] = L1 * c1 + L2 * c12
        T[n, 1, 0] = sp
        T[n, 1, 1] = -cp
        T[n, 1, 2] = 0.0
        T[n, 1, 3] = L1 * s1 + L2 * s12
        T[n, 2, 0] = 0.0
        T[n, 2, 1] = 0.0
        T[n, 2, 2] = -1.0
        T[n, 2, 3] = d1 - q[n, 2] - d4
        T[n, 3, 0] = 0.0
        T[n, 3, 1] = 0.0
        T[n, 3, 2] = 0.0
        T[n, 3, 3] = 1.0


def fk(robot, q) -> np.ndarray:
    """Eq. 5 for q of shape (..., 4), compiled; same result as :func:`kinematics.fk`."""
    q = np.asarray(q, dtype=float)
    flat = np.ascontiguousarray(q.reshape(-1, 4))
    T = np.empty((flat.shape[0], 4, 4))
    g = robot.geometry
    _fk_kernel(flat, g.L1, g.L2, g.d1, g.d4, T)
    return T.reshape(q.shape[:-1] + (4, 4))


@jit_exact
def _ik_pass1(p, L1, L2, sign, s2, c2, ny, nx, reach):
    """Eq. 12-13 and the arguments of the atan2 of eq. 20-22."""
    k = 1.0 / (2.0 * L1 * L2)
    c0 = L1 * L1 + L2 * L2
    for n in range(p.shape[0]):
        x = p[n, 0]
        y = p[n, 1]
        c = (x * x + y * y - c0) * k
        reach[n] = abs(c) <= 1.0 + 1e-12 and math.isfinite(c) and math.isfinite(p[n, 2]) \
            and math.isfinite(p[n, 3])
        c = min(max(c, -1.0), 1.0)
        s = sign * math.sqrt(1.0 - c * c)
        a = L1 + L2 * c
        s2[n] = s
        c2[n] = c
        ny[n] = a * y - L2 * s * x
        nx[n] = a * x + L2 * s * y


@jit_exact
def _ik_pass2(p, d1, d4, lo, hi, tol, t1a, t2a, reach, q, within):
    """d3 (eq. 23), theta4 wrapped into its range (eq. 25-27), NaN where unreachable, limits."""
    two_pi = 2.0 * math.pi
    for n in range(p.shape[0]):
        t1 = t1a[n]
        t2 = t2a[n]
        t4 = p[n, 3] - t1 - t2
        base = math.pi - (math.pi - t4) % two_pi  # (-pi, pi], as kinematics._wrap_theta4
        t4 = base
        if not (lo[3] - tol <= base <= hi[3] + tol):
            if lo[3] - tol <= base + two_pi <= hi[3] + tol:
                t4 = base + two_pi
            elif lo[3] - tol <= base - two_pi <= hi[3] + tol:
                t4 = base - two_pi
        d3 = d1 - p[n, 2] - d4
        if reach[n]:
            q[n, 0] = t1
            q[n, 1] = t2
            q[n, 2] = d3
            q[n, 3] = t4
            ok = True
            for j in range(4):
                if not (lo[j] - tol <= q[n, j] <= hi[j] + tol):
                    ok = False
            within[n] = ok
        else:
            q[n, 0] = np.nan
            q[n, 1] = np.nan
            q[n, 2] = np.nan
            q[n, 3] = np.nan
            within[n] = False


def ik_branch(robot, p: np.ndarray, sign: float):
    """One elbow branch for targets p (N, 4): (q (N, 4), reachable (N,), within_limits (N,))."""
    p = np.ascontiguousarray(p, dtype=float)
    n = p.shape[0]
    g = robot.geometry
    lo = np.array(robot.limits.lower)
    hi = np.array(robot.limits.upper)
    q = np.empty((n, 4))
    reach = np.empty(n, dtype=bool)
    within = np.empty(n, dtype=bool)
    buf = np.empty((6, min(CHUNK, n)))
    for s in range(0, n, CHUNK):
        e = min(s + CHUNK, n)
        s2, c2, ny, nx, t1, t2 = (buf[j, : e - s] for j in range(6))
        _ik_pass1(p[s:e], g.L1, g.L2, sign, s2, c2, ny, nx, reach[s:e])
        np.arctan2(s2, c2, out=t2)  # (14)
        np.arctan2(ny, nx, out=t1)  # (20-22)
        _ik_pass2(p[s:e], g.d1, g.d4, lo, hi, LIMIT_TOL, t1, t2, reach[s:e], q[s:e],
                  within[s:e])
    return q, reach, within


def ik(robot, targets, *, elbow: str = "both"):
    """Batch IK of (x, y, z, phi) targets (..., 4), compiled; as :func:`kinematics.ik`."""
    names = elbow_branches(elbow)
    p = np.asarray(targets, dtype=float)
    flat = p.reshape(-1, 4)
    res = [ik_branch(robot, flat, 1.0 if b == "pos" else -1.0) for b in names]
    lead = p.shape[:-1]
    if len(names) == 1:
        q, reach, within = res[0]
        return IKBatch(q=q.reshape(lead + (4,)), reachable=reach.reshape(lead),
                       within_limits=within.reshape(lead))
    q = np.stack([r[0] for r in res], axis=-2).reshape(lead + (2, 4))
    reach = np.stack([r[1] for r in res], axis=-1).reshape(lead + (2,))
    within = np.stack([r[2] for r in res], axis=-1).reshape(lead + (2,))
    return IKBatch(q=q, reachable=reach, within_limits=within)
