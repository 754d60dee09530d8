"""Forward, inverse, velocity and acceleration kinematics (docs/model.md, eq. 1-41).

Conventions: ``q = (theta1, theta2, d3, theta4)`` in rad, rad, m, rad; the tool pose is
``(x, y, z, phi)`` with ``phi = theta1 + theta2 + theta4`` (eq. 25-27) and the tool z axis
pointing down (eq. 5).  Every function broadcasts over leading batch axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..common.errors import InputError, JointLimitError, SingularityError, UnreachableError
from .ik_types import ELBOWS, LIMIT_TOL, IKBatch, elbow_branches  # noqa: F401 (ELBOWS re-exported)
from .scalarkin import fk_single, ik_single, within

#: |sin theta2| below this is treated as singular (det J = L1 L2 sin theta2).  At 1e-6 a unit
#: tool speed in the worst direction asks theta1 for 1 / (L1 |sin theta2|) = 1e6 / L1 rad/s:
#: no physical motion asks for that.
SINGULAR_SIN_TOL = 1e-6


def _as_q(q, name: str = "q") -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] not in (3, 4):
        raise InputError(f"{name} must have shape (4,) or (..., 4) "
                         f"(theta1, theta2, d3, theta4); got shape {q.shape}")
    return q


def fk(robot, q) -> np.ndarray:
    """Tool pose ``base_from_tool`` (eq. 5, extended by d1 and d4).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (4,) or (..., 4)
        (theta1, theta2, d3, theta4) in rad, rad, m, rad.

    Returns
    -------
    T : ndarray, shape (4, 4) or (..., 4, 4)
        ``[[c_phi, s_phi, 0, x], [s_phi, -c_phi, 0, y], [0, 0, -1, z], [0, 0, 0, 1]]`` with
        ``phi = theta1 + theta2 + theta4``, ``x = L1 c1 + L2 c12``, ``z = d1 - d3 - d4``.

    >>> from scarasim import load_robot
    >>> fk(load_robot("paper"), [0, 0, 0.01, 0])[:3, 3].round(6).tolist()
    [0.4, 0.0, -0.01]
    """
    single = fk_single(robot, q)  # one pose: plain floats, 16 -> 2 µs
    if single is not None:
        return single
    q = _as_q(q)
    if q.shape[-1] != 4:
        raise InputError(f"fk needs all four joints (theta1, theta2, d3, theta4); got {q.shape}")
    if _use_compiled(q):
        from . import fastkin

        return fastkin.fk(robot, q)
    return _fk_numpy(robot, q)


def _use_compiled(a: np.ndarray) -> bool:
    """Large batches go to the compiled kernels (fastkin); numba loads only then."""
    if a.ndim < 2 or a.size // 4 < 2048:
        return False
    from ..common.jit import COMPILED

    return COMPILED


def _fk_numpy(robot, q: np.ndarray) -> np.ndarray:
    g = robot.geometry
    t1, t2, d3, t4 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    t12 = t1 + t2
    phi = t12 + t4
    T = np.zeros(q.shape[:-1] + (4, 4))
    c, s = np.cos(phi), np.sin(phi)
    T[..., 0, 0] = c
    T[..., 0, 1] = s
    T[..., 1, 0] = s
    T[..., 1, 1] = -c
    T[..., 2, 2] = -1.0
    T[..., 0, 3] = g.L1 * np.cos(t1) + g.L2 * np.cos(t12)
    T[..., 1, 3] = g.L1 * np.sin(t1) + g.L2 * np.sin(t12)
    T[..., 2, 3] = g.d1 - d3 - g.d4
    T[..., 3, 3] = 1.0
    return T


def tool_pose(robot, q) -> np.ndarray:
    """Tool pose as ``(x, y, z, phi)``, shape (..., 4); phi is not wrapped (continuous in time).

    >>> from scarasim import load_robot
    >>> tool_pose(load_robot("paper"), [0, math.pi / 2, 0, 0]).round(6).tolist()
    [0.25, 0.15, 0.0, 1.570796]
    """
    q = _as_q(q)
    g = robot.geometry
    t1, t2 = q[..., 0], q[..., 1]
    t4 = q[..., 3] if q.shape[-1] == 4 else np.zeros_like(t1)
    out = np.empty(q.shape[:-1] + (4,))
    out[..., 0] = g.L1 * np.cos(t1) + g.L2 * np.cos(t1 + t2)
    out[..., 1] = g.L1 * np.sin(t1) + g.L2 * np.sin(t1 + t2)
    out[..., 2] = g.d1 - q[..., 2] - g.d4
    out[..., 3] = t1 + t2 + t4
    return out


# --------------------------------------------------------------------------- inverse kinematics


@dataclass(frozen=True)
class IKSolution:
    """One IK solution for a single target."""

    elbow: str  # "pos" (theta2 >= 0) or "neg"
    q: np.ndarray  # (4,)
    within_limits: bool
    violations: tuple[str, ...]  # one text per joint outside its limits


def _split_target(target) -> tuple[np.ndarray, bool]:
    """Target(s) as (..., 4) of (x, y, z, phi); second value: was it a single target?

    A 4x4 homogeneous pose is recognised by its last row (0, 0, 0, 1); a (4, 4) array with
    any other last row is read as four (x, y, z, phi) targets.
    """
    a = np.asarray(target, dtype=float)
    if a.ndim >= 2 and a.shape[-2:] == (4, 4) and np.all(a[..., 3, :] == (0.0, 0.0, 0.0, 1.0)):
        phi = np.arctan2(a[..., 1, 0], a[..., 0, 0])
        xyzphi = np.stack([a[..., 0, 3], a[..., 1, 3], a[..., 2, 3], phi], axis=-1)
        return xyzphi, a.ndim == 2
    if a.ndim == 0 or a.shape[-1] != 4:
        raise InputError(f"IK target must be (x, y, z, phi), a 4x4 pose, or a batch of either; "
                         f"got shape {a.shape}")
    return a, a.ndim == 1


def _wrap_theta4(robot, t4: np.ndarray) -> np.ndarray:
    """theta4 into (-pi, pi], then shifted by 2 pi where that brings it inside the limits."""
    lo, hi = robot.limits.theta4
    base = np.pi - np.mod(np.pi - t4, 2.0 * np.pi)
    out = base.copy()
    inside = (base >= lo - LIMIT_TOL) & (base <= hi + LIMIT_TOL)
    for shift in (2.0 * np.pi, -2.0 * np.pi):
        cand = base + shift
        take = ~inside & (cand >= lo - LIMIT_TOL) & (cand <= hi + LIMIT_TOL)
        out = np.where(take, cand, out)
        inside |= take
    return out


def _ik_branch(robot, p: np.ndarray, sign: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 12-27 for one elbow branch: (q (..., 4), reachable (...,))."""
    g = robot.geometry
    x, y, z, phi = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    c2 = (x * x + y * y - g.L1 ** 2 - g.L2 ** 2) / (2.0 * g.L1 * g.L2)  # (12)
    reachable = np.abs(c2) <= 1.0 + 1e-12
    c2 = np.clip(c2, -1.0, 1.0)
    s2 = sign * np.sqrt(1.0 - c2 * c2)  # (13)
    t2 = np.arctan2(s2, c2)  # (14)
    a = g.L1 + g.L2 * c2
    t1 = np.arctan2(a * y - g.L2 * s2 * x, a * x + g.L2 * s2 * y)  # (20-22)
    d3 = g.d1 - z - g.d4  # (23)
    with np.errstate(invalid="ignore"):  # NaN targets in a batch stay NaN, marked unreachable
        t4 = _wrap_theta4(robot, phi - t1 - t2)  # (25-27)
    q = np.stack([t1, t2, d3, t4], axis=-1)
    reachable &= np.all(np.isfinite(p), axis=-1)
    q[~reachable] = np.nan
    return q, reachable


