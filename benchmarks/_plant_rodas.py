"""A contender of bench_plant.py, not the package's integrator: the L-stable Rosenbrock method
RODAS4 of sim/rodas.py (its tableau, LU and Hermite dense output, imported) on the plant
kernel's right-hand side, with a finite-difference Jacobian, the switches located exactly (the
plant kernel's locator on the Hermite cubic).  Same arguments and returns as
plant_kernel.integrate, so the benchmark runs both on one case.

It is here to show (docs/model.md §12.7) why the plant keeps the explicit DP5: at the plant's
tolerances RODAS4 needs about as many steps (the move's step is bounded by accuracy, not by
stiffness), and each costs the 17 right-hand sides of the Jacobian besides its 6 stages.
Only the states in use (atol < inf) are integrated; the others keep their initial values.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from scarasim.sim import rodas
from scarasim.sim.kernel import _next_break
from scarasim.sim.plant_kernel import (DIVERGED, EVENT_EDGE, EVENT_MIN_STEP, NQ, NSW, NV, NX,
                                       OK, _stop_status, first_switch, rhs)

#: compiled without numba's disk cache: no cache files beside the benchmarks (the sdist ships
#: this folder)
jit = njit(nogil=True)

#: relative perturbation of a state in the finite-difference Jacobian (about sqrt(eps))
FD_STEP = 1.5e-8


@jit
def used_rhs(t, x, P, breaks, coefs, dx, M, v, sw, used):
    """rhs() with the rates of the states not integrated set to 0 (they stay as they are)."""
    rhs(t, x, P, breaks, coefs, dx, M, v, sw)
    for m in range(NX):
        if not used[m]:
            dx[m] = 0.0


@jit
def fd_jacobian(t, x, f0, t_stop, P, breaks, coefs, idx, n, J, ft, xp, fp, M, v, sw):
    """J[:n, :n] = df/dx over the states idx, ft = df/dt, by forward differences (backward
    in t where t + dt would pass the next reference break t_stop)."""
    for c in range(n):
        m = idx[c]
        d = FD_STEP * max(abs(x[m]), 1.0)
        xp[:] = x
        xp[m] = x[m] + d
        rhs(t, xp, P, breaks, coefs, fp, M, v, sw)
        for r in range(n):
            J[r, c] = (fp[idx[r]] - f0[idx[r]]) / d
    dt = FD_STEP * max(abs(t), 1e-3)
    if t + dt > t_stop:
        dt = -dt
    rhs(t + dt, x, P, breaks, coefs, fp, M, v, sw)
    for r in range(n):
        ft[r] = (fp[idx[r]] - f0[idx[r]]) / dt


@jit
def stages(t, h, x, f0, ft, G, piv, idx, n, K, xs, fs, P, breaks, coefs, M, v, sw):
    """The six stages of RODAS4 into K[:, :n] (W K_s = f(stage) + sum C K / h + h gamma_s ft,
    W = I / (h gamma) - J factored in G); xs ends as the last stage's state."""
    for s in range(rodas.STAGES):
        if s == 0:
            for r in range(n):
                fs[idx[r]] = f0[idx[r]]
        else:
            xs[:] = x
            for r in range(n):
                acc = 0.0
                for l in range(s):
                    acc += rodas.A[s, l] * K[l, r]
                xs[idx[r]] += acc
            rhs(t + rodas.ALPHA[s] * h, xs, P, breaks, coefs, fs, M, v, sw)
        hg = h * rodas.GAMMAS[s]
        for r in range(n):
            acc = fs[idx[r]] + hg * ft[r]
            for l in range(s):
                acc += rodas.C[s, l] / h * K[l, r]
            K[s, r] = acc
        rodas.lu_solve(G, n, piv, K[s])


@jit
def error_norm(x, xn, e, idx, n, atol, rtol, state_bound):
    """(RMS of e over the used states in units of their tolerances, whether xn is finite and
    within the bound)."""
    err = 0.0
    finite = True
    for r in range(n):
        m = idx[r]
        err += (e[r] / (atol[m] + rtol * max(abs(x[m]), abs(xn[m])))) ** 2
        finite = finite and math.isfinite(xn[m]) and abs(xn[m]) <= state_bound
    return math.sqrt(err / max(n, 1)), finite


