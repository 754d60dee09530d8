"""Planned joint references within the robot's velocity and acceleration limits.

Everything here builds references from the robot's velocity and acceleration limits ([limits]
velocity / acceleration of the robot file): synchronized point-to-point moves and multi-segment
paths through via points.  Each planner returns a plain :class:`Reference` (reference.py, whose
names this module re-exports), so its result plugs into simulation.simulate unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from ..common.errors import InputError, MissingDataError
from .reference import (DEGREE, MIN_DURATION_S, Reference, check_q, check_time,  # noqa: F401
                        constant_piece, concatenate, from_samples, hold, quintic, read_csv,
                        step)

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
    q0 = check_q(robot, q_start, "start configuration")
    q1 = check_q(robot, q_end, "end configuration")
    d = q1 - q0
    if t_move is not None:
        t_move = check_time(t_move, "move time")
    if not np.any(d != 0.0):
        if t_move is None:
            raise InputError("start and end configurations are the same: a move needs a "
                             "duration (t_move) or a different end")
        return hold(robot, q0, t_move) if t_final is None else \
            Reference(breaks=np.array([0.0, t_move]), coefs=constant_piece(q0), q_start=q0,
                      kind="hold", t_final=check_time(t_final, "end time"))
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

        ref = replace(ref, t_final=check_time(t_final, "end time"))
    return ref


def _quintic_limited(robot, q0, q1, t_move, v, a) -> Reference:
    d = np.abs(q1 - q0)
    if v is not None:
        t_v = QUINTIC_PEAK_VELOCITY * d / v  # per joint
        t_a = np.sqrt(QUINTIC_PEAK_ACCELERATION * d / a)
        t_min = float(np.max(np.maximum(t_v, t_a)))
        if t_move is None:  # the fastest move, but never shorter than the floor
            t_move = max(t_min, MIN_DURATION_S)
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
            if T < MIN_DURATION_S:  # the fastest move of a tiny distance: stretched to the floor
                T, t_blend, speed = _trapezoid_shape(MIN_DURATION_S, v_s, a_s)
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
    pts = np.array([check_q(robot, p, f"point {k + 1}") for k, p in enumerate(pts)])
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
        for k, h in enumerate(durations):
            check_time(h, f"durations[{k}]")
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
                    else check_time(t_final, "end time"))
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