def within_limits(robot, q) -> np.ndarray:
    """True where every joint of q (shape (..., 4) or (..., 3)) lies within its limits."""
    q = _as_q(q)
    n = q.shape[-1]
    lo = np.asarray(robot.limits.lower[:n])
    hi = np.asarray(robot.limits.upper[:n])
    return np.all((q >= lo - LIMIT_TOL) & (q <= hi + LIMIT_TOL), axis=-1)


def limit_violations(robot, q) -> tuple[str, ...]:
    """Texts naming each joint of a single q outside its limits, with value and range."""
    q = np.asarray(q, dtype=float)
    out = []
    for j, name in enumerate(("theta1", "theta2", "d3", "theta4")[: q.shape[-1]]):
        lo, hi = robot.limits.lower[j], robot.limits.upper[j]
        v = float(q[j])
        if not (lo - LIMIT_TOL <= v <= hi + LIMIT_TOL):
            if name == "d3":
                out.append(f"d3 = {v:.6g} m outside [{lo:g}, {hi:g}] m")
            else:
                out.append(f"{name} = {math.degrees(v):.4g} deg outside "
                           f"[{math.degrees(lo):.4g}, {math.degrees(hi):.4g}] deg")
    return tuple(out)


def ik(robot, target, *, elbow: str = "both"):
    """Closed-form inverse kinematics of position (docs/model.md, eq. 10-27).

    Parameters
    ----------
    target : array_like
        ``(x, y, z, phi)`` (shape (4,)), a 4x4 pose, or a batch: (..., 4) or (..., 4, 4).
    elbow : {"both", "pos", "neg"}, keyword-only
        Branch by the sign of theta2.

    Returns
    -------
    list of IKSolution, for a single target (branches in the order pos, neg); raises
    :class:`UnreachableError` when the target lies outside the reachable annulus and
    :class:`JointLimitError` when every requested solution breaks a joint limit.

    IKBatch, for a batch: NaN where unreachable, masks instead of errors.

    >>> from scarasim import load_robot
    >>> [s.q.round(4).tolist() for s in ik(load_robot("paper"), [0.25, 0.15, 0.0, 0.0])]
    [[0.0, 1.5708, 0.0, -1.5708], [1.0808, -1.5708, 0.0, 0.49]]
    """
    names = elbow_branches(elbow)
    fast = _ik_single_fast(robot, target, names)
    if fast is not None:
        return fast
    p, single = _split_target(target)
    if single and not np.all(np.isfinite(p)):
        raise InputError(f"IK target must be finite; got {p.tolist()}")
    if not single and _use_compiled(p):
        from . import fastkin

        return fastkin.ik(robot, p, elbow=elbow)
    if not single:
        return _ik_batch_numpy(robot, p, elbow)
    return _ik_single_numpy(robot, p, names)


