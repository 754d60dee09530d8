"""The integrator of the closed loop (the equations are in loop.py, re-exported here).

``integrate_into`` runs the L-stable Rosenbrock method RODAS4 (rodas.py) on the right-hand side
``rhs`` with its analytic ``jacobian``: the armature's electrical mode no longer bounds the step,
and no step straddles a drive's clamp corner or a reference break.  A run with a drilling
thrust goes to the explicit Dormand-Prince 5(4) integrator (``integrate_dp5_into``, the kernel's
integrator before): the quill bouncing on the plate surface keeps the steps short there, and an
explicit step costs a third of a Rosenbrock one (benchmarks/bench_stiff.py).
``integrate_batch`` runs many variants in parallel.
"""

from __future__ import annotations

import math

import numpy as np

from ..common.jit import COMPILED, jit as _jit, jit_inline as _jit_inline  # noqa: F401
from ..common.jit import jit_borrowing as _jit_borrowing, jit_parallel as _jit_parallel, prange
from . import rodas
from .loop import (  # noqa: F401  (the kernel's interface: layout, blocks, right-hand side)
    AW_BACKCALC, AW_CLAMPING, AW_NONE, D_AW, D_BK2, D_FEXT, D_INVL, D_K, D_KB, D_KD, D_KEK,
    D_KETAKT, D_KI, D_KP, D_L, D_R, D_RFF, D_VFF, D_VS, DIVERGED, NP, NX, OK, P_DRIVE, P_F0,
    P_FC, P_FFT, P_G3, P_H, P_M11_0, P_M11_C, P_M12_0, P_M13, P_M22, P_M33, P_STRIDE, P_SURF,
    STEP_TOO_SMALL, TOO_MANY_STEPS, clamp_gap, clamped_law, control, drive, jacobian, outputs,
    outputs_into, pack, ref_acc, ref_eval, ref_joint, ref_piece, ref_rates, reference_into, rhs,
    rhs_sides, thrust_at, thrust_force, windup_rate)
from .rodas import hermite

# Dormand-Prince 5(4) tableau, and Shampine's quartic dense output (as in scipy's RK45).
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])




@_jit_inline
def dense_state(x, K, h, th, nx, w, out, row):
    """The 4th-order dense output at t + th h into out[row, :nx] (w: scratch (7,))."""
    for l in range(7):
        w[l] = th * (_P[l, 0] + th * (_P[l, 1] + th * (_P[l, 2] + th * _P[l, 3])))
    for m in range(nx):
        acc = 0.0
        for l in range(7):
            acc += K[l, m] * w[l]
        out[row, m] = x[m] + h * acc



@_jit_inline
def dp5_stage_state(x, K, h, s, nx, xs):
    """The state of DP5's stage s (1..5) into xs[:nx], from the slopes K[:s]."""
    for m in range(nx):
        acc = 0.0
        for l in range(s):
            acc += _A[s, l] * K[l, m]
        xs[m] = x[m] + h * acc


@_jit_inline
def dp5_solution(x, K, h, nx, xn):
    """DP5's 5th-order solution at the step's end into xn[:nx]."""
    for m in range(nx):
        acc = 0.0
        for l in range(6):
            acc += _B[l] * K[l, m]
        xn[m] = x[m] + h * acc


@_jit_inline
def dp5_error(K, h, nx, e):
    """DP5's error estimate (5th - 4th order) into e[:nx]; K[6]: the slope at the end."""
    for m in range(nx):
        acc = 0.0
        for l in range(7):
            acc += _E[l] * K[l, m]
        e[m] = h * acc


#: A clamp corner within this fraction of a step's ends is left inside the step: the part of
#: the step beyond it is too short to matter (a located corner that the redone step ends a
#: hair short of would otherwise cut the next step to nothing).
EVENT_EDGE = 1e-6
EVENT_TIME_S = 1e-10  # s, the same for a switch this close to the step's ends
@_jit_inline
def _dense(x, xn, K, h, th, nx, w, out, cubic):
    """A state inside the step at t + th h into out[0]: the cubic Hermite interpolant (the
    stiff integrator: K[0], K[1] the slopes at the ends) or DP5's quartic dense output."""
    if cubic:
        hermite(x, K[0], xn, K[1], h, th, nx, out[0])
    else:
        dense_state(x, K, h, th, nx, w, out, 0)


