"""Cartesian paths of the tool point: straight lines and circular arcs, through IK.

A path is a pose ``p(s) = (x, y, z, phi)`` over ``s in [0, 1]`` with its derivatives
``p_s``, ``p_ss`` (:class:`LinePath`, :class:`ArcPath`).  :func:`plan` turns one into a joint
:class:`~scarasim.motion.reference.Reference` on a chosen elbow branch:

1. the path is sampled densely and every sample is checked (:func:`check_path`): a path that
   leaves the workspace, crosses a singularity (``|sin theta2| < singular_tol``) or breaks a
   joint limit is refused with the first offending point (its parameter s, its distance along
   the path, its pose and the reason), located to 1e-9 in s by bisection;
2. a time scaling ``s(t) = sigma(t / T)`` (quintic, or trapezoidal with blends of a quarter of
   the move) is chosen with the smallest T for which no joint exceeds its velocity or
   acceleration limit.  Because ``q' = q_s s'`` and ``q'' = q_ss s'^2 + q_s s''``, the joint
   rates scale as 1/T and 1/T^2, so T follows in closed form from the sampled path;
3. the reference is a piecewise quintic Hermite through exact IK positions, velocities
   (eq. 28-37) and accelerations (eq. 38-41) at knots, with the knots doubled until the tool
   point of the reference stays within ``tolerance`` (default 1e-10 m) of the path between
   them.

The result plugs into :func:`scarasim.sim.simulation.simulate` like any other reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import kinematics
from . import trajectory
from .reference import check_time
from ..common.errors import InputError, JointLimitError, SingularityError, UnreachableError

#: |sin theta2| below this counts as a singular configuration on a planned path: there the
#: joint rates per unit tool speed exceed 1 / (1e-3 L1) (4000 rad/m for the paper robot).
PATH_SINGULAR_TOL = 1e-3
#: Relative margin on the time scaling: the sampled joint rates stay this far below the limits,
#: which covers the peaks between the samples.
RATE_MARGIN = 1e-3
#: Fraction of the move spent in each blend of the trapezoidal time scaling.
TRAPEZOID_BLEND = 0.25
SCALINGS = ("quintic", "trapezoidal")


# --------------------------------------------------------------------------- paths


#: Largest |x|, |y|, |z| (m) and |phi| (rad) of a path's poses: far beyond any SCARA's reach,
#: far below where the sampling of a path (its length / 0.1 mm) overflows.
POSE_LIMIT = 100.0
#: Largest |sweep| of an arc, rad (four turns).
SWEEP_LIMIT = 8 * math.pi


def _pose(value, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape == (3,):
        a = np.append(a, 0.0)
    if a.shape != (4,) or not np.all(np.isfinite(a)) or np.any(np.abs(a) > POSE_LIMIT):
        raise InputError(f"{name} must be (x, y, z) or (x, y, z, phi), finite, in m and rad, "
                         f"each within +-{POSE_LIMIT:g}; got {np.asarray(value).tolist()}")
    return a


@dataclass(frozen=True)
class LinePath:
    """Straight line of the tool point from ``start`` to ``end`` (x, y, z, phi); phi turns
    linearly with s."""

    start: np.ndarray
    end: np.ndarray
    kind: str = "line"

    @property
    def length(self) -> float:
        """Length of the tool point's path, m."""
        return float(np.linalg.norm(self.end[:3] - self.start[:3]))

    def pose(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)[..., None]
        return self.start + s * (self.end - self.start)

    def pose_s(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return np.broadcast_to(self.end - self.start, s.shape + (4,)).copy()

    def pose_ss(self, s) -> np.ndarray:
        return np.zeros(np.shape(s) + (4,))

    def describe(self) -> str:
        return (f"line from ({', '.join(f'{v:.6g}' for v in self.start[:3])}) to "
                f"({', '.join(f'{v:.6g}' for v in self.end[:3])}) m")


@dataclass(frozen=True)
class ArcPath:
    """Circular arc of the tool point about a vertical axis through ``center`` (x, y):
    radius ``radius`` m, from the polar angle ``angle0`` through ``sweep`` rad (positive:
    counter-clockwise seen from above); z and phi change linearly with s."""

    center: np.ndarray
    radius: float
    angle0: float
    sweep: float
    z: tuple[float, float]
    phi: tuple[float, float]
    kind: str = "arc"

    @property
    def length(self) -> float:
        return float(math.hypot(self.radius * self.sweep, self.z[1] - self.z[0]))

    def pose(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        ang = self.angle0 + s * self.sweep
        return np.stack([self.center[0] + self.radius * np.cos(ang),
                         self.center[1] + self.radius * np.sin(ang),
                         self.z[0] + s * (self.z[1] - self.z[0]),
                         self.phi[0] + s * (self.phi[1] - self.phi[0])], axis=-1)

    def pose_s(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        ang = self.angle0 + s * self.sweep
        w = self.radius * self.sweep
        return np.stack([-w * np.sin(ang), w * np.cos(ang),
                         np.full(s.shape, self.z[1] - self.z[0]),
                         np.full(s.shape, self.phi[1] - self.phi[0])], axis=-1)

    def pose_ss(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        ang = self.angle0 + s * self.sweep
        w2 = self.radius * self.sweep ** 2
        zero = np.zeros(s.shape)
        return np.stack([-w2 * np.cos(ang), -w2 * np.sin(ang), zero, zero], axis=-1)

    def describe(self) -> str:
        return (f"arc about ({self.center[0]:.6g}, {self.center[1]:.6g}) m, radius "
                f"{self.radius:.6g} m, from {math.degrees(self.angle0):.6g} deg through "
                f"{math.degrees(self.sweep):.6g} deg")


def line_path(start, end) -> LinePath:
    """Straight line from ``start`` to ``end``: (x, y, z) or (x, y, z, phi), m and rad."""
    p0, p1 = _pose(start, "line start"), _pose(end, "line end")
    if np.all(p0 == p1):
        raise InputError("line start and end are the same pose: nothing to move")
    return LinePath(start=p0, end=p1)


def arc_path(start, center, sweep: float, *, end_z: float | None = None,
             end_phi: float | None = None) -> ArcPath:
    """Arc from ``start`` (x, y, z[, phi]) about the vertical axis through ``center`` (x, y),
    turning by ``sweep`` rad (positive counter-clockwise from above); z and phi move linearly
    to ``end_z`` / ``end_phi`` (default: unchanged)."""
    p0 = _pose(start, "arc start")
    c = np.asarray(center, dtype=float)
    if c.shape != (2,) or not np.all(np.isfinite(c)) or np.any(np.abs(c) > POSE_LIMIT):
        raise InputError(f"arc center must be (x, y) in m, each within +-{POSE_LIMIT:g}; got "
                         f"{np.asarray(center).tolist()}")
    sweep = float(sweep)
    if not math.isfinite(sweep) or sweep == 0.0 or abs(sweep) > SWEEP_LIMIT:
        raise InputError(f"arc sweep must be a non-zero angle within +-{SWEEP_LIMIT:.6g} rad "
                         f"(four turns); got {sweep}")
    radius = float(math.hypot(p0[0] - c[0], p0[1] - c[1]))
    if radius == 0.0:
        raise InputError("arc start lies on its centre: the radius is zero")
    z1 = p0[2] if end_z is None else float(end_z)
    phi1 = p0[3] if end_phi is None else float(end_phi)
    return ArcPath(center=c, radius=radius, angle0=math.atan2(p0[1] - c[1], p0[0] - c[0]),
                   sweep=sweep, z=(float(p0[2]), z1), phi=(float(p0[3]), phi1))


# --------------------------------------------------------------------------- refusal


@dataclass(frozen=True)
class OffendingPoint:
    """The first point of a path that cannot be followed."""

    s: float  # path parameter in [0, 1]
    distance: float  # m along the path from its start
    position: tuple[float, float, float, float]  # (x, y, z, phi) there
    reason: str  # "outside the workspace", "singular", "joint limit"
    detail: str  # what exactly: the radius, |sin theta2|, the joint and its range

    def text(self, path=None) -> str:
        where = ", ".join(f"{v:.6g}" for v in self.position[:3])
        what = f"{path.describe()}: " if path is not None else "path: "
        verb = {"outside the workspace": "leaves the workspace",
                "singular": "crosses a singularity",
                "joint limit": "breaks a joint limit"}[self.reason]
        return (f"{what}{verb} at s = {self.s:.9f} ({self.distance * 1e3:.4g} mm along the "
                f"path), tool point ({where}) m: {self.detail}")


class PathOutsideWorkspace(UnreachableError):
    """A Cartesian path leaves the reachable annulus; ``.point`` is the first such point."""

    def __init__(self, message: str, point: OffendingPoint):
        super().__init__(message)
        self.point = point


class PathSingular(SingularityError):
    """A Cartesian path crosses a singular configuration; ``.point`` says where."""

    def __init__(self, message: str, point: OffendingPoint):
        super().__init__(message)
        self.point = point


class PathJointLimit(JointLimitError):
    """A Cartesian path breaks a joint limit; ``.point`` says where."""

    def __init__(self, message: str, point: OffendingPoint):
        super().__init__(message)
        self.point = point


_ERRORS = {"outside the workspace": PathOutsideWorkspace, "singular": PathSingular,
           "joint limit": PathJointLimit}


def _branch_sign(elbow: str) -> float:
    if elbow not in kinematics.ELBOWS:
        raise InputError(f"elbow must be 'pos' or 'neg' for a path; got {elbow!r}")
    return 1.0 if elbow == "pos" else -1.0


def _continuous_ik(robot, path, s, sign: float):
    """IK on one branch at parameters s (any order), with theta1 unwrapped along the path from
    its IK value at s = 0 and theta4 = phi - theta1 - theta2 kept continuous (plus the 2 pi
    multiple the IK picks at the start).  The unwrapping runs over a fine grid of the whole
    path merged with s, so every call sees the same sheet.  Returns (q (n, 4), reachable (n,)).
    """
    s = np.asarray(s, dtype=float).ravel()
    base = np.linspace(0.0, 1.0, 2049)
    grid, inverse = np.unique(np.concatenate([base, s]), return_inverse=True)
    p = path.pose(grid)
    q, reach = kinematics._ik_branch(robot, p, sign)
    offset = float(q[0, 3] - (p[0, 3] - q[0, 0] - q[0, 1])) if reach[0] else 0.0
    good = np.flatnonzero(reach)
    if good.size:
        q[good, 0] = np.unwrap(q[good, 0])
    q[:, 3] = p[:, 3] - q[:, 0] - q[:, 1] + offset
    pick = inverse[base.size:]
    return q[pick], reach[pick]


def _classify(robot, q: np.ndarray, reach: np.ndarray, singular_tol: float) -> np.ndarray:
    """Per sample: 0 fine, 1 outside the workspace, 2 singular, 3 joint limit."""
    code = np.zeros(len(q), dtype=int)
    qq = np.nan_to_num(q)
    lo = np.asarray(robot.limits.lower)
    hi = np.asarray(robot.limits.upper)
    out_of_limits = np.any((qq < lo - kinematics.LIMIT_TOL) | (qq > hi + kinematics.LIMIT_TOL),
                           axis=1)
    code[reach & out_of_limits] = 3
    code[reach & (np.abs(np.sin(qq[:, 1])) < singular_tol)] = 2
    code[~reach] = 1
    return code


_REASONS = {1: "outside the workspace", 2: "singular", 3: "joint limit"}


def check_path(robot, path, *, elbow: str = "pos", singular_tol: float = PATH_SINGULAR_TOL,
               n: int | None = None) -> OffendingPoint | None:
    """The first point of ``path`` that the arm cannot follow on branch ``elbow``, or None.

    The path is sampled at ``n`` points (default: every 0.1 mm, at least 2001) and the first
    bad stretch is bisected to 1e-9 in s.  When a stretch that starts singular goes on to
    leave the workspace (the arm stretches out and then cannot reach), the point reported is
    where it leaves the workspace.
    """
    sign = _branch_sign(elbow)
    if n is None:
        n = int(min(max(2001, math.ceil(path.length / 1e-4) + 1), 200001))
    s = np.linspace(0.0, 1.0, n)
    q, reach = _continuous_ik(robot, path, s, sign)
    code = _classify(robot, q, reach, singular_tol)
    bad = np.flatnonzero(code)
    if bad.size == 0:
        return None
    first = int(bad[0])
    run_end = first
    while run_end + 1 < n and code[run_end + 1] != 0:
        run_end += 1
    reason_code = int(code[first])
    if reason_code != 1 and np.any(code[first:run_end + 1] == 1):
        first = first + int(np.flatnonzero(code[first:run_end + 1] == 1)[0])
        reason_code = 1

    def is_bad(sv: float) -> bool:
        qv, rv = _continuous_ik(robot, path, np.array([sv]), sign)
        c = _classify(robot, qv, rv, singular_tol)[0]
        return c == reason_code if reason_code == 1 else c != 0

    if first == 0:
        s_bad = 0.0
    else:
        lo_s, hi_s = float(s[first - 1]), float(s[first])
        while hi_s - lo_s > 1e-10:
            mid = 0.5 * (lo_s + hi_s)
            if is_bad(mid):
                hi_s = mid
            else:
                lo_s = mid
        s_bad = hi_s
    pose = path.pose(np.array([s_bad]))[0]
    qv, rv = _continuous_ik(robot, path, np.array([s_bad]), sign)
    reason = _REASONS[reason_code]
    g = robot.geometry
    if reason_code == 1:
        r = math.hypot(pose[0], pose[1])
        detail = (f"distance from the base axis r = {r:.6g} m, reachable "
                  f"{abs(g.L1 - g.L2):.6g} m <= r <= {g.L1 + g.L2:.6g} m")
    elif reason_code == 2 or (abs(math.sin(qv[0, 1])) < singular_tol):
        reason = "singular"
        detail = (f"theta2 = {qv[0, 1]:.6g} rad, |sin theta2| = {abs(math.sin(qv[0, 1])):.3g} "
                  f"< {singular_tol:g} (arm stretched or folded)")
    else:
        viol = kinematics.limit_violations(robot, qv[0])
        if not viol:  # the bisection stopped a hair inside: report the joint at the sample
            viol = kinematics.limit_violations(robot, q[first])
        detail = "; ".join(viol) + f" (elbow {elbow}; the path crosses the limit here)"
    return OffendingPoint(s=float(s_bad), distance=float(s_bad * path.length),
                          position=tuple(float(v) for v in pose), reason=reason, detail=detail)


def refuse_if_bad(robot, path, *, elbow: str = "pos",
                  singular_tol: float = PATH_SINGULAR_TOL) -> None:
    """Raise PathOutsideWorkspace, PathSingular or PathJointLimit (with ``.point``) when
    :func:`check_path` finds an offending point."""
    point = check_path(robot, path, elbow=elbow, singular_tol=singular_tol)
    if point is not None:
        raise _ERRORS[point.reason](point.text(path), point)


# --------------------------------------------------------------------------- time scaling


def _scaling(profile: str, u: np.ndarray, side: str = "right"):
    """Normalized time scaling sigma(u) and its u-derivatives on [0, 1], (3, n).

    ``side`` picks the one-sided second derivative at the trapezoid's corners."""
    u = np.asarray(u, dtype=float)
    if profile == "quintic":
        return np.stack([u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u),
                         30.0 * u ** 2 * (1.0 - u) ** 2,
                         60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)])
    f = TRAPEZOID_BLEND
    speed = 1.0 / (1.0 - f)
    acc = speed / f
    s = np.empty_like(u)
    sd = np.empty_like(u)
    sdd = np.empty_like(u)
    first = u < f if side == "right" else u <= f
    last = u >= 1.0 - f if side == "right" else u > 1.0 - f
    mid = ~first & ~last
    s[first] = 0.5 * acc * u[first] ** 2
    sd[first] = acc * u[first]
    sdd[first] = acc
    s[mid] = 0.5 * acc * f * f + speed * (u[mid] - f)
    sd[mid] = speed
    sdd[mid] = 0.0
    w = 1.0 - u[last]
    s[last] = 1.0 - 0.5 * acc * w ** 2
    sd[last] = acc * w
    sdd[last] = -acc
    return np.stack([s, sd, sdd])


def _phase_bounds(profile: str) -> list[tuple[float, float]]:
    if profile == "quintic":
        return [(0.0, 1.0)]
    f = TRAPEZOID_BLEND
    return [(0.0, f), (f, 1.0 - f), (1.0 - f, 1.0)]


def _path_rates(robot, path, s, sign):
    """q, q_s = dq/ds, q_ss = d2q/ds2 at s (n,): exact IK and its derivatives (eq. 28-41)."""
    q, reach = _continuous_ik(robot, path, s, sign)
    if not np.all(reach):  # pragma: no cover - check_path ran first
        raise UnreachableError("the path leaves the workspace")
    q_s = kinematics.ik_velocity(robot, q, path.pose_s(s))
    q_ss = kinematics.ik_acceleration(robot, q, q_s, path.pose_ss(s))
    return q, q_s, q_ss


# --------------------------------------------------------------------------- planning


@dataclass(frozen=True)
class CartesianPlan:
    """A planned Cartesian path: the joint reference and how it was made."""

    reference: trajectory.Reference
    path: object  # LinePath or ArcPath
    elbow: str
    scaling: str  # "quintic" or "trapezoidal"
    duration: float  # s
    fastest_duration: float  # s, the shortest duration within the limits
    n_knots: int
    max_deviation_m: float  # largest distance of the reference's tool point from the path,
    # measured between the knots at build time
    peak_velocity: tuple[float, float, float, float]  # sampled max |q'| per joint, SI
    peak_acceleration: tuple[float, float, float, float]


def plan(robot, path, *, elbow: str = "pos", scaling: str = "quintic",
         duration: float | None = None, velocity=None, acceleration=None,
         t_final: float | None = None, tolerance: float = 1e-10,
         singular_tol: float = PATH_SINGULAR_TOL, max_knots: int = 1 << 15) -> CartesianPlan:
    """Joint reference that moves the tool point along ``path`` on branch ``elbow``.

    Parameters
    ----------
    robot : Robot (its [limits] velocity and acceleration, unless given here)
    path : LinePath or ArcPath (:func:`line_path`, :func:`arc_path`)
    elbow : "pos" or "neg", the sign of theta2 along the whole path
    scaling : "quintic" (zero velocity and acceleration at both ends) or "trapezoidal"
        (constant acceleration for a quarter of the time, cruise, constant deceleration)
    duration : s, optional: without it the fastest within the limits; shorter than that is
        an InputError naming the joint and limit
    tolerance : m, largest allowed distance of the reference's tool point from the path
    singular_tol : |sin theta2| below which the path counts as crossing a singularity

    Raises
    ------
    PathOutsideWorkspace, PathSingular, PathJointLimit
        with ``.point`` (:class:`OffendingPoint`) before anything is planned.

    >>> from scarasim import load_robot
    >>> p = plan(load_robot("paper"), line_path([0.30, 0.0, -0.01], [0.25, 0.15, -0.01]))
    >>> p.max_deviation_m < 1e-10, round(p.duration, 3)
    (True, 0.412)
    """
    if scaling not in SCALINGS:
        raise InputError(f"scaling must be one of {', '.join(SCALINGS)}; got {scaling!r}")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"tolerance must be a positive length in m; got {tolerance}")
    sign = _branch_sign(elbow)
    refuse_if_bad(robot, path, elbow=elbow, singular_tol=singular_tol)

    # fastest duration: sample the normalized rates densely (phase corners included)
    u = np.unique(np.concatenate([np.linspace(0.0, 1.0, 8001),
                                  np.array([b for ph in _phase_bounds(scaling) for b in ph])]))
    sig = _scaling(scaling, u)
    _, q_s, q_ss = _path_rates(robot, path, sig[0], sign)
    vel_n = np.max(np.abs(q_s * sig[1][:, None]), axis=0)  # |q'| T
    acc_n = np.max(np.abs(q_ss * sig[1][:, None] ** 2 + q_s * sig[2][:, None]), axis=0)
    if scaling == "trapezoidal":  # the other side of each corner
        sig_l = _scaling(scaling, u, side="left")
        acc_n = np.maximum(acc_n, np.max(np.abs(q_ss * sig_l[1][:, None] ** 2
                                                + q_s * sig_l[2][:, None]), axis=0))
    has_limits = duration is None or velocity is not None or robot.limits.velocity is not None
    t_fast = float("nan")
    if has_limits:
        v, a = trajectory.rate_limits(robot, velocity, acceleration)
        t_v = vel_n / v
        t_a = np.sqrt(acc_n / a)
        t_fast = float(np.max(np.maximum(t_v, t_a))) * (1.0 + RATE_MARGIN)
        if duration is not None and duration < t_fast:
            j = int(np.argmax(np.maximum(t_v, t_a)))
            kind = "velocity" if t_v[j] >= t_a[j] else "acceleration"
            lim = v[j] if kind == "velocity" else a[j]
            raise InputError(f"duration {duration:.6g} s is too short for "
                             f"{trajectory._limit_text(j, kind, lim)} along the "
                             f"{path.kind}: at least {t_fast:.6g} s")
    T = (max(t_fast, trajectory.MIN_DURATION_S) if duration is None
         else check_time(duration, "duration"))

    n_phase = 32
    while True:
        ref, dev = _hermite_reference(robot, path, scaling, T, n_phase, sign)
        if dev <= tolerance or n_phase * len(_phase_bounds(scaling)) >= max_knots:
            break
        n_phase *= 2
    if dev > tolerance:
        raise InputError(f"could not follow the {path.kind} to {tolerance:g} m with "
                         f"{max_knots} knots (reached {dev:.3g} m)")
    from dataclasses import replace

    if t_final is not None:
        ref = replace(ref, t_final=check_time(t_final, "end time"))
    return CartesianPlan(reference=ref, path=path, elbow=elbow, scaling=scaling, duration=T,
                         fastest_duration=t_fast, n_knots=len(ref.breaks),
                         max_deviation_m=dev,
                         peak_velocity=tuple(float(x) for x in vel_n / T),
                         peak_acceleration=tuple(float(x) for x in acc_n / T ** 2))


def _hermite_reference(robot, path, scaling, T, n_phase, sign):
    """Piecewise quintic Hermite through exact IK states at n_phase intervals per phase of the
    time scaling; returns (Reference, largest tool-point deviation between the knots, m)."""
    breaks, coefs = [], []
    for u0, u1 in _phase_bounds(scaling):
        uk = np.linspace(u0, u1, n_phase + 1)
        states = []
        for side, us in (("right", uk[:-1]), ("left", uk[1:])):
            sig = _scaling(scaling, us, side=side)
            q, q_s, q_ss = _path_rates(robot, path, sig[0], sign)
            sd = sig[1][:, None] / T
            sdd = sig[2][:, None] / T ** 2
            states.append((q, q_s * sd, q_ss * sd ** 2 + q_s * sdd))
        (p0, v0, a0), (p1, v1, a1) = states
        h = np.diff(uk)[:, None] * T
        c = trajectory.quintic_hermite_coefficients(p0, v0, a0, p1, v1, a1, h)
        coefs.append(np.transpose(c, (1, 0, 2)))
        breaks.append(uk[:-1] * T)
    breaks = np.concatenate(breaks + [np.array([T])])
    coefs = np.concatenate(coefs)
    q_start = _continuous_ik(robot, path, np.array([0.0]), sign)[0][0]
    ref = trajectory.Reference(breaks=breaks, coefs=coefs, q_start=q_start,
                               kind=f"cartesian-{path.kind}", t_final=float(T))
    # deviation between the knots (and at them): tool point of the reference vs the path
    frac = np.array([0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875])
    t_chk = (breaks[:-1, None] + frac * np.diff(breaks)[:, None]).ravel()
    dev = deviation(robot, ref, path, scaling, t_chk)
    return ref, float(np.max(dev))


def path_parameter(scaling: str, t, duration: float) -> np.ndarray:
    """s at times t (the time scaling of :func:`plan`)."""
    u = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)
    return _scaling(scaling, u)[0]


def deviation(robot, reference, path, scaling: str, t) -> np.ndarray:
    """Distance (m) of the reference's tool point at times t from the path point it should be
    at, p(s(t)): a check of both the geometry and the timing."""
    q = reference.evaluate(np.asarray(t, dtype=float))[0]
    want = path.pose(path_parameter(scaling, t, reference.breaks[-1]))
    got = kinematics.tool_pose(robot, q)
    return np.linalg.norm(got[..., :3] - want[..., :3], axis=-1)


def line(robot, start, end, **options) -> CartesianPlan:
    """:func:`plan` of :func:`line_path` (start, end)."""
    return plan(robot, line_path(start, end), **options)


def arc(robot, start, center, sweep: float, *, end_z: float | None = None,
        end_phi: float | None = None, **options) -> CartesianPlan:
    """:func:`plan` of :func:`arc_path` (start, center, sweep)."""
    return plan(robot, arc_path(start, center, sweep, end_z=end_z, end_phi=end_phi), **options)