def _ik_single_numpy(robot, p, names) -> list[IKSolution]:
    """One target through numpy: every error of a single target is raised here."""
    p = np.asarray(p, dtype=float)
    results = [_ik_branch(robot, p, 1.0 if b == "pos" else -1.0) for b in names]
    if not results[0][1]:
        raise UnreachableError(_unreachable_text(robot, p))
    sols = []
    for b, (q, _) in zip(names, results):
        v = limit_violations(robot, q)
        sols.append(IKSolution(elbow=b, q=q, within_limits=not v, violations=v))
    if not any(s.within_limits for s in sols):
        detail = "; ".join(f"elbow {s.elbow}: {', '.join(s.violations)}" for s in sols)
        raise JointLimitError(f"target {_fmt_target(p)} is reachable but every solution breaks "
                              f"a joint limit: {detail}")
    return sols


def _ik_single_fast(robot, target, names) -> list[IKSolution] | None:
    """One plain target with a solution within the limits, on floats (136 -> 7 µs); None
    sends everything else (errors included) down the numpy path."""
    qs = ik_single(robot, target, [1.0 if b == "pos" else -1.0 for b in names])
    if qs is None:
        return None
    sols = []
    for b, q in zip(names, qs):
        v = () if within(robot, q) else limit_violations(robot, np.array(q))
        sols.append(IKSolution(elbow=b, q=np.array(q), within_limits=not v, violations=v))
    return sols if any(s.within_limits for s in sols) else None