@_jit
def corner_fraction(t, h, x, xn, K, nx, P, breaks, coefs, j, side, w, xe, cubic):
    """Fraction of the step (t, t + h] just past the corner (side +1: +Vs, -1: -Vs) of joint
    j's clamp, located on the dense output by the Illinois method; 1 when the step's ends do
    not bracket it."""
    ga = clamp_gap(t, x, P, breaks, coefs, j, side)
    gb = clamp_gap(t + h, xn, P, breaks, coefs, j, side)
    if ga * gb > 0.0 or ga == 0.0 or gb == 0.0:  # no sign change inside the step
        return 1.0
    a, b = 0.0, 1.0
    kept = 0  # which end the last two updates kept (Illinois: halve a stuck end's value)
    for m in range(nx, NX):
        xe[0, m] = x[m]
    for _ in range(60):
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        _dense(x, xn, K, h, c, nx, w, xe, cubic)
        gc = clamp_gap(t + c * h, xe[0], P, breaks, coefs, j, side)
        if gc * gb > 0.0:
            b, gb = c, gc
            if kept == -1:
                ga *= 0.5
            kept = -1
        else:
            a, ga = c, gc
            if kept == 1:
                gb *= 0.5
            kept = 1
        if b - a <= 1e-12:
            break
    return b


@_jit
def clamp_event(t, h, x, xn, K, nx, P, breaks, coefs, sides, sides_new, w, xe, cubic):
    """Fraction of the step (t, t + h] just past the first clamp corner inside it, or 0 when
    none lies inside (away from the step's ends); sides, sides_new: the three clamp sides at
    t and t + h; ``cubic``: locate on the Hermite interpolant of x, xn and the slopes K[0],
    K[1] (else on DP5's dense output from its stages K)."""
    first = 1.0
    for j in range(3):
        old, new = sides[j], sides_new[j]
        if new != old:
            side = float(old if old != 0 else new)  # the corner met first
            first = min(first, corner_fraction(t, h, x, xn, K, nx, P, breaks, coefs, j, side,
                                               w, xe, cubic))
    edge = max(EVENT_EDGE, EVENT_TIME_S / h)
    if edge < first < 1.0 - edge:
        return first
    return 0.0


@_jit_inline
def _integrated_states(P):
    """12, or 9 without integral action (z then has no effect: only q, qd, i are integrated)."""
    if P[P_DRIVE + D_KI] == 0.0 and P[P_DRIVE + P_STRIDE + D_KI] == 0.0 \
            and P[P_DRIVE + 2 * P_STRIDE + D_KI] == 0.0:
        return 9
    return NX


@_jit_inline
def _error_norm(x, xn, e, nx, atol, rtol, state_bound):
    """(RMS of the error estimate e over the states in units of their tolerances, whether the
    new state xn is finite and within the bound)."""
    err = 0.0
    finite = True
    for m in range(nx):
        sc = atol[m] + rtol * max(abs(x[m]), abs(xn[m]))
        err += (e[m] / sc) ** 2
        if not math.isfinite(xn[m]) or abs(xn[m]) > state_bound:
            finite = False
    return math.sqrt(err / nx), finite


@_jit_inline
def _fill_to_end(Y, j_out, t, t_end, xn, nx):
    """The next output row to write: all written (the rows left filled with xn) when rounding
    left t a hair short of t_end."""
    n_out = Y.shape[0]
    if j_out < n_out and t_end - t <= 1e-12 * max(1.0, abs(t_end)):
        for jj in range(j_out, n_out):
            for m in range(NX):
                Y[jj, m] = xn[m] if m < nx else 0.0
        return n_out
    return j_out


@_jit_inline
def _next_break(t, breaks):
    """The first reference break after t (inf beyond the last): the reference's higher
    derivatives jump there, so a step ends at it."""
    m = breaks.shape[0] - 1
    k = ref_piece(t, breaks)[0]
    for n in range(k + 1, m + 1):
        if breaks[n] > t * (1.0 + 1e-15) + 1e-300:
            return breaks[n]
    return math.inf


@_jit_inline
def _stage(t, h, x, f0, K, s, ft, G, piv, nx, P, breaks, coefs, xs, fs):
    """Stage s of RODAS4 into K[s]: solve W K_s = f(stage) + sum C K / h + h gamma_s f_t."""
    if s == 0:
        for m in range(nx):
            fs[m] = f0[m]
    else:
        for m in range(nx):
            acc = x[m]
            for l in range(s):
                acc += rodas.A[s, l] * K[l, m]
            xs[m] = acc
        rhs(t + rodas.ALPHA[s] * h, xs, P, breaks, coefs, fs)
    hg = h * rodas.GAMMAS[s]
    for m in range(nx):
        acc = fs[m] + hg * ft[m]
        for l in range(s):
            acc += rodas.C[s, l] / h * K[l, m]
        K[s, m] = acc
    rodas.lu_solve(G, nx, piv, K[s])


