"""The closed loop with a drilling thrust, its switch at the plate surface integrated as a
contact (docs/model.md §7.2, "At the plate surface").

The thrust -(F0 + C max(d3', 0)) acts while the tool is below the surface (d3 > d3_surface).
Stepped through as a discontinuous right-hand side, a quill whose drive cannot push through F0
bounces on the surface for as long as it presses on it (every half millisecond: 24,000 explicit
steps per hole of the drilling example).  Here the quill is in one of three modes, each with a
smooth right-hand side:

- ABOVE: no thrust;  BELOW: the thrust on (cutting);
- RESTING on the surface: d3 = d3_surface and d3' = 0 held, the plate pushing back with the
  contact force f in (-F0, 0) that keeps d3'' = 0 (the Filippov / equivalent-force solution).

A step never crosses the surface nor the edges of the contact-force range: the crossing is
located on the step's dense output and the step ends there; :func:`mode_at_surface` then picks
the next mode (a tool arriving that cannot cut stops on the surface: an inelastic contact).  The modes' steps are RODAS4's (rodas.py, the clamp corners and reference breaks
handled as in kernel.integrate_into).
"""

from __future__ import annotations

import math

import numpy as np

from ..common.jit import jit as _jit, jit_borrowing as _jit_borrowing, jit_inline as _jit_inline
from ..model.fastkin import sincos
from . import kernel, rodas
from .loop import (DIVERGED, NX, OK, P_F0, P_FC, P_SURF, STEP_TOO_SMALL, TOO_MANY_STEPS,
                   jacobian, mass_adjugate, rhs_sides)

ABOVE, BELOW, RESTING = 0, 1, 2
GIVEN = 3  # the row of mode_parameters that is P as given (the surface, F0)


@_jit
def mode_parameters(P):
    """The parameter vectors of the three modes and P (4, NP): the thrust off, on, the RESTING
    row whose F0 :func:`field` sets to the contact force (C = 0: the quill does not move)."""
    Pm = np.empty((4, P.shape[0]))
    for m in range(4):
        Pm[m, :] = P
    Pm[ABOVE, P_SURF] = math.inf
    Pm[BELOW, P_SURF] = -math.inf
    Pm[RESTING, P_SURF] = -math.inf
    Pm[RESTING, P_FC] = 0.0
    return Pm


@_jit
def contact_force(t, x, Pm, breaks, coefs, dx):
    """The force f on the quill (N, negative pushes up) that makes d3'' = 0 at (t, x): d3'' of
    the loop without thrust plus f times (M^-1)_33 (dx: scratch)."""
    rhs_sides(t, x, Pm[ABOVE], breaks, coefs, dx)
    minv = mass_adjugate(Pm[ABOVE], sincos(x[1])[1])
    return -dx[5] / (minv[5] * minv[6])


@_jit
def field(t, x, Pm, mode, breaks, coefs, dx):
    """dx/dt of the loop in ``mode`` at (t, x) into dx; returns the clamp sides (loop.rhs_sides).
    RESTING: the plate's contact force applied, d3 and d3' held."""
    if mode != RESTING:
        return rhs_sides(t, x, Pm[mode], breaks, coefs, dx)
    Pm[RESTING, P_F0] = -contact_force(t, x, Pm, breaks, coefs, dx)
    sides = rhs_sides(t, x, Pm[RESTING], breaks, coefs, dx)
    dx[2] = 0.0
    dx[5] = 0.0
    return sides


@_jit
def mode_gap(t, x, Pm, mode, breaks, coefs, dx):
    """Positive while ``mode`` holds at (t, x), its sign change the mode's end: the tool's
    height above (ABOVE) or depth below (BELOW) the surface; RESTING: the distance of the
    contact force from the nearer end of (-F0, 0)."""
    surf = Pm[GIVEN, P_SURF]
    if mode == ABOVE:
        return surf - x[2]
    if mode == BELOW:
        return x[2] - surf
    f = contact_force(t, x, Pm, breaks, coefs, dx)
    return min(f + Pm[GIVEN, P_F0], -f)


@_jit
def mode_at_surface(t, x, Pm, breaks, coefs, dx):
    """The mode from a state on the surface (x[2] = d3_surface).  A tool leaving the plate
    (d3' < 0) goes on above it.  Otherwise, with the drive's contact force f at rest: f <= -F0
    cuts (BELOW, at its speed), else the tool stops there (d3' = 0: an inelastic contact) and
    rests on the plate for f < 0 or lifts off (ABOVE) for f >= 0."""
    if x[5] < 0.0:
        return ABOVE
    v = x[5]
    x[5] = 0.0
    f = contact_force(t, x, Pm, breaks, coefs, dx)
    if f <= -Pm[GIVEN, P_F0]:
        x[5] = v
        return BELOW
    return RESTING if f < 0.0 else ABOVE