def _ik_batch_numpy(robot, p: np.ndarray, elbow: str) -> IKBatch:
    """Batch IK in numpy (small batches; the reference for fastkin.ik)."""
    names = elbow_branches(elbow)
    results = [_ik_branch(robot, p, 1.0 if b == "pos" else -1.0) for b in names]
    q = np.stack([r[0] for r in results], axis=-2)
    reach = np.stack([r[1] for r in results], axis=-1)
    lim = reach & within_limits(robot, np.nan_to_num(q))
    if len(names) == 1:
        q, reach, lim = q[..., 0, :], reach[..., 0], lim[..., 0]
    return IKBatch(q=q, reachable=reach, within_limits=lim)


def _fmt_target(p) -> str:
    return "(x, y, z, phi) = (" + ", ".join(f"{v:.6g}" for v in p) + ")"


def _unreachable_text(robot, p) -> str:
    g = robot.geometry
    r = math.hypot(p[0], p[1])
    r_in, r_out = abs(g.L1 - g.L2), g.L1 + g.L2
    if r > r_out:
        where = f"{r - r_out:.4g} m beyond the outer radius L1 + L2 = {r_out:.4g} m"
    else:
        where = f"{r_in - r:.4g} m inside the inner radius |L1 - L2| = {r_in:.4g} m"
    return (f"target {_fmt_target(p)} is unreachable: its distance from the base axis "
            f"r = {r:.6g} m is {where} (reachable: {r_in:.4g} m <= r <= {r_out:.4g} m)")


# --------------------------------------------------------------------------- differential kinematics


def jacobian(robot, q) -> np.ndarray:
    """Analytic Jacobian d(x, y, z, phi)/d(theta1, theta2, d3, theta4), shape (..., 4, 4).

    The upper-left 2x2 block is the planar J of eq. 28-37 (det = L1 L2 sin theta2).

    >>> from scarasim import load_robot
    >>> jacobian(load_robot("paper"), [0, math.pi / 2, 0, 0]).round(3)[:2, :2].tolist()
    [[-0.15, -0.15], [0.25, 0.0]]
    """
    q = _as_q(q)
    g = robot.geometry
    t1, t12 = q[..., 0], q[..., 0] + q[..., 1]
    J = np.zeros(q.shape[:-1] + (4, 4))
    J[..., 0, 0] = -g.L1 * np.sin(t1) - g.L2 * np.sin(t12)
    J[..., 0, 1] = -g.L2 * np.sin(t12)
    J[..., 1, 0] = g.L1 * np.cos(t1) + g.L2 * np.cos(t12)
    J[..., 1, 1] = g.L2 * np.cos(t12)
    J[..., 2, 2] = -1.0
    J[..., 3, [0, 1, 3]] = 1.0
    return J


def singular(robot, q) -> np.ndarray:
    """True where |sin theta2| < SINGULAR_SIN_TOL (arm stretched or folded)."""
    return np.abs(np.sin(_as_q(q)[..., 1])) < SINGULAR_SIN_TOL


def _planar_solve(robot, q: np.ndarray, rhs_x, rhs_y):
    """Solve J [a1, a2] = [rhs_x, rhs_y] with the planar Jacobian, by its closed-form inverse."""
    g = robot.geometry
    t1, t12 = q[..., 0], q[..., 0] + q[..., 1]
    det = g.L1 * g.L2 * np.sin(q[..., 1])
    j11 = -g.L1 * np.sin(t1) - g.L2 * np.sin(t12)
    j12 = -g.L2 * np.sin(t12)
    j21 = g.L1 * np.cos(t1) + g.L2 * np.cos(t12)
    j22 = g.L2 * np.cos(t12)
    with np.errstate(divide="ignore", invalid="ignore"):
        a1 = (j22 * rhs_x - j12 * rhs_y) / det
        a2 = (-j21 * rhs_x + j11 * rhs_y) / det
    return a1, a2


def _check_singular(robot, q: np.ndarray, out: np.ndarray, what: str) -> np.ndarray:
    sing = singular(robot, q)
    if q.ndim == 1:
        if sing:
            raise SingularityError(
                f"{what}: the arm is singular at theta2 = {q[1]:.6g} rad (|sin theta2| = "
                f"{abs(math.sin(q[1])):.3g} < {SINGULAR_SIN_TOL:g}: stretched or folded); "
                "no finite joint rates reach an arbitrary tool velocity there")
        return out
    out[sing] = np.nan
    return out


