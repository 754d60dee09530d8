"""The scalar blocks of the plant's right-hand side (sim/plant_kernel.py, docs/model.md §12):
friction, the gear spring with backlash, the amplifier, and the small SPD solve.

They take scalars, not arrays: numba keeps an atomic reference count on every array handed to
an inlined block that branches (measured: it was most of rhs()'s cost).
"""

from __future__ import annotations

import math

from ..common.jit import jit_inline

#: beyond these arguments exp(-a) is exactly 0.0 and tanh(x) exactly +-1.0 in double precision
#: (the libm's results): friction() skips those calls there, the same bits
EXP_IS_ZERO, TANH_IS_ONE = 750.0, 22.0


@jit_inline
def friction(fc, fs, v_st, v_reg, w):
    """Coulomb + Stribeck friction at the motor shaft (N m), its sign regularized by
    tanh(w / friction_velocity)."""
    if fs == 0.0 and fc == 0.0:
        return 0.0
    level = fc
    a = (w / v_st) ** 2
    if fs != fc and a < EXP_IS_ZERO:  # else fc + (fs - fc) * 0.0, which is fc
        level = fc + (fs - fc) * math.exp(-a)
    s = w / v_reg
    if s >= TANH_IS_ONE:
        return level
    if s <= -TANH_IS_ONE:
        return -level
    return level * math.tanh(s)


@jit_inline
def spring_force(d, dd, gap, stiffness, damping):
    """Force of a flexible drive's gear on its link (N m or N): stiffness and damping on the
    twist d = p - q, with the backlash as a dead zone of half-width gap."""
    # a damped impact may bounce on the gap's edge: EVENT_MIN_STEP keeps that chatter from
    # stalling the integrator
    if d > gap:
        return stiffness * (d - gap) + damping * dd
    if d < -gap:
        return stiffness * (d + gap) + damping * dd
    return 0.0


@jit_inline
def amplifier(u, w, vs, has_limit, ke, r, i_lim):
    """Applied voltage: the demand u clamped at +-Vs, then (with a current limit) capped at
    the voltage R I_lim + Ke w whose current is the limit.  Returns (V, limited) and the
    four switching functions (clamp high, low; limit high, low: 1 without a limit)."""
    vc = min(max(u, -vs), vs)
    if has_limit == 0.0:
        return vc, 0.0, u - vs, u + vs, 1.0, 1.0
    emf = ke * w
    hi = r * i_lim + emf
    lo = -r * i_lim + emf
    v = min(max(vc, lo), hi)
    v = min(max(v, -vs), vs)
    return v, (1.0 if v != vc else 0.0), u - vs, u + vs, vc - hi, vc - lo


@jit_inline
def cholesky_solve(M, b, n):
    """Solve M a = b in place (a into b) for symmetric positive definite M (n, n)."""
    for c in range(n):
        s = M[c, c]
        for m in range(c):
            s -= M[c, m] * M[c, m]
        d = math.sqrt(s)
        M[c, c] = d
        for r in range(c + 1, n):
            s = M[r, c]
            for m in range(c):
                s -= M[r, m] * M[c, m]
            M[r, c] = s / d
    for r in range(n):
        s = b[r]
        for m in range(r):
            s -= M[r, m] * b[m]
        b[r] = s / M[r, r]
    for r in range(n - 1, -1, -1):
        s = b[r]
        for m in range(r + 1, n):
            s -= M[m, r] * b[m]
        b[r] = s / M[r, r]