@jit
def integrate(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound):
    """Adaptive RODAS4 over the plant's state from t_out[0]; the arguments and returns of
    plant_kernel.integrate: (Y (len(t_out), NX) off the cubic Hermite dense output, NaN after
    a failure, status, t_stop, x_stop, n_accepted, n_rejected).

    No step straddles a switch (voltage clamp, current limit, backlash edge: located on the
    dense output, the step redone to end just past it) or a reference break.  The Jacobian is
    evaluated once per accepted step (a rejected step reuses it)."""
    n_out = t_out.shape[0]
    Y = np.full((n_out, NX), np.nan)
    used = np.isfinite(atol)
    idx = np.flatnonzero(used)
    n = idx.shape[0]
    K = np.zeros((rodas.STAGES, n))
    J, G = np.zeros((n, n)), np.zeros((n, n))
    ft = np.zeros(n)
    piv = np.zeros(n, np.int64)
    slopes = np.zeros((2, NX))  # f at the step's start and end: the Hermite slopes
    vecs = np.zeros((7, NX))
    x, xn, xs, fs, xp, fp, dxe = vecs[0], vecs[1], vecs[2], vecs[3], vecs[4], vecs[5], vecs[6]
    x[:] = x0
    M, v = np.zeros((NQ, NQ)), np.zeros(NV)
    sw0, sw1, sw = np.ones(NSW), np.ones(NSW), np.ones(NSW)
    xe, w = np.zeros((1, NX)), np.zeros(7)
    t, t_end = t_out[0], t_out[n_out - 1]
    Y[0] = x
    j_out = 1
    used_rhs(t, x, P, breaks, coefs, slopes[0], M, v, sw0, used)
    h, h_resume = min(1e-5, h_max), 0.0  # h_resume: the size after a step cut at a switch
    n_acc, n_rej, rejected, fresh_jac = 0, 0, False, False
    while j_out < n_out:
        stop = _stop_status(n_acc + n_rej, max_steps, h, t)
        if stop != OK:
            return Y, stop, t, x, n_acc, n_rej
        t_stop = min(t_end, _next_break(t, breaks))
        h = min(h, t_stop - t)
        if not fresh_jac:
            fd_jacobian(t, x, slopes[0], t_stop, P, breaks, coefs, idx, n, J, ft, xp, fp, M, v,
                        sw)
            fresh_jac = True
        if not rodas.w_factor(J, G, piv, h, n):  # W singular: retry with another step
            h, n_rej = 0.5 * h, n_rej + 1
            continue
        stages(t, h, x, slopes[0], ft, G, piv, idx, n, K, xs, fs, P, breaks, coefs, M, v, sw)
        xn[:] = x
        for r in range(n):
            xn[idx[r]] = xs[idx[r]] + K[rodas.STAGES - 1, r]  # stiffly accurate
        err, finite = error_norm(x, xn, K[rodas.STAGES - 1], idx, n, atol, rtol, state_bound)
        if not finite:  # maybe only a too-large step: retry smaller before declaring divergence
            if h <= 1e-10:
                return Y, DIVERGED, t, x, n_acc, n_rej
            h, n_rej, rejected = 0.25 * h, n_rej + 1, True
            continue
        fac = 0.9 * err ** (-1.0 / rodas.ORDER) if err > 0.0 else 6.0
        if err > 1.0:
            h *= max(0.2, min(1.0, fac)) if not rejected else 0.2
            h_resume, rejected = 0.0, True
            n_rej += 1
            continue
        t_new = t_stop if t + h >= t_stop else t + h  # land exactly on a break
        used_rhs(t_new, xn, P, breaks, coefs, slopes[1], M, v, sw1, used)
        th = first_switch(t, h, x, xn, slopes, True, P, breaks, coefs, sw0, sw1, xe, w, v, sw,
                          dxe)
        if EVENT_EDGE < th < 1.0 - EVENT_EDGE and th * h > EVENT_MIN_STEP:
            h_resume, h, n_rej = h, th * h, n_rej + 1  # redo it, to end just past the switch
            continue
        h_new = min(h * max(0.2, min(6.0, fac)), h if rejected else math.inf)
        while j_out < n_out and t_out[j_out] <= t + h * (1.0 + 1e-13):
            rodas.hermite(x, slopes[0], xn, slopes[1], h, (t_out[j_out] - t) / h, NX, Y[j_out])
            j_out += 1
        t = t_new
        if j_out < n_out and t_end - t <= 1e-12 * max(1.0, abs(t_end)):
            for r in range(j_out, n_out):  # rounding left t a hair short of t_end
                Y[r] = xn
            j_out = n_out
        x[:] = xn
        slopes[0] = slopes[1]
        sw0[:] = sw1
        n_acc += 1
        rejected, fresh_jac = False, False
        h, h_resume = min(max(h_new, h_resume), h_max), 0.0  # a cut step does not hold back
    return Y, OK, t, x, n_acc, n_rej