def _broadcast(*arrays):
    """Broadcast joint and tool arrays of shape (..., 4) together, or say why not."""
    if any(a.shape[-1] != 4 for a in arrays):
        raise InputError("q, qd and the tool rates must all have 4 components (theta1, theta2, "
                         f"d3, theta4 / x, y, z, phi); got shapes {[a.shape for a in arrays]}")
    try:
        return np.broadcast_arrays(*arrays)
    except ValueError:
        raise InputError(f"shapes {[a.shape for a in arrays]} do not broadcast together") from None


def ik_velocity(robot, q, xd) -> np.ndarray:
    """Joint velocities for a tool velocity (eq. 28-37).

    Parameters
    ----------
    q : (..., 4) joint position; xd : (..., 4) tool velocity (x', y', z', phi').

    Returns
    -------
    qd : (..., 4).  A single singular q raises SingularityError; in a batch its row is NaN.

    >>> from scarasim import load_robot
    >>> ik_velocity(load_robot("paper"), [0, math.pi / 2, 0, 0], [0, 0.25, -0.1, 0]).round(6).tolist()
    [1.0, -1.0, 0.1, 0.0]
    """
    q = _as_q(q)
    xd = np.asarray(xd, dtype=float)
    if xd.shape[-1:] != (4,):
        raise InputError(f"xd must be (x', y', z', phi') with shape (..., 4); got {xd.shape}")
    q, xd = _broadcast(q, xd)
    a1, a2 = _planar_solve(robot, q, xd[..., 0], xd[..., 1])
    with np.errstate(invalid="ignore"):  # inf - inf at an exact singularity: marked below
        out = np.stack([a1, a2, -xd[..., 2], xd[..., 3] - a1 - a2], axis=-1)
    return _check_singular(robot, q, out, "ik_velocity")


def jacobian_dot_qd(robot, q, qd) -> np.ndarray:
    """J'(q, q') q' for the planar part: the velocity-product term of eq. 38-41, (..., 2)."""
    g = robot.geometry
    t1, t12 = q[..., 0], q[..., 0] + q[..., 1]
    w1, w12 = qd[..., 0], qd[..., 0] + qd[..., 1]
    return np.stack([-g.L1 * np.cos(t1) * w1 ** 2 - g.L2 * np.cos(t12) * w12 ** 2,
                     -g.L1 * np.sin(t1) * w1 ** 2 - g.L2 * np.sin(t12) * w12 ** 2], axis=-1)


def ik_acceleration(robot, q, qd, xdd) -> np.ndarray:
    """Joint accelerations for a tool acceleration (eq. 38-41).

    ``[theta1'', theta2''] = J^-1 ([x'', y''] - J' [theta1', theta2'])``, ``d3'' = -z''``,
    ``theta4'' = phi'' - theta1'' - theta2''``.  Singular q: as :func:`ik_velocity`.

    >>> from scarasim import load_robot
    >>> ik_acceleration(load_robot("paper"), [0, math.pi / 2, 0, 0], [0, 0, 0, 0], [0, 0.25, 0, 0]).round(6).tolist()
    [1.0, -1.0, -0.0, 0.0]
    """
    q = _as_q(q)
    qd = _as_q(qd, "qd")
    xdd = np.asarray(xdd, dtype=float)
    if xdd.shape[-1:] != (4,):
        raise InputError(f"xdd must be (x'', y'', z'', phi'') with shape (..., 4); got {xdd.shape}")
    q, qd, xdd = _broadcast(q, qd, xdd)
    jd = jacobian_dot_qd(robot, q, qd)
    a1, a2 = _planar_solve(robot, q, xdd[..., 0] - jd[..., 0], xdd[..., 1] - jd[..., 1])
    with np.errstate(invalid="ignore"):  # inf - inf at an exact singularity: marked below
        out = np.stack([a1, a2, -xdd[..., 2], xdd[..., 3] - a1 - a2], axis=-1)
    return _check_singular(robot, q, out, "ik_acceleration")


# --------------------------------------------------------------------------- workspace


@dataclass(frozen=True)
class Workspace:
    """Reach of the tool point with the joint limits taken into account."""

    r_min: float  # m, smallest distance from the base axis
    r_max: float  # m
    z_min: float  # m
    z_max: float  # m
    theta1_range: tuple[float, float]  # rad