@_jit
def integrate_dp5_into(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound,
                       Y):
    """Integrate the closed loop from t_out[0] with adaptive Dormand-Prince 5(4) (explicit).

    Writes the state at the output times into Y (len(t_out), NX), from the 4th-order dense
    output (rows after a failure are NaN), and returns (status, t_stop, x_stop, n_accepted,
    n_rejected: steps redone, too inaccurate or cut short at a clamp's corner).
    ``atol`` is per state component (NX,).  A step inside which a drive's clamp switches (the
    right-hand side has a corner there, which the error estimate does not see) is redone up to
    just past the switch, so that no step straddles a corner; the electrical mode bounds the
    step where it is fast (explicit stability).
    """
    n_out = t_out.shape[0]
    if n_out == 0:  # nothing to compute (and no row 0 to write)
        return OK, 0.0, x0.copy(), 0, 0
    Y[:, :] = np.nan
    nx = _integrated_states(P)
    K = np.zeros((7, NX))
    w = np.empty(7)
    x = x0.copy()
    if nx < NX:
        x[nx:] = 0.0
    xn = x.copy()
    xs = x.copy()
    xe = np.empty((1, NX))  # a state on the dense output (clamp corners)
    t = t_out[0]
    t_end = t_out[n_out - 1]
    Y[0, :] = x
    j_out = 1
    sides = rhs_sides(t, x, P, breaks, coefs, K[0])  # clamp sides at t
    h = min(1e-5, h_max)
    h_resume = 0.0  # after a step cut short at a clamp corner: the step size to go on with
    facold = 1e-4
    n_acc = 0
    n_rej = 0
    rejected = False
    while j_out < n_out:
        if n_acc + n_rej >= max_steps:
            return TOO_MANY_STEPS, t, x, n_acc, n_rej
        if h < 1e-14 * max(1.0, abs(t)):
            return STEP_TOO_SMALL, t, x, n_acc, n_rej
        if t + h > t_end:
            h = t_end - t
        for s in range(1, 6):
            dp5_stage_state(x, K, h, s, nx, xs)
            rhs(t + _C[s] * h, xs, P, breaks, coefs, K[s])
        dp5_solution(x, K, h, nx, xn)
        sides_new = rhs_sides(t + h, xn, P, breaks, coefs, K[6])
        dp5_error(K, h, nx, xs)
        err, finite = _error_norm(x, xn, xs, nx, atol, rtol, state_bound)
        if not finite:  # maybe only a too-large step: retry smaller before declaring divergence
            if h <= 1e-10:
                return DIVERGED, t, x, n_acc, n_rej
            h *= 0.25
            n_rej += 1
            rejected = True
            continue
        # step size control with Hairer's stabilized (PI) controller, as in DOPRI5
        fac11 = err ** 0.17 if err > 0.0 else 0.0
        if err <= 1.0:
            th = clamp_event(t, h, x, xn, K, nx, P, breaks, coefs, sides, sides_new, w, xe,
                             False)
            if th > 0.0:  # redo the step, to end just past the clamp's corner
                h_resume, h = h, th * h
                n_rej += 1
                continue
            fac = fac11 / facold ** 0.04 / 0.9
            fac = max(0.1, min(5.0, fac))
            h_new = h / fac if fac > 0.0 else h * 10.0
            if rejected:
                h_new = min(h_new, h)
            facold = max(err, 1e-4)
            # dense output for the output times inside (t, t + h]
            while j_out < n_out and t_out[j_out] <= t + h * (1.0 + 1e-13):
                dense_state(x, K, h, (t_out[j_out] - t) / h, nx, w, Y, j_out)
                for m in range(nx, NX):
                    Y[j_out, m] = 0.0  # z is not integrated without integral action
                j_out += 1
            t = t + h
            j_out = _fill_to_end(Y, j_out, t, t_end, xn, nx)
            for m in range(nx):
                x[m] = xn[m]
                K[0, m] = K[6, m]
            sides = sides_new
            n_acc += 1
            rejected = False
            h = min(max(h_new, h_resume), h_max)  # a cut step does not hold back the next
            h_resume = 0.0
        else:
            h = h / min(5.0, fac11 / 0.9)
            h_resume = 0.0
            n_rej += 1
            rejected = True
    return OK, t, x, n_acc, n_rej


