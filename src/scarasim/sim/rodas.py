"""The numerics of the stiff integrator, apart from the model: the RODAS4 tableau, a small dense
LU factorization with partial pivoting, and the cubic Hermite dense output.

RODAS4 (Hairer & Wanner, Solving ODEs II, sec. IV.7) is a 6-stage linearly implicit Rosenbrock
method of order 4 with an embedded order-3 solution; it is L-stable and stiffly accurate, so the
armature's fast electrical mode (L/R = 0.37 ms) limits neither the step nor the accuracy of a
long hold.  Written in the form without matrix-vector products by J (as in KPP's Rosenbrock
code): with W = I / (h gamma) - J,

    W K_s = f(t + alpha_s h, x + sum_l A[s, l] K_l) + sum_l C[s, l] / h K_l + h gamma_s f_t
    x_new = x + sum_s M[s] K_s,    error estimate = K_5 (the last stage).
"""

from __future__ import annotations

import numpy as np

from ..common.jit import jit_inline as _jit_inline

GAMMA = 0.25
ALPHA = np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0])
GAMMAS = np.array([0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0])
_A21, _A31, _A32 = 1.544, 0.9466785280815826, 0.2557011698983284
_A41, _A42, _A43 = 3.314825187068521, 2.896124015972201, 0.9986419139977817
_M = (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 1.0, 1.0)
A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [_A21, 0.0, 0.0, 0.0, 0.0],
    [_A31, _A32, 0.0, 0.0, 0.0],
    [_A41, _A42, _A43, 0.0, 0.0],
    [_M[0], _M[1], _M[2], _M[3], 0.0],
    [_M[0], _M[1], _M[2], _M[3], 1.0],
])
C = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0],
    [-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0],
    [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.7089089320616, 0.0],
    [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
     -6.058818238834054],
])
M = np.array(_M)
STAGES = 6
ORDER = 4.0  # the step-size exponent: 1 / (embedded order + 1)


@_jit_inline
def lu_factor(G, n, piv):
    """In-place LU factorization of G[:n, :n] with partial pivoting (row swaps in piv);
    False when a pivot is zero (W is singular: retry with another step)."""
    for k in range(n):
        p = k
        big = abs(G[k, k])
        for r in range(k + 1, n):
            if abs(G[r, k]) > big:
                big = abs(G[r, k])
                p = r
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for c in range(n):
                G[k, c], G[p, c] = G[p, c], G[k, c]
        inv = 1.0 / G[k, k]
        for r in range(k + 1, n):
            G[r, k] *= inv
            g = G[r, k]
            if g != 0.0:
                for c in range(k + 1, n):
                    G[r, c] -= g * G[k, c]
    return True


@_jit_inline
def w_factor(J, G, piv, h, n):
    """W = I / (h gamma) - J of J[:n, :n] into G, LU-factored in place (:func:`lu_factor`);
    False when W is singular."""
    for a in range(n):
        for b in range(n):
            G[a, b] = -J[a, b]
        G[a, a] += 1.0 / (h * GAMMA)
    return lu_factor(G, n, piv)


@_jit_inline
def lu_solve(G, n, piv, b):
    """Solve (LU) y = b in place, with G and piv from :func:`lu_factor`."""
    for k in range(n):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for r in range(1, n):
        acc = b[r]
        for c in range(r):
            acc -= G[r, c] * b[c]
        b[r] = acc
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, n):
            acc -= G[r, c] * b[c]
        b[r] = acc / G[r, r]


@_jit_inline
def hermite(x0, f0, x1, f1, h, th, n, out):
    """The cubic Hermite interpolant of a step (states x0, x1 and slopes f0, f1 at its ends) at
    t + th h into out[:n]."""
    th2 = th * th
    h00 = 1.0 - th2 * (3.0 - 2.0 * th)
    h01 = th2 * (3.0 - 2.0 * th)
    h10 = h * th * (1.0 - th) * (1.0 - th)
    h11 = h * th2 * (th - 1.0)
    for m in range(n):
        out[m] = h00 * x0[m] + h01 * x1[m] + h10 * f0[m] + h11 * f1[m]