def _cos_range(lo: float, hi: float) -> tuple[float, float]:
    """(min, max) of cos over [lo, hi]."""
    vals = [math.cos(lo), math.cos(hi)]
    k = math.ceil(lo / math.pi)
    while k * math.pi <= hi:
        vals.append(1.0 if k % 2 == 0 else -1.0)
        k += 1
    return min(vals), max(vals)


def workspace(robot) -> Workspace:
    """Radial and vertical range of the tool point, joint limits included.

    >>> from scarasim import load_robot
    >>> w = workspace(load_robot("paper"))
    >>> round(w.r_min, 4), round(w.r_max, 4), w.z_min, w.z_max
    (0.1416, 0.4, -0.075, 0.0)
    """
    g = robot.geometry
    cmin, cmax = _cos_range(*robot.limits.theta2)
    r = lambda c: math.sqrt(max(g.L1 ** 2 + g.L2 ** 2 + 2 * g.L1 * g.L2 * c, 0.0))  # noqa: E731
    d3lo, d3hi = robot.limits.d3
    return Workspace(r_min=r(cmin), r_max=r(cmax), z_min=g.d1 - d3hi - g.d4,
                     z_max=g.d1 - d3lo - g.d4, theta1_range=robot.limits.theta1)


def reachable_xy(robot, x, y) -> np.ndarray:
    """True where the tool point (x, y) is reached on some elbow branch within the limits of
    theta1 and theta2 (d3 and theta4 do not constrain x, y)."""
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    p = np.stack([x, y, np.zeros_like(x), np.zeros_like(x)], axis=-1)
    ok = np.zeros(x.shape, dtype=bool)
    lo, hi = np.asarray(robot.limits.lower[:2]), np.asarray(robot.limits.upper[:2])
    for sign in (1.0, -1.0):
        q, reach = _ik_branch(robot, p, sign)
        qq = np.nan_to_num(q[..., :2])
        ok |= reach & np.all((qq >= lo - LIMIT_TOL) & (qq <= hi + LIMIT_TOL), axis=-1)
    return ok


# --------------------------------------------------------------------------- D-H form of eq. 5

def dh_table(robot) -> list[dict]:
    """Standard D-H rows (theta, d, a, alpha) whose product, times the fixed tool flip Rx(pi),
    is eq. 5.  Joint 3 enters as d = -d3 because d3 grows downward while the D-H z axes point
    up; the flip sits at the tool frame (a flip after joint 2 would turn theta4 the other way,
    against eq. 25-27: docs/model.md "Forward kinematics")."""
    g = robot.geometry
    return [
        dict(joint="1 (R)", theta="theta1", d=f"{g.d1:g}", a=f"{g.L1:g}", alpha="0"),
        dict(joint="2 (R)", theta="theta2", d="0", a=f"{g.L2:g}", alpha="0"),
        dict(joint="3 (P)", theta="0", d="-d3", a="0", alpha="0"),
        dict(joint="4 (R)", theta="theta4", d=f"{-g.d4 + 0.0:g}", a="0", alpha="0"),
        dict(joint="tool", theta="0", d="0", a="0", alpha="pi"),
    ]


def _dh(theta, d, a, alpha) -> np.ndarray:
    ct, st, ca, sa = np.cos(theta), np.sin(theta), math.cos(alpha), math.sin(alpha)
    T = np.zeros(np.shape(theta) + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, d
    T[..., 3, 3] = 1.0
    return T


def fk_dh(robot, q) -> np.ndarray:
    """Eq. 5 as the product of the D-H transforms of :func:`dh_table` (a second route to fk)."""
    q = _as_q(q)
    g = robot.geometry
    zero = np.zeros(q.shape[:-1])
    T = _dh(q[..., 0], g.d1 + zero, g.L1, 0.0)
    T = T @ _dh(q[..., 1], zero, g.L2, 0.0)
    T = T @ _dh(zero, -q[..., 2], 0.0, 0.0)
    T = T @ _dh(q[..., 3], -g.d4 + zero, 0.0, 0.0)
    return T @ _dh(zero, zero, 0.0, math.pi)