@_jit
def integrate_dp5(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound):
    """:func:`integrate_dp5_into` with a new output array; same returns with Y first."""
    Y = np.empty((t_out.shape[0], NX))
    status, t, x, n_acc, n_rej = integrate_dp5_into(x0, t_out, P, breaks, coefs, rtol, atol,
                                                    h_max, max_steps, state_bound, Y)
    return Y, status, t, x, n_acc, n_rej


@_jit
def integrate(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound):
    """:func:`integrate_into` with a new output array; same returns with Y first."""
    Y = np.empty((t_out.shape[0], NX))
    status, t, x, n_acc, n_rej = integrate_into(x0, t_out, P, breaks, coefs, rtol, atol, h_max,
                                                max_steps, state_bound, Y)
    return Y, status, t, x, n_acc, n_rej


#: A call spanning at most this long starts with one step over the whole span: the L-stable
#: step is not bound by the electrical mode, and the error control shortens it if it must.
#: Longer runs start at 1e-5 s.  (A sampled controller's intervals up to 30 L/R go to the
#: explicit step of sim/held.py instead.)
SHORT_SPAN_S = 1e-3


@_jit_inline
def first_step(span, h_max):
    """The first step of :func:`integrate_into`."""
    if span <= SHORT_SPAN_S:
        return min(span, h_max)
    return min(1e-5, h_max)


#: Rows of the RODAS4 loop's work array (:func:`rodas_start`): the stages, the states x, xn,
#: xs, the slopes f0, fn, fs, ft, J, the LU of W, and a last row of the loop's scalars
#: (``CARRY_*``).  The array is the whole state of a run between calls of
#: :func:`rodas_steps`: a run integrated in chunks resumes where it stopped, step for step.
_S = rodas.STAGES
ROW_X, ROW_F0 = _S, _S + 3
ROW_CARRY = _S + 7 + 2 * NX
WORK_ROWS = ROW_CARRY + 1
CARRY_T, CARRY_H, CARRY_H_RESUME, CARRY_ACC, CARRY_REJ, CARRY_REJECTED = range(6)
CARRY_SIDES = 6  # .. 8: the three clamp sides at t
#: the last step taken, (t, h), when the output times ran out at it: its start state and
#: slope wait in the stage rows K[0], K[1] for the next chunk's output times inside it
CARRY_T_LAST, CARRY_H_LAST = 9, 10


@_jit_inline
def _dense_rows(t_out, j_out, t, h, x, f0, xn, fn, nx, Y):
    """The output times inside the step (t, t + h] into their rows of Y from the cubic Hermite
    interpolant (states x, xn and slopes f0, fn at its ends); the next row to write."""
    n_out = t_out.shape[0]
    while j_out < n_out and t_out[j_out] <= t + h * (1.0 + 1e-13):
        hermite(x, f0, xn, fn, h, (t_out[j_out] - t) / h, nx, Y[j_out])
        Y[j_out, nx:] = 0.0  # z is not integrated without integral action
        j_out += 1
    return j_out


@_jit
def rodas_start(x0, t0, span, P, breaks, coefs, h_max, work):
    """Set ``work`` (WORK_ROWS, NX) to the RODAS4 loop's state at t0: x0, the slope there,
    the clamp sides, the first step for a run spanning ``span`` s, no steps taken."""
    nx = _integrated_states(P)
    work[:, :] = 0.0
    work[ROW_X, :nx] = x0[:nx]
    s0, s1, s2 = rhs_sides(t0, work[ROW_X], P, breaks, coefs, work[ROW_F0])
    carry = work[ROW_CARRY]
    carry[CARRY_T] = t0
    carry[CARRY_H] = first_step(span, h_max)
    carry[CARRY_SIDES], carry[CARRY_SIDES + 1], carry[CARRY_SIDES + 2] = s0, s1, s2


