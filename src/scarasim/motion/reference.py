"""Joint references: t -> (q, q', q'') as piecewise polynomials.

Every reference is a :class:`Reference`: breakpoints ``breaks`` (m + 1,) and coefficients
``coefs`` (m, 6, 4) so that on piece k, ``q(t) = sum_j coefs[k, j] (t - breaks[k])**j``.  Before
the first breakpoint and after the last the reference holds its end value at rest.  The robot
starts at ``q_start`` at rest (for a step this differs from q(0)).  The same arrays drive the
compiled closed loop (kernel.py), so a new kind of reference only has to produce them.

Here: the type and the references that need no rate limits (quintic, step, samples and CSV,
hold, concatenate); the planned profiles within the limits are in trajectory.py.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common.errors import InputError, JointLimitError

DEGREE = 5  # coefficient slots per piece (quintic)

#: Shortest move, hold or run, s.  The fastest physics of the loop is the armature's electrical
#: time constant L/R (0.37 ms on the paper's drives, 0.29 ms on tests/data/asym.toml); a move
#: faster than a fraction of it is a step to the drives (use a step), and far below it a
#: quintic's 1/T**5 overflows (T < ~1e-62 s).
MIN_DURATION_S = 1e-4
#: Longest move, hold or run, s (116 days).  Far beyond what the step and sample caps of a
#: simulation reach, and far below where a quintic's T**5 overflows (T > ~1e61 s).
MAX_DURATION_S = 1e7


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


def check_arrays(ref: Reference) -> None:
    """Refuse a Reference (one built by hand, say) whose arrays the compiled loop cannot read:
    wrong shapes, breaks that do not increase, NaN or infinite values.  The constructors
    here never build one."""
    b, c, q0 = (np.asarray(a) for a in (ref.breaks, ref.coefs, ref.q_start))
    if b.ndim != 1 or b.size < 2 or c.shape != (b.size - 1, DEGREE + 1, 4) or q0.shape != (4,):
        raise InputError(f"reference: breaks {b.shape}, coefs {c.shape}, q_start {q0.shape}; "
                         f"allowed (m + 1,), (m, {DEGREE + 1}, 4), (4,) with m >= 1")
    if not (np.isfinite(b).all() and (np.diff(b) > 0).all()):
        raise InputError(f"reference: breaks must be finite and increase strictly; got "
                         f"{b.tolist()[:8]}")
    if not np.isfinite(c).all():
        k = int(np.flatnonzero(~np.all(np.isfinite(c), axis=(1, 2)))[0])
        raise InputError(f"reference: piece {k + 1} (t = {b[k]:g} .. {b[k + 1]:g} s) has NaN "
                         "or infinite coefficients")
    if not np.isfinite(q0).all():
        raise InputError(f"reference: q_start contains NaN or infinite values: {q0.tolist()}")


def check_q(robot, q, name: str) -> np.ndarray:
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


def check_time(value: float, name: str) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be a positive number of seconds; got {value}")
    if value < MIN_DURATION_S:
        raise InputError(f"{name} {value:g} s is shorter than the floor MIN_DURATION_S = "
                         f"{MIN_DURATION_S:g} s (a fraction of the drives' electrical time "
                         "constant L/R); for an instant move use a step")
    if value > MAX_DURATION_S:
        raise InputError(f"{name} {value:g} s is longer than MAX_DURATION_S = "
                         f"{MAX_DURATION_S:g} s")
    return value


def quintic(robot, q_start, q_end, t_move: float, *, t_final: float | None = None) -> Reference:
    """Quintic from q_start to q_end over t_move seconds (zero velocity and acceleration at
    both ends), then hold.  The path is the straight line in joint space.

    >>> from scarasim import load_robot
    >>> ref = quintic(load_robot("paper"), [0, 1, 0, 0], [1, 1, 0, 0], 1.0)
    >>> ref.evaluate(0.5)[0].round(6).tolist(), ref.evaluate(0.5)[1].round(6).tolist()
    ([0.5, 1.0, 0.0, 0.0], [1.875, 0.0, 0.0, 0.0])
    """
    q0 = check_q(robot, q_start, "start configuration")
    q1 = check_q(robot, q_end, "end configuration")
    T = check_time(t_move, "move time")
    d = q1 - q0
    coefs = np.zeros((1, DEGREE + 1, 4))
    coefs[0, 0] = q0
    coefs[0, 3] = 10.0 * d / T ** 3
    coefs[0, 4] = -15.0 * d / T ** 4
    coefs[0, 5] = 6.0 * d / T ** 5
    tf = T if t_final is None else check_time(t_final, "end time")
    return Reference(breaks=np.array([0.0, T]), coefs=coefs, q_start=q0, kind="quintic",
                     t_final=tf)


def step(robot, q_start, q_end, *, t_final: float = 1.0) -> Reference:
    """Set point that jumps from q_start to q_end at t = 0 (the Simulink step)."""
    q0 = check_q(robot, q_start, "start configuration")
    q1 = check_q(robot, q_end, "end configuration")
    tf = check_time(t_final, "end time")
    return Reference(breaks=np.array([0.0, tf]), coefs=constant_piece(q1), q_start=q0,
                     kind="step", t_final=tf)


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
    check_time(t[-1] - t[0], "the samples' time span")
    with np.errstate(all="ignore"):
        spline = CubicSpline(t, q, axis=0, bc_type="clamped" if t.size == 2 else "not-a-knot")
    coefs = np.zeros((t.size - 1, DEGREE + 1, 4))
    for j in range(4):  # scipy stores the highest power first
        coefs[:, j, :] = spline.c[3 - j]
    if not np.all(np.isfinite(coefs)):  # samples so close in time that 1/h**3 overflows
        raise InputError(f"the samples are too close in time for a spline (shortest spacing "
                         f"{np.min(np.diff(t)):g} s): its coefficients overflow")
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


def constant_piece(q) -> np.ndarray:
    c = np.zeros((1, DEGREE + 1, 4))
    c[0, 0] = q
    return c


def hold(robot, q, duration: float) -> Reference:
    """Stay at q (at rest) for ``duration`` seconds."""
    q = check_q(robot, q, "hold configuration")
    T = check_time(duration, "hold time")
    return Reference(breaks=np.array([0.0, T]), coefs=constant_piece(q), q_start=q,
                     kind="hold", t_final=T)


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
                     kind=kind, t_final=t if t_final is None else check_time(t_final, "end time"))
