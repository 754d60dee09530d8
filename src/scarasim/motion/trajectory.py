"""Joint references: t -> (q, q', q'') as piecewise polynomials.

Every reference is a :class:`Reference`: breakpoints ``breaks`` (m + 1,) and coefficients
``coefs`` (m, 6, 4) so that on piece k, ``q(t) = sum_j coefs[k, j] (t - breaks[k])**j``.  Before
the first breakpoint and after the last the reference holds its end value at rest.  The robot
starts at ``q_start`` at rest (for a step this differs from q(0)).  The same arrays drive the
compiled closed loop (kernel.py), so a new kind of reference only has to produce them.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common.errors import InputError, JointLimitError

DEGREE = 5  # coefficient slots per piece (quintic)


@dataclass(frozen=True)
class Reference:
    """A joint reference for (theta1, theta2, d3, theta4)."""

    breaks: np.ndarray  # (m + 1,), s, strictly increasing
    coefs: np.ndarray  # (m, DEGREE + 1, 4)
    q_start: np.ndarray  # (4,) initial robot configuration (at rest)
    kind: str = "custom"
    t_final: float = 0.0  # default end of simulation, s

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd) at times t (scalar or (N,)), each (..., 4)."""
        t = np.asarray(t, dtype=float)
        b = self.breaks
        k = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(b) - 2)
        tau = np.clip(t, b[0], b[-1]) - b[k]
        c = self.coefs[k]  # (..., 6, 4)
        tt = tau[..., None]
        q = np.zeros(t.shape + (4,))
        qd = np.zeros_like(q)
        qdd = np.zeros_like(q)
        for j in range(DEGREE, -1, -1):  # Horner
            q = q * tt + c[..., j, :]
            if j >= 1:
                qd = qd * tt + j * c[..., j, :]
            if j >= 2:
                qdd = qdd * tt + j * (j - 1) * c[..., j, :]
        outside = ((t < b[0]) | (t > b[-1]))[..., None]
        return q, np.where(outside, 0.0, qd), np.where(outside, 0.0, qdd)

    @property
    def q_end(self) -> np.ndarray:
        return self.evaluate(self.breaks[-1])[0]

    def ideal_path(self, n: int = 2001) -> np.ndarray:
        """Joint configurations along the ideal (kinematic) path, (n, 4).

        For a step, whose kinematic run jumps, the path is the straight line in joint space from
        q_start to the set point: where a quintic between the same poses would go.
        """
        if self.kind == "step":
            s = np.linspace(0.0, 1.0, n)[:, None]
            return self.q_start + s * (self.q_end - self.q_start)
        t = np.linspace(self.breaks[0], self.breaks[-1], n)
        return self.evaluate(t)[0]