@_jit
def start_mode(t, x, Pm, breaks, coefs, dx):
    """The mode of the initial state: by its side of the surface, or the rule on it."""
    surf = Pm[GIVEN, P_SURF]
    if x[2] > surf:
        return BELOW
    if x[2] < surf:
        return ABOVE
    return mode_at_surface(t, x, Pm, breaks, coefs, dx)


@_jit_inline
def _illinois(a, ga, b, gb, c, gc, kept):
    """The bracket [a, b] (gap >= 0 at a, < 0 at b) narrowed by the point c of gap gc; an end
    kept twice in a row has its gap halved (the Illinois method's cure for a stuck end)."""
    if gc < 0.0:
        return a, ga * (0.5 if kept == -1 else 1.0), c, gc, -1
    return c, gc, b, gb * (0.5 if kept == 1 else 1.0), 1


@_jit
def mode_event(t, h, x, xn, f0, fn, nx, Pm, mode, breaks, coefs, xe, dx):
    """Fraction of the step (t, t + h] just past the end of ``mode`` (located on the cubic
    Hermite interpolant by the Illinois method), 1 when the mode holds at the step's end."""
    gb = mode_gap(t + h, xn, Pm, mode, breaks, coefs, dx)
    if gb >= 0.0:
        return 1.0
    ga = max(mode_gap(t, x, Pm, mode, breaks, coefs, dx), 0.0)
    a, b = 0.0, 1.0
    kept = 0  # which end the last two updates kept (Illinois: halve a stuck end's value)
    for m in range(nx, NX):
        xe[m] = x[m]
    for _ in range(80):
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        rodas.hermite(x, f0, xn, fn, h, c, nx, xe)
        gc = mode_gap(t + c * h, xe, Pm, mode, breaks, coefs, dx)
        a, ga, b, gb, kept = _illinois(a, ga, b, gb, c, gc, kept)
        if (b - a) * h <= 1e-14 * max(1.0, abs(t)):
            break
    return b


@_jit_inline
def _combination(coef, K, s, m):
    """sum over l < s of coef[s, l] K[l, m] (a row of a RODAS4 tableau)."""
    acc = 0.0
    for l in range(s):
        acc += coef[s, l] * K[l, m]
    return acc


@_jit
def _stage(t, h, x, f0, K, s, ft, G, piv, nx, Pm, mode, breaks, coefs, xs, fs):
    """Stage s of RODAS4 (rodas.py) into K[s], on the mode's right-hand side."""
    src = f0
    if s > 0:
        for m in range(nx):
            xs[m] = x[m] + _combination(rodas.A, K, s, m)
        field(t + rodas.ALPHA[s] * h, xs, Pm, mode, breaks, coefs, fs)
        src = fs
    hg = h * rodas.GAMMAS[s]
    for m in range(nx):
        K[s, m] = src[m] + hg * ft[m] + _combination(rodas.C, K, s, m) / h
    rodas.lu_solve(G, nx, piv, K[s])


@_jit
def _mode_jacobian(t, x, f0, Pm, mode, breaks, coefs, nx, J, ft, scratch):
    """The Jacobian of the mode's right-hand side (f0 there at (t, x)) into J and ft.

    RESTING: loop.jacobian at the contact force f(x), plus the field's change with f (one more
    evaluation: it is affine in f) times the gradient of f (from the thrust-off Jacobian's d3''
    row; ``scratch``: (NX + 3, NX)); d3 and d3' held: their rows and columns zero."""
    if mode != RESTING:
        jacobian(t, x, f0, Pm[mode], breaks, coefs, nx, J, ft)
        return
    dx, df, grad = scratch[NX], scratch[NX + 1], scratch[NX + 2]
    f = contact_force(t, x, Pm, breaks, coefs, dx)  # dx: the field without thrust
    jacobian(t, x, dx, Pm[ABOVE], breaks, coefs, nx, scratch[:NX], ft)
    _contact_gradient(x, dx[5], Pm, scratch[5], nx, grad)
    Pm[RESTING, P_F0] = -(f + 1.0)
    rhs_sides(t, x, Pm[RESTING], breaks, coefs, df)
    Pm[RESTING, P_F0] = -f
    rhs_sides(t, x, Pm[RESTING], breaks, coefs, dx)
    for a in range(nx):
        df[a] -= dx[a]  # d(field)/df
    for a in range(nx):
        for b in range(nx):
            scratch[a, b] = df[a] * grad[b]
    jacobian(t, x, f0, Pm[RESTING], breaks, coefs, nx, J, ft)
    for a in range(nx):
        for b in range(nx):
            held = a == 2 or a == 5 or b == 2 or b == 5
            J[a, b] = 0.0 if held else J[a, b] + scratch[a, b]
    ft[2] = 0.0
    ft[5] = 0.0


