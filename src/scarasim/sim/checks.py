"""What a run needs before it starts: its integrator settings and inputs checked (one clear
error naming the bad argument instead of a ZeroDivisionError or a "diverged at t = 0 s"), and
its step budget estimated (a run that cannot finish within ``max_steps`` is refused at once,
not after minutes of integration).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from . import kernel
from ..common.errors import InputError
from ..motion.reference import Reference, check_arrays, check_time

MAX_SAMPLES = 10_000_000  # output samples of one run
MAX_STEPS = 10**12  # integrator steps of one run (the compiled loop counts in int64)
MIN_H_MAX = 1e-9  # s: a largest step below this only ends in a step-size underflow


@dataclass(frozen=True)
class Settings:
    """Checked settings of one integration."""

    t: np.ndarray  # output times, s
    rtol: float
    atol: np.ndarray  # (NX,)
    h_max: float  # s
    max_steps: int

    @property
    def t_end(self) -> float:
        return float(self.t[-1])


def time_grid(t_end: float, dt_out: float) -> np.ndarray:
    """Output times 0 .. t_end every dt_out (the last interval may be shorter)."""
    t_end = _number(t_end, "end time")
    if not math.isfinite(t_end) or t_end <= 0:
        raise InputError(f"end time must be a positive number of seconds; got {t_end}")
    dt_out = _number(dt_out, "output step dt_out")
    if not math.isfinite(dt_out) or dt_out <= 0:
        raise InputError(f"output step dt_out must be a positive number of seconds; got {dt_out}")
    ratio = t_end / dt_out  # inf for a subnormal dt_out
    n = round(ratio) if ratio < MAX_SAMPLES + 1 else MAX_SAMPLES + 1
    if n < 1 or n > MAX_SAMPLES:
        raise InputError(f"t_end / dt_out = {ratio:.3g} output samples; allowed 1 .. "
                         f"{MAX_SAMPLES:.0e}")
    if abs(n * dt_out - t_end) < 1e-9 * t_end:
        return np.linspace(0.0, t_end, n + 1)
    return np.append(np.arange(0.0, t_end, dt_out), t_end)


def settings(reference: Reference, *, t_end, dt_out, rtol, atol, default_atol, h_max,
             max_steps) -> Settings:
    """Checked integrator settings; the reference's arrays checked too (a Reference built by
    hand may hold NaN).  ``t_end`` None is the reference's t_final, ``h_max`` None
    :func:`default_h_max`."""
    check_arrays(reference)
    t_end = reference.t_final if t_end is None else t_end
    t = time_grid(check_time(_number(t_end, "end time"), "end time"), dt_out)
    rtol = _number(rtol, "rtol")
    if not (math.isfinite(rtol) and 0.0 < rtol < 1.0):
        raise InputError(f"rtol = {rtol:g}: allowed a relative tolerance 0 < rtol < 1 "
                         "(default 1e-8)")
    atol_v = default_atol if atol is None else _atol(atol)
    h = default_h_max(t) if h_max is None else _number(h_max, "h_max")
    if not (math.isfinite(h) and h >= MIN_H_MAX):
        raise InputError(f"h_max = {h:g}: allowed a positive largest step in seconds, at least "
                         f"{MIN_H_MAX:g} s")
    return Settings(t=t, rtol=rtol, atol=np.ascontiguousarray(atol_v, dtype=float), h_max=h,
                    max_steps=_max_steps(max_steps))


#: The default largest step spans at most this many output intervals: the cubic dense output
#: between a step's ends is accurate over that span (a 100 ms step of a robot settling after a
#: step missed 1e-8 m at the 1 ms samples between its ends; 20 ms ones hold 2e-9 m).
MAX_OUTPUT_INTERVALS_PER_STEP = 20


def default_h_max(t: np.ndarray) -> float:
    """The largest step when none is given: t_end / 20, at most 20 output intervals (the first
    one), at least 1 us."""
    span = t[-1] / 20.0
    if len(t) > 1:
        span = min(span, MAX_OUTPUT_INTERVALS_PER_STEP * (t[1] - t[0]))
    return max(span, 1e-6)


def _number(value, name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number; got {value!r}") from None


def _atol(atol) -> np.ndarray:
    try:
        a = np.asarray(atol, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"atol must be numbers; got {atol!r}") from None
    if a.ndim == 0:
        a = np.full(kernel.NX, float(a))
    if a.shape != (kernel.NX,) or not np.all(np.isfinite(a)) or not np.all(a > 0):
        raise InputError(f"atol = {np.asarray(atol).tolist()}: allowed one positive finite "
                         f"number, or {kernel.NX} (one per state [q | qd | i | z])")
    return a


def _max_steps(value) -> int:
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok and isinstance(value, float) and value.is_integer():
        ok = True
    if not ok or not 1 <= value <= MAX_STEPS:
        raise InputError(f"max_steps = {value!r}: allowed a whole number of steps >= 1 (at most "
                         f"{MAX_STEPS:.0e})")
    return int(value)


def finite_inputs(**values) -> None:
    """Refuse NaN or infinite gains, forces and thrust by name (None: not given)."""
    for name, value in values.items():
        if value is None:
            continue
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{name} must be 3 numbers; got {value!r}") from None
        if a.shape != (3,):
            raise InputError(f"{name} must be 3 numbers (one per driven joint, or "
                             f"d3_surface, F0, C for thrust); got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name} = {a.tolist()} contains NaN or infinite values; allowed "
                             "3 finite numbers")
        if name in ("kp", "kd", "ki") and np.any(a < 0):
            raise InputError(f"{name} = {a.tolist()}: gains must be >= 0")


# --------------------------------------------------------------------------- step budget

#: A cap below this many steps is a deliberate short run (a probe, a test): running into it
#: takes well under a second, and the run returns its partial result as a failure.
CHECKED_CAP = 100_000


def check_step_budget(run: Settings) -> None:
    """Refuse a run whose step count exceeds max_steps before it starts, unless the cap is
    small (:data:`CHECKED_CAP`).  The integrators' steps (RODAS4, with or without a drilling
    thrust) are bounded by h_max only, not by the electrical mode, so a run needs at least
    t_end / h_max steps."""
    if run.max_steps < CHECKED_CAP:
        return
    needed = run.t_end / run.h_max
    if needed <= run.max_steps:
        return
    raise InputError(
        f"t_end = {run.t_end:g} s needs about {needed:.2g} integrator steps (h_max = "
        f"{run.h_max:.3g} s), more than max_steps = {run.max_steps}: shorten t_end to at most "
        f"{run.max_steps * run.h_max:.3g} s, or raise h_max or max_steps above {needed:.2g}")


def paper_loop_only(robot, what: str) -> None:
    """Refuse a robot that the compiled paper loop (kernel.py) alone cannot run: one with the
    plant options of model/plant.py or a sampled controller (``simulate`` runs those)."""
    reason = ("has plant options ([drives.4], [spline], [payload] or per-drive plant keys)"
              if robot.plant is not None else
              "has a sampled controller (sample_rate, cascade or computed-torque)"
              if robot.controller is not None and robot.controller.servo is not None else None)
    if reason:
        raise InputError(f"{robot.name} {reason}: {what} runs the paper's plant with a "
                         f"continuous PD/PID only; simulate() runs this robot")