def _check_q(robot, q, name: str) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (4,):
        raise InputError(f"{name} must be four joint values (theta1, theta2, d3, theta4); "
                         f"got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InputError(f"{name} contains NaN or infinite values: {q.tolist()}")
    from ..model.kinematics import limit_violations

    bad = limit_violations(robot, q)
    if bad:
        raise JointLimitError(f"{name} is outside the joint limits: {', '.join(bad)}")
    return q


def _check_time(value: float, name: str) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be a positive number of seconds; got {value}")
    return value


def quintic(robot, q_start, q_end, t_move: float, *, t_final: float | None = None) -> Reference:
    """Quintic from q_start to q_end over t_move seconds (zero velocity and acceleration at
    both ends), then hold.  The path is the straight line in joint space.

    >>> from scarasim import load_robot
    >>> ref = quintic(load_robot("paper"), [0, 1, 0, 0], [1, 1, 0, 0], 1.0)
    >>> ref.evaluate(0.5)[0].round(6).tolist(), ref.evaluate(0.5)[1].round(6).tolist()
    ([0.5, 1.0, 0.0, 0.0], [1.875, 0.0, 0.0, 0.0])
    """
    q0 = _check_q(robot, q_start, "start configuration")
    q1 = _check_q(robot, q_end, "end configuration")
    T = _check_time(t_move, "move time")
    d = q1 - q0
    coefs = np.zeros((1, DEGREE + 1, 4))
    coefs[0, 0] = q0
    coefs[0, 3] = 10.0 * d / T ** 3
    coefs[0, 4] = -15.0 * d / T ** 4
    coefs[0, 5] = 6.0 * d / T ** 5
    tf = T if t_final is None else _check_time(t_final, "end time")
    return Reference(breaks=np.array([0.0, T]), coefs=coefs, q_start=q0, kind="quintic",
                     t_final=tf)


def step(robot, q_start, q_end, *, t_final: float = 1.0) -> Reference:
    """Set point that jumps from q_start to q_end at t = 0 (the Simulink step)."""
    q0 = _check_q(robot, q_start, "start configuration")
    q1 = _check_q(robot, q_end, "end configuration")
    tf = _check_time(t_final, "end time")
    coefs = np.zeros((1, DEGREE + 1, 4))
    coefs[0, 0] = q1
    return Reference(breaks=np.array([0.0, tf]), coefs=coefs, q_start=q0, kind="step",
                     t_final=tf)


def from_samples(robot, t, q, *, check_limits: bool = True) -> Reference:
    """Smooth interpolation of joint samples: a C2 cubic spline per joint ("not-a-knot"),
    whose derivative is the velocity feed-forward.  Holds the last sample after the end."""
    from scipy.interpolate import CubicSpline

    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"a sampled reference needs at least 2 samples; got {t.size}")
    if q.shape != (t.size, 4):
        raise InputError(f"samples must have 4 joint columns (q1..q4); got shape {q.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        bad = int(np.flatnonzero(~(np.isfinite(t) & np.all(np.isfinite(q), axis=1)))[0])
        raise InputError(f"sample {bad + 1} (t = {t[bad]}) contains NaN or infinite values")
    if not np.all(np.diff(t) > 0):
        bad = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise InputError(f"sample times must increase strictly; t[{bad + 1}] = {t[bad + 1]} "
                         f"follows t[{bad}] = {t[bad]}")
    if t.size == 2:
        spline = CubicSpline(t, q, axis=0, bc_type="clamped")
    else:
        spline = CubicSpline(t, q, axis=0, bc_type="not-a-knot")
    coefs = np.zeros((t.size - 1, DEGREE + 1, 4))
    for j in range(4):  # scipy stores the highest power first
        coefs[:, j, :] = spline.c[3 - j]
    ref = Reference(breaks=t - t[0], coefs=coefs, q_start=q[0].copy(), kind="samples",
                    t_final=float(t[-1] - t[0]))
    if check_limits:
        from ..model.kinematics import limit_violations

        fine = np.linspace(0.0, ref.breaks[-1], max(10 * t.size, 1000))
        qs = ref.evaluate(fine)[0]
        for tk, qk in zip(fine, qs):
            bad = limit_violations(robot, qk)
            if bad:
                raise JointLimitError(f"the reference leaves the joint limits at t = "
                                      f"{tk + t[0]:.6g} s: {', '.join(bad)}")
    return ref


def read_csv(robot, path) -> Reference:
    """A sampled reference from a CSV file with a header row t,q1,q2,q3,q4 (SI units)."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the reference CSV: {exc}") from None
    if not rows:
        raise InputError(f"{path}: empty file; expected a header t,q1,q2,q3,q4 and samples")
    header = [h.strip() for h in rows[0]]
    want = ["t", "q1", "q2", "q3", "q4"]
    if header != want:
        raise InputError(f"{path}: header must be {','.join(want)}; got {','.join(header)}")
    data = []
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 5:
            raise InputError(f"{path}: line {n} has {len(row)} values; expected 5")
        try:
            data.append([float(c) for c in row])
        except ValueError:
            raise InputError(f"{path}: line {n}: not a number in {row}") from None
    if len(data) < 2:
        raise InputError(f"{path}: needs at least 2 samples; got {len(data)}")
    a = np.array(data)
    try:
        return from_samples(robot, a[:, 0], a[:, 1:])
    except (InputError, JointLimitError) as exc:
        raise type(exc)(f"{path}: {exc}") from None


# =========================================================================== planned profiles
#
# Everything below builds references from the robot's velocity and acceleration limits
# ([limits] velocity / acceleration of the robot file).  Each planner returns a plain
# Reference, so its result plugs into simulation.simulate unchanged.

PROFILES = ("quintic", "trapezoidal")

#: Peak of the normalized quintic 10u^3 - 15u^4 + 6u^5: ds/du at u = 1/2.
QUINTIC_PEAK_VELOCITY = 15.0 / 8.0
#: Peak of |d2s/du2| of the same quintic, at u = (3 -+ sqrt 3) / 6.
QUINTIC_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)

_JOINT_UNITS = (("theta1", "rad"), ("theta2", "rad"), ("d3", "m"), ("theta4", "rad"))


def rate_limits(robot, velocity=None, acceleration=None) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint maxima of |q'| and |q''|, (4,) each, SI.

    Explicit ``velocity`` / ``acceleration`` (four numbers each) win over the robot file's
    ``[limits] velocity`` and ``[limits] acceleration``.  A robot without them, and no explicit
    values, raises :class:`MissingDataError` naming the key to add.
    """
    from ..common.errors import MissingDataError

    out = []
    for given, key in ((velocity, "velocity"), (acceleration, "acceleration")):
        value = getattr(robot.limits, key) if given is None else given
        if value is None:
            raise MissingDataError(
                f"robot '{robot.name}' ({robot.source}) has no [limits] {key}: add "
                f"{key} = [4 maxima] (SI: rad/s or m/s{'^2' if key == 'acceleration' else ''} "
                "per joint) to plan the fastest motion, or give the duration explicitly")
        a = np.asarray(value, dtype=float)
        if a.shape != (4,) or not np.all(np.isfinite(a)) or not np.all(a > 0):
            raise InputError(f"{key} limits must be four positive finite numbers (one per "
                             f"joint); got {np.asarray(value).tolist()}")
        out.append(a)
    return out[0], out[1]


def _limit_text(j: int, kind: str, value: float) -> str:
    name, unit = _JOINT_UNITS[j]
    unit = f"{unit}/s" if kind == "velocity" else f"{unit}/s^2"
    return f"{name} {kind} {value:.6g} {unit}"


def _constant_piece(q) -> np.ndarray:
    c = np.zeros((1, DEGREE + 1, 4))
    c[0, 0] = q
    return c


def hold(robot, q, duration: float) -> Reference:
    """Stay at q (at rest) for ``duration`` seconds."""
    q = _check_q(robot, q, "hold configuration")
    T = _check_time(duration, "hold time")
    return Reference(breaks=np.array([0.0, T]), coefs=_constant_piece(q), q_start=q,
                     kind="hold", t_final=T)


def point_to_point(robot, q_start, q_end, *, profile: str = "trapezoidal",
                   t_move: float | None = None, velocity=None, acceleration=None,
                   t_final: float | None = None) -> Reference:
    """A synchronized move from q_start to q_end: all joints start and finish together and
    follow the straight line in joint space, within every joint's velocity and acceleration
    limit.

    Parameters
    ----------
    robot : Robot
    q_start, q_end : (4,) joint values, within the joint limits
    profile : "trapezoidal" (constant acceleration, cruise, constant deceleration: linear
        segment with parabolic blends) or "quintic" (zero velocity and acceleration at both
        ends)
    t_move : float, s, optional.  Without it the fastest move that respects the limits; with
        it, that duration (an InputError if it is shorter than the fastest)
    velocity, acceleration : (4,) maxima overriding the robot file's [limits]
    t_final : float, s, default end of simulation (default t_move)

    Returns
    -------
    Reference (kind "trapezoidal" or "quintic")

    >>> from scarasim import load_robot
    >>> ref = point_to_point(load_robot("paper"), [0, 1, 0, 0], [1, 1, 0, 0])
    >>> round(float(ref.breaks[-1]), 6), ref.evaluate(ref.breaks[1])[1].round(6).tolist()
    (0.483333, [3.0, 0.0, 0.0, 0.0])
    """
    if profile not in PROFILES:
        raise InputError(f"profile must be one of {', '.join(PROFILES)}; got {profile!r}")
    q0 = _check_q(robot, q_start, "start configuration")
    q1 = _check_q(robot, q_end, "end configuration")
    d = q1 - q0
    if t_move is not None:
        t_move = _check_time(t_move, "move time")
    if not np.any(d != 0.0):
        if t_move is None:
            raise InputError("start and end configurations are the same: a move needs a "
                             "duration (t_move) or a different end")
        return hold(robot, q0, t_move) if t_final is None else \
            Reference(breaks=np.array([0.0, t_move]), coefs=_constant_piece(q0), q_start=q0,
                      kind="hold", t_final=_check_time(t_final, "end time"))
    need_limits = t_move is None
    v = a = None
    if need_limits or robot.limits.velocity is not None or velocity is not None:
        v, a = rate_limits(robot, velocity, acceleration)
    if profile == "quintic":
        ref = _quintic_limited(robot, q0, q1, t_move, v, a)
    else:
        ref = _trapezoid_limited(q0, q1, t_move, v, a)
    if t_final is not None:
        from dataclasses import replace

        ref = replace(ref, t_final=_check_time(t_final, "end time"))
    return ref


def _quintic_limited(robot, q0, q1, t_move, v, a) -> Reference:
    d = np.abs(q1 - q0)
    if v is not None:
        t_v = QUINTIC_PEAK_VELOCITY * d / v  # per joint
        t_a = np.sqrt(QUINTIC_PEAK_ACCELERATION * d / a)
        t_min = float(np.max(np.maximum(t_v, t_a)))
        if t_move is None:
            t_move = t_min
        elif t_move < t_min * (1.0 - 1e-12):
            j = int(np.argmax(np.maximum(t_v, t_a)))
            which, lim = ("velocity", v[j]) if t_v[j] >= t_a[j] else ("acceleration", a[j])
            raise InputError(f"move time {t_move:.6g} s is too short for the "
                             f"{_limit_text(j, which, lim)} limit: a quintic needs at least "
                             f"{t_min:.6g} s")
    return quintic(robot, q0, q1, t_move)


def _trapezoid_shape(t_move, v_s, a_s) -> tuple[float, float, float]:
    """(T, t_blend, cruise speed) of a trapezoid for s from 0 to 1 with |s'| <= v_s,
    |s''| <= a_s (in 1/s, 1/s^2), the fastest one or one of duration t_move."""
    if v_s * v_s / a_s >= 1.0:  # triangular: the cruise speed is never reached
        t_blend = math.sqrt(1.0 / a_s)
        t_min = 2.0 * t_blend
    else:
        t_blend = v_s / a_s
        t_min = 1.0 / v_s + v_s / a_s
    if t_move is None:
        return t_min, t_blend, a_s * t_blend
    if t_move < t_min * (1.0 - 1e-12):
        raise ValueError(t_min)
    # full acceleration a_s, lower cruise speed: V^2 / a - V T + 1 = 0
    disc = max(a_s * a_s * t_move * t_move - 4.0 * a_s, 0.0)
    speed = 0.5 * (a_s * t_move - math.sqrt(disc))
    return t_move, speed / a_s, speed


def _trapezoid_limited(q0, q1, t_move, v, a) -> Reference:
    d = q1 - q0
    moving = np.abs(d) > 0
    if v is None:  # an explicit duration and no limits: blends of a third of the move each
        T = t_move
        t_blend = T / 3.0
        speed = 1.0 / (T - t_blend)
        accel = speed / t_blend
    else:
        with np.errstate(over="ignore"):  # a subnormal displacement: no limit, as for 0
            ratio_v = np.where(moving, v / np.where(moving, np.abs(d), 1.0), np.inf)
            ratio_a = np.where(moving, a / np.where(moving, np.abs(d), 1.0), np.inf)
        v_s, a_s = float(np.min(ratio_v)), float(np.min(ratio_a))
        try:
            T, t_blend, speed = _trapezoid_shape(t_move, v_s, a_s)
        except ValueError as exc:
            t_min = exc.args[0]
            jv, ja = int(np.argmin(ratio_v)), int(np.argmin(ratio_a))
            raise InputError(
                f"move time {t_move:.6g} s is too short: the {_limit_text(jv, 'velocity', v[jv])} "
                f"and {_limit_text(ja, 'acceleration', a[ja])} limits need at least "
                f"{t_min:.6g} s") from None
        accel = speed / t_blend
    return _trapezoid_reference(q0, d, T, t_blend, speed, accel)


def _trapezoid_reference(q0, d, T, t_blend, speed, accel) -> Reference:
    """Pieces of s(t) (accelerate, cruise, decelerate) times the joint displacement d."""
    pieces = []  # (duration, s0, s1, s2): s = s0 + s1 tau + s2 tau^2
    s_blend = 0.5 * accel * t_blend ** 2
    t_cruise = T - 2.0 * t_blend
    pieces.append((t_blend, 0.0, 0.0, 0.5 * accel))
    if t_cruise > 1e-12 * T:
        pieces.append((t_cruise, s_blend, speed, 0.0))
    pieces.append((t_blend, 1.0 - s_blend, speed, -0.5 * accel))
    breaks = [0.0]
    coefs = np.zeros((len(pieces), DEGREE + 1, 4))
    for k, (dur, s0, s1, s2) in enumerate(pieces):
        breaks.append(breaks[-1] + dur)
        coefs[k, 0] = q0 + s0 * d
        coefs[k, 1] = s1 * d
        coefs[k, 2] = s2 * d
    breaks[-1] = T
    return Reference(breaks=np.array(breaks), coefs=coefs, q_start=np.array(q0, dtype=float),
                     kind="trapezoidal", t_final=float(T))


# --------------------------------------------------------------------------- multi-segment


def quintic_hermite_coefficients(p0, v0, a0, p1, v1, a1, h) -> np.ndarray:
    """Coefficients (6, ...) of the quintic on [0, h] with the given position, velocity and
    acceleration at both ends (arrays broadcast; h > 0, a scalar or an array)."""
    p0, v0, a0, p1, v1, a1 = (np.asarray(x, dtype=float) for x in (p0, v0, a0, p1, v1, a1))
    h = np.asarray(h, dtype=float)
    dp = p1 - p0
    c3 = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h ** 2) / (2.0 * h ** 3)
    c4 = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h ** 2) / (2.0 * h ** 4)
    c5 = (12.0 * dp - 6.0 * (v1 + v0) * h + (a1 - a0) * h ** 2) / (2.0 * h ** 5)
    return np.stack(np.broadcast_arrays(p0, v0, 0.5 * a0, c3, c4, c5))