@_jit
def rodas_steps(work, t_out, j_out, t_end, P, breaks, coefs, rtol, atol, h_max, max_steps,
                state_bound, Y):
    """Advance the RODAS4 loop of ``work`` (:func:`rodas_start`) through the output times
    t_out[j_out:], their states into Y[j_out:] (Y[:j_out] left as they are; rows after a
    failure NaN); ``t_end``: the run's last output time, where its last step ends (a chunk's
    t_out may stop before it).  Returns as :func:`integrate_into`, the counts the run's."""
    status, t, n_acc, n_rej = rodas_loop(work, t_out, j_out, t_end, P, breaks, coefs, rtol,
                                         atol, h_max, max_steps, state_bound, Y,
                                         np.empty(NX, np.int64))
    return status, t, work[rodas.STAGES].copy(), n_acc, n_rej


@_jit_borrowing
def rodas_loop(work, t_out, j_out, t_end, P, breaks, coefs, rtol, atol, h_max, max_steps,
               state_bound, Y, piv):
    """:func:`rodas_steps`' loop, piv its pivots' scratch: no reference counting and no
    allocation (as sim/servo.py's loop).  Returns (status, t, n_accepted, n_rejected)."""
    n_out = t_out.shape[0]
    for r in range(j_out, n_out):
        for m in range(NX):
            Y[r, m] = np.nan
    nx = _integrated_states(P)
    S = rodas.STAGES
    K = work[:S]
    x, xn, xs, f0, fn, fs, ft = (work[S], work[S + 1], work[S + 2], work[S + 3], work[S + 4],
                                 work[S + 5], work[S + 6])
    J = work[S + 7:S + 7 + NX]
    G = work[S + 7 + NX:ROW_CARRY]
    slopes = work[S + 3:S + 5]  # f0, fn: the Hermite interpolant's slopes
    xe = work[S + 5:S + 6]  # a state inside the step (clamp corners)
    piv_w = ft  # unused scratch of the DP5 dense output
    carry = work[ROW_CARRY]
    t, h, h_resume = carry[CARRY_T], carry[CARRY_H], carry[CARRY_H_RESUME]
    n_acc, n_rej = int(carry[CARRY_ACC]), int(carry[CARRY_REJ])
    rejected = carry[CARRY_REJECTED] != 0.0
    sides = (int(carry[CARRY_SIDES]), int(carry[CARRY_SIDES + 1]),
             int(carry[CARRY_SIDES + 2]))
    for m in range(NX):
        xn[m] = x[m]
    h_last = carry[CARRY_H_LAST]
    if h_last > 0.0:  # resumed: the rows inside the last step first, as the run had them
        j_out = _dense_rows(t_out, j_out, carry[CARRY_T_LAST], h_last, K[0], K[1], x, f0, nx,
                            Y)
        j_out = _fill_to_end(Y, j_out, t, t_end, x, nx)
    fresh_jac = False  # J and ft belong to (t, x)
    status = OK
    while j_out < n_out:
        if n_acc + n_rej >= max_steps:
            status = TOO_MANY_STEPS
            break
        if h < 1e-14 * max(1.0, abs(t)):
            status = STEP_TOO_SMALL
            break
        t_stop = min(t_end, _next_break(t, breaks))
        if t + h >= t_stop:
            h = t_stop - t
        if not fresh_jac:
            jacobian(t, x, f0, P, breaks, coefs, nx, J, ft)
            fresh_jac = True
        if not rodas.w_factor(J, G, piv, h, nx):
            h *= 0.5
            n_rej += 1
            continue
        for s in range(rodas.STAGES):
            _stage(t, h, x, f0, K, s, ft, G, piv, nx, P, breaks, coefs, xs, fs)
        for m in range(nx):
            xn[m] = xs[m] + K[rodas.STAGES - 1, m]  # stiffly accurate: the last stage's state
        err, finite = _error_norm(x, xn, K[rodas.STAGES - 1], nx, atol, rtol, state_bound)
        if not finite:  # maybe only a too-large step: retry smaller before declaring divergence
            if h <= 1e-10:
                status = DIVERGED
                break
            h *= 0.25
            n_rej += 1
            rejected = True
            continue
        fac = 0.9 * err ** (-1.0 / rodas.ORDER) if err > 0.0 else 6.0
        if err <= 1.0:
            t_new = t_stop if t + h >= t_stop else t + h  # land exactly on a break
            sides_new = rhs_sides(t_new, xn, P, breaks, coefs, fn)
            th = clamp_event(t, h, x, xn, slopes, nx, P, breaks, coefs, sides, sides_new,
                             piv_w, xe, True)
            if th > 0.0:  # redo the step, to end just past the clamp's corner
                h_resume, h = h, th * h
                n_rej += 1
                continue
            h_new = h * max(0.2, min(6.0, fac))
            if rejected:
                h_new = min(h_new, h)
            j_out = _dense_rows(t_out, j_out, t, h, x, f0, xn, fn, nx, Y)
            t_step, t = t, t_new
            j_out = _fill_to_end(Y, j_out, t, t_end, xn, nx)
            if j_out == n_out:  # out of output times: the step kept for a next chunk's
                for m in range(NX):
                    K[0, m], K[1, m] = x[m], f0[m]
                carry[CARRY_T_LAST], carry[CARRY_H_LAST] = t_step, h
            for m in range(NX):
                x[m], f0[m] = xn[m], fn[m]
            sides, fresh_jac, rejected = sides_new, False, False
            n_acc += 1
            # a step cut short at a corner does not hold back the next
            h, h_resume = min(max(h_new, h_resume), h_max), 0.0
        else:
            h *= max(0.2, min(1.0, fac)) if not rejected else 0.2
            h_resume, rejected = 0.0, True
            n_rej += 1
    carry[CARRY_T], carry[CARRY_H], carry[CARRY_H_RESUME] = t, h, h_resume
    carry[CARRY_ACC], carry[CARRY_REJ] = n_acc, n_rej
    carry[CARRY_REJECTED] = 1.0 if rejected else 0.0
    carry[CARRY_SIDES], carry[CARRY_SIDES + 1], carry[CARRY_SIDES + 2] = sides
    return status, t, n_acc, n_rej