@_jit_inline
def _contact_gradient(x, d3dd, Pm, row5, nx, grad):
    """The gradient of the contact force f = -d3''(no thrust) / (M^-1)_33 into grad, from
    row5 = d d3''/dx (no thrust); (M^-1)_33's dependence on q2 by a central difference."""
    eps = 1e-6
    hi = mass_adjugate(Pm[ABOVE], sincos(x[1] + eps)[1])
    lo = mass_adjugate(Pm[ABOVE], sincos(x[1] - eps)[1])
    dm = (1.0 / (hi[5] * hi[6]) - 1.0 / (lo[5] * lo[6])) / (2.0 * eps)
    minv = mass_adjugate(Pm[ABOVE], sincos(x[1])[1])
    m = 1.0 / (minv[5] * minv[6])
    for b in range(nx):
        grad[b] = -row5[b] * m
    grad[1] -= d3dd * dm


@_jit_inline
def _write_outputs(t_out, j_out, t, h, x, f0, xn, fn, nx, Y, resting):
    """The output rows inside (t, t + h] from the step's Hermite interpolant; the next row.
    A resting quill's d3 and d3' are written as held (not rounded by the interpolant)."""
    while j_out < t_out.shape[0] and t_out[j_out] <= t + h * (1.0 + 1e-13):
        rodas.hermite(x, f0, xn, fn, h, (t_out[j_out] - t) / h, nx, Y[j_out])
        if resting:
            Y[j_out, 2] = x[2]
            Y[j_out, 5] = 0.0
        Y[j_out, nx:] = 0.0  # z is not integrated without integral action
        j_out += 1
    return j_out


@_jit
def integrate_thrust_into(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps,
                          state_bound, Y):
    """kernel.integrate_into for a run with a drilling thrust (P[P_SURF] finite): the same
    arguments and returns, the surface handled as a contact (module docstring)."""
    if t_out.shape[0] == 0:
        return OK, 0.0, x0.copy(), 0, 0
    Y[:, :] = np.nan
    work = np.zeros((rodas.STAGES + 8 + 3 * NX + 3, NX))
    status, t, n_acc, n_rej = thrust_loop(x0, t_out, P, mode_parameters(P), breaks, coefs,
                                          rtol, atol, h_max, max_steps, state_bound, Y, work,
                                          np.empty(NX, np.int64))
    return status, t, work[rodas.STAGES].copy(), n_acc, n_rej