def peak_rates(reference: Reference) -> tuple[np.ndarray, np.ndarray]:
    """Largest |q'| and |q''| per joint over the reference's pieces, (4,) each.

    Exact up to root finding: the extremes of each piece's derivative polynomials are taken
    at the piece ends and at the real roots of the next derivative inside the piece.
    """
    vmax = np.zeros(4)
    amax = np.zeros(4)
    def derivative(c):  # ascending coefficients
        return (np.arange(len(c), dtype=float) * c)[1:]

    for k in range(len(reference.breaks) - 1):
        h = reference.breaks[k + 1] - reference.breaks[k]
        for col in range(4):
            dc = derivative(reference.coefs[k, :, col])  # q'
            ddc = derivative(dc)  # q''
            for target, poly, out in ((dc, ddc, vmax), (ddc, derivative(ddc), amax)):
                cand = [0.0, h]
                nz = np.flatnonzero(np.abs(poly) > 0)
                if nz.size and nz[-1] >= 1:
                    roots = np.roots(poly[: nz[-1] + 1][::-1])
                    roots = roots[np.abs(roots.imag) <= 1e-9 * max(h, 1.0)].real
                    cand.extend(r for r in roots if 0.0 < r < h)
                vals = np.polynomial.polynomial.polyval(np.array(cand), target)
                out[col] = max(out[col], float(np.max(np.abs(vals))))
    return vmax, amax