@_jit
def integrate_into(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound, Y):
    """Integrate the closed loop from t_out[0] with the L-stable Rosenbrock method RODAS4
    (sim/rodas.py, the analytic :func:`jacobian`), adaptive steps.

    Writes the state at the output times into Y (len(t_out), NX), from the cubic Hermite dense
    output (rows after a failure are NaN), and returns (status, t_stop, x_stop, n_accepted,
    n_rejected: steps redone, too inaccurate or cut short at a switch).  ``atol`` is per state
    component (NX,).  No step straddles a switch of the right-hand side: a drive entering or
    leaving its clamp (located on the dense output), a reference break; the step follows the
    accuracy only, the electrical mode does not bound it.  With a drilling thrust (P[P_SURF]
    finite) this is :func:`integrate_dp5_into`.  One call of :func:`rodas_steps` over all the
    output times (a run in chunks calls it once a chunk).
    """
    if P[P_SURF] < math.inf:  # a drilling thrust: the explicit steps are cheaper there
        return integrate_dp5_into(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps,
                                  state_bound, Y)
    n_out = t_out.shape[0]
    if n_out == 0:  # nothing to compute (and no row 0 to write)
        return OK, 0.0, x0.copy(), 0, 0
    work = np.empty((WORK_ROWS, NX))  # one allocation: a short call is cheap
    t_end = t_out[n_out - 1]
    rodas_start(x0, t_out[0], t_end - t_out[0], P, breaks, coefs, h_max, work)
    Y[0, :] = work[ROW_X]
    return rodas_steps(work, t_out, 1, t_end, P, breaks, coefs, rtol, atol, h_max, max_steps,
                       state_bound, Y)


@_jit_parallel
def integrate_batch(X0, t_out, Ps, breaks, coefs, rtol, atol, h_max, max_steps, state_bound):
    """integrate() for B variants (rows of X0 (B, NX) and Ps (B, NP)), in parallel.

    Each variant runs the very same scalar code as a single run; returns Y (B, N, NX),
    status (B,), t_stop (B,), n_accepted (B,), n_rejected (B,), V (B, N, 3), Q (B, N, 3).
    """
    nb = X0.shape[0]
    n = t_out.shape[0]
    Y = np.empty((nb, n, NX))
    V = np.empty((nb, n, 3))
    Q = np.empty((nb, n, 3))
    status = np.empty(nb, np.int64)
    t_stop = np.empty(nb)
    n_acc = np.empty(nb, np.int64)
    n_rej = np.empty(nb, np.int64)
    for b in prange(nb):
        st, ts, xs, na, nr = integrate_into(X0[b], t_out, Ps[b], breaks, coefs, rtol, atol,
                                            h_max, max_steps, state_bound, Y[b])
        outputs_into(t_out, Y[b], Ps[b], breaks, coefs, V[b], Q[b])
        status[b] = st
        t_stop[b] = ts
        n_acc[b] = na
        n_rej[b] = nr
    return Y, status, t_stop, n_acc, n_rej, V, Q

