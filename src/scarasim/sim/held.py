"""The plant between two sample instants of a sampled controller (sim/servo.py), integrated by
an explicit Dormand-Prince 5(4) step that spans the whole interval.

Between instants the voltages are held, so the plant is the loop's right-hand side with its
gains at zero (servo.plant_parameters): V_j = P[D_VFF], already clamped by the sampled loop.
:func:`held_rhs` is that right-hand side without the reference and the clamp (the same blocks,
loop.motor and loop.rigid_body, so the same numbers as kernel.rhs of the plant's parameters).
An interval short against the electrical time constant L/R (at 8 kHz, 125 us = 0.34 L/R for the
paper robot) lies well inside the explicit step's stability region: one DP5 step of six cheap
right-hand sides there costs a fraction of a RODAS4 step (Jacobian, LU, six stages).  The last
slope of an interval is the first of the next (FSAL): only the currents' slopes change with the
new voltage, and they are recomputed from it.  A cheaper third-order pair (Bogacki-Shampine
3(2)) was measured and left out: too inaccurate on the electrical mode (docs/control.md
"Performance").
"""

from __future__ import annotations

import math

from ..common.jit import jit as _jit, jit_inline as _jit_inline
from .kernel import (D_L, D_R, D_VFF, DIVERGED, NX, OK, P_DRIVE, P_STRIDE, STEP_TOO_SMALL,
                     TOO_MANY_STEPS, _error_norm, dense_state, dp5_error, dp5_solution,
                     dp5_stage_state)
from .loop import motor, rigid_body, thrust_force

NXP = 9  # the plant's integrated states: q, qd, i (its ki = 0: z is not integrated)
#: A span at most this many electrical time constants L/R long is integrated by the explicit
#: step; a longer one by RODAS4 (kernel.integrate_into), whose step the electrical mode does not
#: bound.  Measured on paper-3 (sampled PD, CPU time, one run): explicit 5.5 / 4.3 / 3.8 / 4.9 ms
#: at 1000 / 500 / 200 / 100 Hz (2.7 to 37 L/R), RODAS4 34 / 26 / 16 / 30 ms.
EXPLICIT_SPAN_TAUS = 30.0
SMALL_ERROR = 1.8e-4  # below (0.9 / 5)^5 the step-size factor 0.9 err^-1/5 exceeds its cap 5


@_jit
def electrical_time(P):
    """The shortest electrical time constant L/R of the three drives (s)."""
    tau = math.inf
    for j in range(3):
        o = P_DRIVE + j * P_STRIDE
        tau = min(tau, P[o + D_L] / P[o + D_R])
    return tau


@_jit_inline
def held_rhs(x, P, dx):
    """dx[:9]/dt of the plant at x under the held voltages P[D_VFF]."""
    Q0 = Q1 = Q2 = 0.0
    for j in range(3):  # a loop, not three inlined copies (loop.rhs_sides)
        dx[6 + j], Q = motor(P[P_DRIVE + j * P_STRIDE + D_VFF], x, P, j)
        if j == 0:
            Q0 = Q
        elif j == 1:
            Q1 = Q
        else:
            Q2 = Q
    rigid_body(x, P, Q0, Q1, Q2 + thrust_force(x, P), dx)


@_jit_inline
def new_voltages(x, P, dx):
    """The currents' slopes dx[6:9] under new held voltages (the rest of dx, the mechanics,
    does not depend on them): makes a slope at x one under the new voltages."""
    for j in range(3):
        dx[6 + j] = motor(P[P_DRIVE + j * P_STRIDE + D_VFF], x, P, j)[0]


@_jit_inline
def _into_row(f, K, s):
    """K[s, :9] = f[:9], element by element: a view K[s] made inside the step loop costs
    its reference counting every stage."""
    for m in range(NXP):
        K[s, m] = f[m]


@_jit_inline
def _step_status(steps, max_steps, h, t):
    """OK, or why no further step is taken: the step budget spent, or a step too small."""
    if steps >= max_steps:
        return TOO_MANY_STEPS
    return STEP_TOO_SMALL if h < 1e-14 * max(1.0, abs(t)) else OK


@_jit_inline
def _step_factor(err):
    """0.9 err^-1/5, at most 5 (no pow for a small error)."""
    return 0.9 * err ** -0.2 if err > SMALL_ERROR else 5.0


@_jit_inline
def _next_step(h, err, rejected, last, h_wanted, h_max):
    """The size of the step after an accepted one of size h and error err; after a span's last
    step at least the size wanted before it was cut to land on the instant."""
    if last and not rejected and 5.0 * h <= h_wanted:  # the factor cannot matter: no pow
        return min(h_wanted, h_max)  # (the common case: a span shorter than the step wanted)
    fac = _step_factor(err)
    h = min(h * (min(1.0, fac) if rejected else min(5.0, fac)), h_max)
    return max(h, min(h_wanted, h_max)) if last else h


@_jit_inline
def held_span(tl, n, x, P, rtol, atol, h, h_max, max_steps, state_bound, K, xs, xn, err_est,
              f, w, Y):
    """Integrate the plant from tl[0] to tl[n - 1] by DP5 with error control (first step h,
    at most h_max), x advanced in place; the states at tl[1:n] into Y[1:n] (from the quartic
    dense output, the last one the step's end itself).  K (7, NX): K[0] the slope at (tl[0], x)
    on entry, the slope at the end on return; xs, xn, err_est, f (NX,), w (7,): scratch (own
    arrays, not rows of one: a view made every span costs its reference counting).  Returns (status, the time
    reached, the next step's size, n_accepted, n_rejected)."""
    t, t_end = tl[0], tl[n - 1]
    j, n_acc, n_rej, rejected = 1, 0, 0, False
    while j < n:
        status = _step_status(n_acc + n_rej, max_steps, h, t)
        if status != OK:
            return status, t, h, n_acc, n_rej
        h_wanted = h
        last = t + h >= t_end
        if last:  # land on the instant; the step size wanted goes on into the next span
            h = t_end - t
        for s in range(1, 6):
            dp5_stage_state(x, K, h, s, NXP, xs)
            held_rhs(xs, P, f)
            _into_row(f, K, s)
        dp5_solution(x, K, h, NXP, xn)
        held_rhs(xn, P, f)
        _into_row(f, K, 6)
        dp5_error(K, h, NXP, err_est)
        err, finite = _error_norm(x, xn, err_est, NXP, atol, rtol, state_bound)
        if err > 1.0 or not finite:  # redo smaller (not finite: maybe only too long a step)
            if not finite and h <= 1e-10:
                return DIVERGED, t, h, n_acc, n_rej
            h *= max(0.2, _step_factor(err)) if finite else 0.25
            n_rej += 1
            rejected = True
            continue
        t_new = t_end if last else t + h
        while j < n and tl[j] <= t_new:
            if tl[j] == t_new:
                for m in range(NXP):
                    Y[j, m] = xn[m]
            else:
                dense_state(x, K, h, (tl[j] - t) / h, NXP, w, Y, j)
            for m in range(NXP, NX):
                Y[j, m] = 0.0
            j += 1
        for m in range(NXP):  # (element loops: a slice copy allocates a temporary)
            x[m] = xn[m]
            K[0, m] = K[6, m]
        t = t_new
        n_acc += 1
        h = _next_step(h, err, rejected, last, h_wanted, h_max)
        rejected = False
    return OK, t, h, n_acc, n_rej