@_jit_borrowing
def thrust_loop(x0, t_out, P, Pm, breaks, coefs, rtol, atol, h_max, max_steps, state_bound,
                Y, work, piv):
    """:func:`integrate_thrust_into`'s loop on its scratch (work: the state x in row
    rodas.STAGES at the end; piv: the pivots): no reference counting, no allocation (as
    kernel.rodas_loop).  Returns (status, t, n_accepted, n_rejected)."""
    n_out = t_out.shape[0]
    nx = kernel._integrated_states(P)
    S = rodas.STAGES
    K = work[:S]
    x, xn, xs, f0, fn, fs, ft, xe = (work[S], work[S + 1], work[S + 2], work[S + 3],
                                     work[S + 4], work[S + 5], work[S + 6], work[S + 7])
    slopes = work[S + 3:S + 5]  # f0, fn: the Hermite interpolant's slopes (clamp corners)
    J = work[S + 8:S + 8 + NX]
    G = work[S + 8 + NX:S + 8 + 2 * NX]
    jac_scratch = work[S + 8 + 2 * NX:]
    for m in range(nx):
        x[m] = x0[m]
    t = t_out[0]
    t_end = t_out[n_out - 1]
    mode = start_mode(t, x, Pm, breaks, coefs, fs)
    for m in range(NX):
        Y[0, m] = x[m]
    j_out = 1
    sides = field(t, x, Pm, mode, breaks, coefs, f0)
    h = kernel.first_step(t_end - t, h_max)
    h_resume = 0.0  # after a step cut short at a switch: the step size to go on with
    n_acc = 0
    n_rej = 0
    rejected = False
    fresh_jac = False
    at_switch = False  # the step was cut to end at the mode's located end
    while j_out < n_out:
        if n_acc + n_rej >= max_steps:
            return TOO_MANY_STEPS, t, n_acc, n_rej
        if h < 1e-14 * max(1.0, abs(t)):
            return STEP_TOO_SMALL, t, n_acc, n_rej
        t_stop = min(t_end, kernel._next_break(t, breaks))
        if t + h >= t_stop:
            h = t_stop - t
        if not fresh_jac:
            _mode_jacobian(t, x, f0, Pm, mode, breaks, coefs, nx, J, ft, jac_scratch)
            fresh_jac = True
        if not rodas.w_factor(J, G, piv, h, nx):
            h *= 0.5
            n_rej += 1
            continue
        for s in range(S):
            _stage(t, h, x, f0, K, s, ft, G, piv, nx, Pm, mode, breaks, coefs, xs, fs)
        for m in range(nx):
            xn[m] = xs[m] + K[S - 1, m]  # stiffly accurate: the last stage's state
        err, finite = kernel._error_norm(x, xn, K[S - 1], nx, atol, rtol, state_bound)
        if not finite and h <= 1e-10:
            return DIVERGED, t, n_acc, n_rej
        fac = 0.9 * err ** (-1.0 / rodas.ORDER) if err > 0.0 else 6.0
        if not finite or err > 1.0:  # not finite: maybe only a too-large step, retry smaller
            h *= 0.25 if not finite else (0.2 if rejected else max(0.2, min(1.0, fac)))
            h_resume, rejected, at_switch = 0.0, True, False
            n_rej += 1
            continue
        t_new = t_stop if t + h >= t_stop else t + h
        sides_new = field(t_new, xn, Pm, mode, breaks, coefs, fn)
        th = kernel.clamp_event(t, h, x, xn, slopes, nx, Pm[mode], breaks, coefs, sides,
                                sides_new, fs, xe.reshape((1, NX)), True)
        th_mode = mode_event(t, h, x, xn, f0, fn, nx, Pm, mode, breaks, coefs, xe, fs)
        edge = max(kernel.EVENT_EDGE, kernel.EVENT_TIME_S / h)
        cut_at_mode = th_mode < 1.0 - edge and (th == 0.0 or th_mode < th)
        if th > 0.0 or cut_at_mode:  # redo the step, to end just past the switch
            h_resume, h = max(h, h_resume), (th_mode if cut_at_mode else th) * h
            at_switch = cut_at_mode
            n_rej += 1
            continue
        h_new = h * max(0.2, min(6.0, fac))
        if rejected:
            h_new = min(h_new, h)
        j_out = _write_outputs(t_out, j_out, t, h, x, f0, xn, fn, nx, Y, mode == RESTING)
        t = t_new
        j_out = kernel._fill_to_end(Y, j_out, t, t_end, xn, nx)
        for m in range(NX):
            x[m], f0[m] = xn[m], fn[m]
        sides, fresh_jac, rejected = sides_new, False, False
        n_acc += 1
        h, h_resume = min(max(h_new, h_resume), h_max), 0.0
        if th_mode < 1.0 or at_switch:  # the mode ended here: the next from the rule
            at_switch = False
            mode = _switch(t, x, Pm, mode, breaks, coefs, fs)
            sides = field(t, x, Pm, mode, breaks, coefs, f0)
    return OK, t, n_acc, n_rej


@_jit
def _switch(t, x, Pm, mode, breaks, coefs, dx):
    """The next mode where ``mode`` ended at (t, x), the tool on the surface (the hair past it
    that the located end leaves is taken off): RESTING ends by cutting (the contact force at
    -F0) or lifting off (at 0), the others by :func:`mode_at_surface`."""
    x[2] = Pm[GIVEN, P_SURF]
    if mode != RESTING:
        return mode_at_surface(t, x, Pm, breaks, coefs, dx)
    x[5] = 0.0
    f = contact_force(t, x, Pm, breaks, coefs, dx)
    return BELOW if f + Pm[GIVEN, P_F0] < -f else ABOVE


@_jit
def integrate_thrust(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound):
    """:func:`integrate_thrust_into` with a new output array; same returns with Y first."""
    Y = np.empty((t_out.shape[0], NX))
    return (Y,) + integrate_thrust_into(x0, t_out, P, breaks, coefs, rtol, atol, h_max,
                                        max_steps, state_bound, Y)


def integrator(P):
    """The integrator of a run with parameter vector P: this module's with a drilling thrust
    (P[P_SURF] finite), else kernel.integrate (same arguments and returns)."""
    return integrate_thrust if math.isfinite(P[P_SURF]) else kernel.integrate