def _via_velocities(points: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """Heuristic velocities at the points: zero at the ends and where the joint turns back,
    otherwise the mean of the neighbouring segments' slopes (Craig, sec. 7.3)."""
    slopes = np.diff(points, axis=0) / durations[:, None]
    vel = np.zeros_like(points)
    inner = 0.5 * (slopes[:-1] + slopes[1:])
    same_sign = np.sign(slopes[:-1]) == np.sign(slopes[1:])
    vel[1:-1] = np.where(same_sign & (slopes[:-1] != 0), inner, 0.0)
    return vel


def _quintic_via(points, durations) -> tuple[np.ndarray, np.ndarray]:
    vel = _via_velocities(points, durations)
    acc = np.zeros_like(points)  # zero at every point: C2 without solving a system
    coefs = quintic_hermite_coefficients(points[:-1], vel[:-1], acc[:-1], points[1:], vel[1:],
                                         acc[1:], durations[:, None])  # (6, m, 4)
    breaks = np.concatenate([[0.0], np.cumsum(durations)])
    return breaks, np.transpose(coefs, (1, 0, 2))


def via_points(robot, points, *, profile: str = "quintic", durations=None, velocity=None,
               acceleration=None, t_final: float | None = None) -> Reference:
    """A multi-segment path through via points, without stopping at them.

    ``profile="quintic"``: one quintic per segment, through every point exactly, with the
    heuristic via velocities (zero where a joint turns back, else the mean slope) and zero
    acceleration at the points (C2).  Without ``durations`` the segment times start from the
    stop-at-each-point times and are rescaled until the limits are met, then the whole path
    is scaled uniformly so that the tightest joint meets its velocity or acceleration limit.

    ``profile="trapezoidal"``: linear segments with parabolic blends (Craig's multi-segment
    LSPB): each joint accelerates at its limit in the blends, which are centred on the via
    times; the path starts and ends exactly at the first and last points, at rest, and passes
    near (not through) the interior points.  Without ``durations`` the segment times are the
    smallest (on a 2 % grid) that keep every blend inside its segments and every cruise
    within the velocity limit.

    Parameters
    ----------
    points : (n, 4) joint values, n >= 2, each within the joint limits
    durations : (n - 1,) segment times, s, optional (checked against the limits when given)

    Returns
    -------
    Reference (kind "via-quintic" or "via-trapezoidal")
    """
    if profile not in PROFILES:
        raise InputError(f"profile must be one of {', '.join(PROFILES)}; got {profile!r}")
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 4 or pts.shape[0] < 2:
        raise InputError(f"via points must be an (n, 4) array with n >= 2; got shape {pts.shape}")
    pts = np.array([_check_q(robot, p, f"point {k + 1}") for k, p in enumerate(pts)])
    seg = np.diff(pts, axis=0)
    if np.any(np.all(seg == 0.0, axis=1)):
        k = int(np.flatnonzero(np.all(seg == 0.0, axis=1))[0])
        raise InputError(f"points {k + 1} and {k + 2} are the same; drop the repeated point")
    given = durations is not None
    if given:
        durations = np.asarray(durations, dtype=float)
        if durations.shape != (len(pts) - 1,) or not np.all(np.isfinite(durations)) \
                or not np.all(durations > 0):
            raise InputError(f"durations must be {len(pts) - 1} positive numbers of seconds "
                             f"(one per segment); got {np.asarray(durations).tolist()}")
    has_limits = not given or velocity is not None or robot.limits.velocity is not None
    v, a = rate_limits(robot, velocity, acceleration) if has_limits else (None, None)
    if len(pts) == 2:
        ref = point_to_point(robot, pts[0], pts[1], profile=profile,
                             t_move=None if not given else float(durations[0]),
                             velocity=v, acceleration=a)
        breaks, coefs = ref.breaks, ref.coefs
    elif profile == "quintic":
        breaks, coefs = _plan_quintic_via(pts, durations, v, a)
    else:
        breaks, coefs = _plan_lspb_via(pts, durations, v, a)
    kind = f"via-{profile}"
    ref = Reference(breaks=breaks, coefs=coefs, q_start=pts[0].copy(), kind=kind,
                    t_final=float(breaks[-1]) if t_final is None
                    else _check_time(t_final, "end time"))
    return ref


def _rate_excess(ref: Reference, v, a) -> float:
    """Time factor the reference needs to meet the limits (<= 1: it meets them)."""
    vmax, amax = peak_rates(ref)
    return float(max(np.max(vmax / v), math.sqrt(np.max(amax / a))))


def _plan_quintic_via(pts, durations, v, a):
    seg = np.abs(np.diff(pts, axis=0))
    if durations is not None:
        breaks, coefs = _quintic_via(pts, durations)
        if v is not None:
            ref = Reference(breaks=breaks, coefs=coefs, q_start=pts[0])
            vmax, amax = peak_rates(ref)
            for kind, peak, lim in (("velocity", vmax, v), ("acceleration", amax, a)):
                j = int(np.argmax(peak / lim))
                if peak[j] > lim[j] * (1.0 + 1e-9):
                    raise InputError(f"the durations break the {_limit_text(j, kind, lim[j])} "
                                     f"limit: the path reaches {peak[j]:.6g}; lengthen them")
        return breaks, coefs
    # stop-at-each-point times first, then per-segment rescaling, then a uniform scale
    h = np.max(np.maximum(QUINTIC_PEAK_VELOCITY * seg / v,
                          np.sqrt(QUINTIC_PEAK_ACCELERATION * seg / a)), axis=1)
    for _ in range(30):
        breaks, coefs = _quintic_via(pts, h)
        factors = np.array([
            _rate_excess(Reference(breaks=np.array([0.0, h[k]]), coefs=coefs[k:k + 1],
                                   q_start=pts[k]), v, a) for k in range(len(h))])
        if np.all(np.abs(factors - 1.0) < 1e-3):
            break
        h = h * np.clip(factors, 0.5, 2.0)
    breaks, coefs = _quintic_via(pts, h)
    scale = _rate_excess(Reference(breaks=breaks, coefs=coefs, q_start=pts[0]), v, a)
    return _quintic_via(pts, h * scale)


def _lspb_joint(theta: np.ndarray, td: np.ndarray, accel: float):
    """Craig's multi-segment LSPB for one joint: list of (duration, acceleration) pieces and the
    linear-segment speeds, or None when a blend does not fit (segments too short)."""
    n = len(theta)
    dtheta = np.diff(theta)
    vel = dtheta / td  # interior segments
    blends = np.zeros(n)
    # first segment
    if dtheta[0] != 0.0:
        a1 = math.copysign(accel, dtheta[0])
        disc = td[0] ** 2 - 2.0 * dtheta[0] / a1
        if disc < 0:
            return None
        blends[0] = td[0] - math.sqrt(disc)
        vel[0] = dtheta[0] / (td[0] - 0.5 * blends[0])
    else:
        vel[0] = 0.0
    # last segment
    if dtheta[-1] != 0.0:
        an = math.copysign(accel, -dtheta[-1])
        disc = td[-1] ** 2 + 2.0 * dtheta[-1] / an
        if disc < 0:
            return None
        blends[-1] = td[-1] - math.sqrt(disc)
        vel[-1] = dtheta[-1] / (td[-1] - 0.5 * blends[-1])
    else:
        vel[-1] = 0.0
    for k in range(1, n - 1):
        blends[k] = abs(vel[k] - vel[k - 1]) / accel
    linear = td - 0.5 * blends[:-1] - 0.5 * blends[1:]
    linear[0] -= 0.5 * blends[0]
    linear[-1] -= 0.5 * blends[-1]
    if np.any(linear < -1e-12 * np.max(td)):
        return None
    linear = np.maximum(linear, 0.0)
    pieces = [(blends[0], math.copysign(accel, vel[0]) if blends[0] > 0 else 0.0)]
    for k in range(n - 1):
        pieces.append((linear[k], 0.0))
        if k + 1 < n - 1:
            dv = vel[k + 1] - vel[k]
            pieces.append((blends[k + 1], dv / blends[k + 1] if blends[k + 1] > 0 else 0.0))
    pieces.append((blends[-1], -vel[-1] / blends[-1] if blends[-1] > 0 else 0.0))
    return pieces, vel


def _merge_quadratic_pieces(starts: np.ndarray, per_joint) -> tuple[np.ndarray, np.ndarray]:
    """Common breakpoints for joints whose quadratic pieces switch at different times.

    ``per_joint[j]`` is a list of (duration, acceleration) from rest at ``starts[j]``."""
    T = max(sum(d for d, _ in pieces) for pieces in per_joint)
    cuts = {0.0, T}
    tables = []
    for pieces in per_joint:
        t = 0.0
        rows = []
        for dur, acc in pieces:
            if dur > 0:
                rows.append((t, t + dur, acc))
                cuts.add(t + dur)
            t += dur
        tables.append(rows)
    cuts = np.array(sorted(cuts))
    keep = np.concatenate([[True], np.diff(cuts) > 1e-12 * T])
    breaks = cuts[keep]
    breaks[-1] = T
    coefs = np.zeros((len(breaks) - 1, DEGREE + 1, 4))
    for j, rows in enumerate(tables):
        pos, vel, t = float(starts[j]), 0.0, 0.0
        r = 0
        for k in range(len(breaks) - 1):
            t0, t1 = breaks[k], breaks[k + 1]
            mid = 0.5 * (t0 + t1)
            while r < len(rows) and rows[r][1] <= mid:
                r += 1
            acc = rows[r][2] if r < len(rows) and rows[r][0] <= mid else 0.0
            coefs[k, 0, j], coefs[k, 1, j], coefs[k, 2, j] = pos, vel, 0.5 * acc
            h = t1 - t0
            pos += vel * h + 0.5 * acc * h * h
            vel += acc * h
            t = t1
    return breaks, coefs


def _plan_lspb_via(pts, durations, v, a):
    seg = np.abs(np.diff(pts, axis=0))
    if a is None:
        raise InputError("linear segments with parabolic blends need acceleration limits "
                         "([limits] acceleration in the robot file, or acceleration=)")
    given = durations is not None
    td = (np.array(durations, dtype=float) if given else
          np.max(np.maximum(seg / v, np.sqrt(4.0 * seg / a)), axis=1))
    for _ in range(400):
        plans = [_lspb_joint(pts[:, j], td, a[j]) for j in range(4)]
        bad = np.zeros(len(td), dtype=bool)
        for j, plan in enumerate(plans):
            if plan is None:
                bad[:] = True  # a blend that does not fit: lengthen every segment a little
                continue
            if v is not None:
                bad |= np.abs(plan[1]) > v[j] * (1.0 + 1e-12)
        if not bad.any():
            break
        if given:
            raise InputError("the durations do not fit linear segments with parabolic blends "
                             "within the velocity and acceleration limits; lengthen them")
        td = np.where(bad, td * 1.02, td)
    else:  # pragma: no cover - the 2 % growth always ends far earlier
        raise InputError("could not fit blends into the segments")
    breaks, coefs = _merge_quadratic_pieces(pts[0], [p[0] for p in plans])
    end = Reference(breaks=breaks, coefs=coefs, q_start=pts[0]).q_end
    if not np.allclose(end, pts[-1], rtol=0.0, atol=1e-9):  # pragma: no cover - a bug guard
        raise InputError(f"blended path misses its end point by {np.abs(end - pts[-1]).max():.3g}")
    return breaks, coefs


# --------------------------------------------------------------------------- joining


def _shift_origin(c: np.ndarray, dt: float) -> np.ndarray:
    """Coefficients (6, 4) of the same polynomial about an origin moved by dt."""
    from math import comb

    out = np.zeros_like(c)
    for j in range(DEGREE + 1):
        for i in range(j + 1):
            out[i] += comb(j, i) * dt ** (j - i) * c[j]
    return out


def concatenate(references, *, kind: str = "sequence", t_final: float | None = None,
                tol: float = 1e-9) -> Reference:
    """One reference made of several played one after another.

    Each must start where the previous one ends (to ``tol``), at rest or with the same
    velocity; a step reference may only come first.

    Returns
    -------
    Reference whose breaks are the joined breaks (reference n starts at the sum of the
    durations before it) and whose q_start is the first reference's.
    """
    refs = list(references)
    if not refs:
        raise InputError("nothing to join: give at least one reference")
    breaks = [np.asarray(refs[0].breaks) - refs[0].breaks[0]]
    coefs = [np.asarray(refs[0].coefs)]
    t = float(breaks[0][-1])
    for n, ref in enumerate(refs[1:], start=2):
        if ref.kind == "step":
            raise InputError(f"reference {n} is a step: a step may only come first")
        q_prev, qd_prev, _ = refs[n - 2].evaluate(refs[n - 2].breaks[-1])
        q_next, qd_next, _ = ref.evaluate(ref.breaks[0])
        if np.max(np.abs(q_prev - q_next)) > tol or np.max(np.abs(qd_prev - qd_next)) > 1e-6:
            raise InputError(f"reference {n} starts at q = {np.round(q_next, 9).tolist()}, "
                             f"not where reference {n - 1} ends "
                             f"(q = {np.round(q_prev, 9).tolist()})")
        b = np.asarray(ref.breaks) - ref.breaks[0]
        breaks.append(b[1:] + t)
        coefs.append(np.asarray(ref.coefs))
        t += float(b[-1])
    all_breaks = np.concatenate(breaks)
    return Reference(breaks=all_breaks, coefs=np.concatenate(coefs), q_start=refs[0].q_start,
                     kind=kind, t_final=t if t_final is None else _check_time(t_final, "end time"))
