"""The closed loop of a real plant (docs/model.md "Real plants") as one flat right-hand side,
and its adaptive Dormand-Prince 5(4) loop with event location at the non-smooth switches.

A robot with any plant option (model/plant.py) runs here; one without runs sim/kernel.py.
The tableau and the dense output are kernel.py's (imported, not copied).

State layout ``x`` (NX = 24)::

    x[0:4]   q   = theta1, theta2, d3, theta4       (rad, rad, m, rad)
    x[4:8]   q'                                     (rad/s, rad/s, m/s, rad/s)
    x[8:12]  p   motor-side angle of a flexible drive, referred to its joint (p = q rigid)
    x[12:16] p'
    x[16:20] i   armature currents                  (A)
    x[20:24] z   integrals of the controller errors

Unused entries (p of a rigid drive, drive 4's states without [drives.4]) stay 0.  Without
[drives.4] theta4 follows the reference exactly (its value, speed and acceleration are read
from it; the bodies feel the prescribed motion).  Parameter layout: the ``P_*`` offsets.
"""

from __future__ import annotations

import math

import numpy as np

from ..common.jit import jit, jit_borrowing, jit_inline
from ..model import rigid4
from .kernel import (_A, _B, _C, _E, AW_BACKCALC, AW_CLAMPING, AW_NONE, DIVERGED, EVENT_EDGE,
                     OK, STEP_TOO_SMALL, TOO_MANY_STEPS, dense_state, ref_acc, ref_joint,
                     ref_piece, windup_rate)
from .plant_blocks import amplifier, cholesky_solve, friction, spring_force
from .loop import thrust_at as _thrust_at
from .rodas import hermite

#: a switch closer than this to the step's start is stepped over (the error control still
#: judges the step): switches that chatter (an impact in the backlash) cannot stall the loop
EVENT_MIN_STEP = 1e-9  # s
NX, NQ, NSW = 24, 8, 24  # states, generalized coordinates (q, p), switching functions
X_Q, X_QD, X_P, X_PD, X_I, X_Z = 0, 4, 8, 12, 16, 20
# P: body coefficients (rigid4.C), rotor inertia (8 x 8), transmission G (4 x 4), globals
P_C = 0
P_MR = rigid4.NC
P_G = P_MR + 64
P_DRIVEN4, P_COMP, P_SURF, P_F0, P_FC, P_FFT, P_NACT = range(P_G + 16, P_G + 23)
P_ACT = P_NACT + 1  # the coordinates solved for: q1..q4, then p_j of the flexible drives
P_POS = P_ACT + NQ  # p_j's row in that compressed system (flexible drives)
P_MRA = P_POS + 4  # the rotors' inertia over the active coordinates (NQ x NQ)
P_DRIVE, P_STRIDE = P_MRA + NQ * NQ, 30
(D_ON, D_FLEX, D_ETAKT, D_B, D_R, D_INVL, D_KE, D_VS, D_KP, D_KD, D_KI, D_AW, D_KB, D_VFF,
 D_RFF, D_FEXT, D_K, D_KD_G, D_GAP, D_FC, D_FS, D_VST, D_VREG, D_ILIM, D_HASLIM, D_HASGAP,
 D_RATED_I, D_RATED_W, D_STIFF, D_CPL) = range(30)
NP = P_DRIVE + 4 * P_STRIDE


def pack(robot, *, rotor_coupling: bool = True, kp=None, kd=None, ki=None,
         external_force=None, thrust=None, gravity_feedforward=None,
         force_feedforward=None) -> np.ndarray:
    """The parameter vector P of a plant robot (as kernel.pack; gains for joints 1..3)."""
    robot.require_controller()
    opts = robot.plant
    P = np.zeros(NP)
    P[P_C:P_C + rigid4.NC] = rigid4.body_coefficients(robot)
    P[P_MR:P_MR + 64] = rigid4.rotor_mass(robot, rotor_coupling=rotor_coupling).ravel()
    G = rigid4.transmission(robot)
    P[P_G:P_G + 16] = G.ravel()
    P[P_DRIVEN4] = 1.0 if opts.drive4 is not None else 0.0
    P[P_COMP] = 1.0 if opts.spline is None or opts.spline.compensate else 0.0
    active = [0, 1, 2, 3] + [4 + j for j, f in enumerate(rigid4.flexible(robot)) if f]
    P[P_NACT] = len(active)
    P[P_ACT:P_ACT + len(active)] = active
    for row, m in enumerate(active[4:], 4):
        P[P_POS + m - 4] = row
    MR = P[P_MR:P_MR + 64].reshape(NQ, NQ)
    for r, m in enumerate(active):
        P[P_MRA + NQ * r:P_MRA + NQ * r + len(active)] = MR[m, active]
    P[P_SURF], P[P_F0], P[P_FC] = (np.inf, 0.0, 0.0) if thrust is None else thrust
    ctl = robot.controller
    g4 = opts.gains4
    gains = {"kp": (ctl.kp if kp is None else tuple(kp)) + ((g4.kp,) if g4 else (0.0,)),
             "kd": (ctl.kd if kd is None else tuple(kd)) + ((g4.kd,) if g4 else (0.0,)),
             "ki": (ctl.ki if ki is None else tuple(ki)) + ((g4.ki,) if g4 else (0.0,))}
    fff = ctl.force_feedforward if force_feedforward is None else force_feedforward
    gff = ctl.gravity_feedforward if gravity_feedforward is None else gravity_feedforward
    P[P_FFT] = 1.0 if fff else 0.0
    f = tuple(external_force if external_force is not None else (0.0,) * 3) + (0.0,)
    hold = _holding_torques(P, G, gff, f if fff else (0.0,) * 4)
    aw = {"none": AW_NONE, "clamping": AW_CLAMPING, "back-calculation": AW_BACKCALC}
    for j, d in enumerate(rigid4.all_drives(robot)):
        if d is not None:
            _pack_drive(P, P_DRIVE + j * P_STRIDE, d, opts.extras[j], G[j, j], hold[j],
                        gains["kp"][j], gains["kd"][j], gains["ki"][j], aw[ctl.anti_windup],
                        ctl.kb[min(j, 2)], f[j])
    _mark_coupled(P, G)
    return P


def _holding_torques(P, G, gff: bool, f) -> np.ndarray:
    """Motor torques that hold the load at rest: G^T tau_m = (0, 0, -m g, 0) - f."""
    Q = -np.asarray(f, dtype=float)
    if gff:
        Q[2] -= P[P_C + rigid4.MG]
    used = np.flatnonzero(np.diag(G) > 0)
    tau = np.zeros(4)
    tau[used] = np.linalg.solve(G[np.ix_(used, used)].T, Q[used])
    return tau


def _pack_drive(P, o, d, e, k, hold, kp, kd, ki, aw, kb, fext) -> None:
    eta_kt = d.efficiency * d.KT
    P[o + D_ON] = 1.0
    P[o + D_FLEX] = 1.0 if e.flexible else 0.0
    P[o + D_ETAKT], P[o + D_B], P[o + D_R], P[o + D_INVL] = eta_kt, d.B, d.R, 1.0 / d.L
    P[o + D_KE], P[o + D_VS], P[o + D_K] = d.Ke, d.Vs, k
    P[o + D_KP], P[o + D_KD], P[o + D_KI], P[o + D_AW], P[o + D_KB] = kp, kd, ki, aw, kb
    P[o + D_VFF] = d.R * hold / eta_kt  # the voltage R i whose current holds the load
    P[o + D_RFF] = d.R / (k * eta_kt)  # volts per newton of thrust (drive 3)
    P[o + D_FEXT] = fext
    P[o + D_KD_G] = e.damping
    P[o + D_GAP] = 0.5 * e.backlash
    P[o + D_HASGAP] = 1.0 if e.backlash > 0 else 0.0
    P[o + D_FC], P[o + D_FS] = e.coulomb, e.breakaway
    P[o + D_VST], P[o + D_VREG] = e.stribeck_velocity, e.friction_velocity
    P[o + D_HASLIM] = 1.0 if e.current_limit is not None else 0.0
    P[o + D_ILIM] = e.current_limit if e.current_limit is not None else np.inf
    P[o + D_RATED_I] = e.rated_current if e.rated_current is not None else np.inf
    P[o + D_RATED_W] = e.rated_speed if e.rated_speed is not None else np.inf
    P[o + D_STIFF] = e.stiffness if e.flexible else 0.0


def _mark_coupled(P, G) -> None:
    """D_CPL = 1 for a drive whose motor turns with another joint too (the spline's screw)."""
    for j in range(4):
        off = np.count_nonzero(G[j]) > 1
        P[P_DRIVE + j * P_STRIDE + D_CPL] = 1.0 if off else 0.0


@jit_inline
def ref_joint3(coefs, k, tau, hold, j):
    """Reference position, velocity and acceleration of joint j (Horner; 0, 0 when holding)."""
    p, dp = ref_joint(coefs, k, tau, hold, j)
    return p, dp, ref_acc(coefs, k, tau, hold, j)


# scratch vector v of rhs(): its slices
V_F, V_R, V_RD, V_Q, V_QD, V_V, V_LIM, V_W, V_TAU, NV = 0, 8, 12, 16, 20, 24, 28, 32, 36, 40


@jit_inline
def windup(P, o, e, u, v):
    """:func:`windup_rate` with drive o's parameters."""
    return windup_rate(e, u, v, P[o + D_KI], P[o + D_AW], P[o + D_KB])


@jit_inline
def reference_into(t, P, breaks, coefs, x, v):
    """References r, r' of the four joints into v; q, q' too (theta4's from the reference
    when it is not driven).  Returns theta4's reference acceleration (0 when it is driven:
    then no one reads it)."""
    kp, tau, hold = ref_piece(t, breaks)
    for j in range(4):
        v[V_R + j], v[V_RD + j] = ref_joint(coefs, kp, tau, hold, j)
        v[V_Q + j] = x[X_Q + j]
        v[V_QD + j] = x[X_QD + j]
    if P[P_DRIVEN4] != 0.0:
        return 0.0
    v[V_Q + 3] = v[V_R + 3]
    v[V_QD + 3] = v[V_RD + 3]
    return ref_acc(coefs, kp, tau, hold, 3)


@jit_inline
def prescribe_theta4(M, v, a4, P):
    """theta4 without a drive: its acceleration is the reference's; the other rows carry its
    inertial reaction on the right-hand side."""
    for r in range(int(P[P_NACT])):
        if r != 3:
            v[V_F + r] -= M[r, 3] * a4
            M[r, 3] = 0.0
            M[3, r] = 0.0
    M[3, 3] = 1.0
    v[V_F + 3] = a4


@jit_borrowing
def rhs(t, x, P, breaks, coefs, dx, M, v, sw):
    """dx/dt of the plant's closed loop at (t, x) into dx (NX,); scratch M (8, 8), v (NV,),
    switching functions into sw (NSW,).  Allocates nothing."""
    a4 = reference_into(t, P, breaks, coefs, x, v)
    for m in range(NSW):
        sw[m] = 1.0
    # generalized force F = -bias (then + drives) and M = bodies + rotors, both over the
    # active coordinates only (q1..q4 first, so the bodies' block is M[:4, :4])
    b0, b1, b2, b3 = rigid4.mass_bias_at(v[V_Q + 1], v[V_Q + 3], v[V_QD], v[V_QD + 1],
                                         v[V_QD + 3], P, P_C, M)
    v[V_F], v[V_F + 1], v[V_F + 2], v[V_F + 3] = -b0, -b1, -b2, -b3
    n = int(P[P_NACT])
    for r in range(n):
        if r >= 4:
            v[V_F + r] = 0.0
        for c in range(n):
            rot = P[P_MRA + NQ * r + c]
            M[r, c] = M[r, c] + rot if r < 4 and c < 4 else rot
    f_thrust = thrust_at(x, P)
    v[V_F + 2] += f_thrust
    drives(x, P, v, sw, dx, f_thrust, 0, 4)
    if P[P_DRIVEN4] == 0.0:
        prescribe_theta4(M, v, a4, P)
    cholesky_solve(M, v, n)
    for j in range(4):
        dx[X_Q + j] = v[V_QD + j]
        dx[X_QD + j] = v[V_F + j]
        if P[P_DRIVE + j * P_STRIDE + D_FLEX] != 0.0:
            dx[X_PD + j] = v[V_F + int(P[P_POS + j])]


@jit_inline
def thrust_at(x, P):
    """The drilling thrust on d3 (N; 0 above the surface): loop.thrust_at with P's."""
    return _thrust_at(P[P_SURF], P[P_F0], P[P_FC], x[2], x[6])


@jit_borrowing
def drive_side(t, x, P, breaks, coefs, dx, v, sw, first, last):
    """What rhs() computes of drives first..last-1 alone, the same bits (voltages, limited
    flags, motor speeds, joint-side forces and the switching functions into v and sw; the
    currents' and integrals' rates into dx), without the bodies' mass matrix and its solve: the
    outputs and the switch location need no accelerations (a switch, one drive's only)."""
    reference_into(t, P, breaks, coefs, x, v)
    for m in range(NSW):
        sw[m] = 1.0
    for r in range(NQ):
        v[V_F + r] = 0.0
    drives(x, P, v, sw, dx, thrust_at(x, P), first, last)


@jit_borrowing
def drives(x, P, v, sw, dx, f_thrust, first, last):
    """Drives first..last-1 (rhs(): all four): currents' and integrals' rates into dx, V, limited, motor speed and
    joint-side force into v, their forces into F (v): on the links through G when rigid,
    through the gear spring when flexible (the motor side then has its own coordinate p_j).
    One compiled call, not inlined: its arrays are reference-counted once, not per branch."""
    for j in range(4):
        v[V_TAU + j] = 0.0
    for j in range(first, last):
        o = P_DRIVE + j * P_STRIDE
        g = P_G + 4 * j
        dx[X_P + j] = 0.0
        dx[X_PD + j] = 0.0
        if P[o + D_ON] == 0.0:
            dx[X_I + j] = 0.0
            dx[X_Z + j] = 0.0
            continue
        k = P[g + j]
        if P[o + D_FLEX] != 0.0:  # encoder on the motor
            y, yd = x[X_P + j], x[X_PD + j]
            w = k * yd
        elif P[o + D_CPL] == 0.0:
            y, yd = v[V_Q + j], v[V_QD + j]
            w = k * yd
        else:  # the motor turns with another joint too: its angle referred to joint j
            w = 0.0
            y = 0.0
            for m in range(4):
                w += P[g + m] * v[V_QD + m]
            for m in range(4):
                y += P[g + m] * v[V_Q + m]
            y /= k
            yd = w / k
        r, rd = v[V_R + j], v[V_RD + j]
        if P[P_COMP] != 0.0 and P[o + D_CPL] != 0.0:  # the references mapped to the motor's
            r, rd = 0.0, 0.0
            for m in range(4):
                r += P[g + m] * v[V_R + m]
                rd += P[g + m] * v[V_RD + m]
            r /= k
            rd /= k
        e = r - y
        v_ff = P[o + D_VFF]
        if j == 2 and P[P_FFT] != 0.0:
            v_ff -= P[o + D_RFF] * f_thrust
        u = P[o + D_KP] * e + P[o + D_KD] * (rd - yd) + P[o + D_KI] * x[X_Z + j] + v_ff
        i = x[X_I + j]
        volt, limited, sw[6 * j], sw[6 * j + 1], s2, s3 = amplifier(
            u, w, P[o + D_VS], P[o + D_HASLIM], P[o + D_KE], P[o + D_R], P[o + D_ILIM])
        if P[o + D_HASLIM] != 0.0:
            sw[6 * j + 2], sw[6 * j + 3] = s2, s3
        v[V_V + j], v[V_LIM + j], v[V_W + j] = volt, limited, w
        dx[X_I + j] = (volt - P[o + D_R] * i - P[o + D_KE] * w) * P[o + D_INVL]
        dx[X_Z + j] = windup_rate(e, u, volt, P[o + D_KI], P[o + D_AW], P[o + D_KB])
        tau_m = P[o + D_ETAKT] * i - P[o + D_B] * w - friction(
            P[o + D_FC], P[o + D_FS], P[o + D_VST], P[o + D_VREG], w)
        v[V_F + j] += P[o + D_FEXT]
        if P[o + D_FLEX] != 0.0:
            d = x[X_P + j] - x[X_Q + j]
            if P[o + D_HASGAP] != 0.0:
                sw[6 * j + 4] = d - P[o + D_GAP]
                sw[6 * j + 5] = d + P[o + D_GAP]
            f = spring_force(d, x[X_PD + j] - x[X_QD + j], P[o + D_GAP], P[o + D_STIFF],
                             P[o + D_KD_G])
            v[V_F + int(P[P_POS + j])] += P[g + j] * tau_m - f
            v[V_F + j] += f
            v[V_TAU + j] += f
            dx[X_P + j] = x[X_PD + j]
        elif P[o + D_CPL] == 0.0:
            v[V_F + j] += P[g + j] * tau_m
            v[V_TAU + j] += P[g + j] * tau_m
        else:
            for m in range(4):
                v[V_F + m] += P[g + m] * tau_m
                v[V_TAU + m] += P[g + m] * tau_m


@jit_borrowing
def switch_at(t, h, th, x, xn, K, cubic, P, breaks, coefs, m, xe, w, v, sw, dxe):
    """Switching function m at t + th h on the step's dense output: DP5's from its stages K,
    or (``cubic``) the Hermite cubic of x, xn and the slopes K[0], K[1] (plant_rodas.py)."""
    if cubic:
        hermite(x, K[0], xn, K[1], h, th, NX, xe[0])
    else:
        dense_state(x, K, h, th, NX, w, xe, 0)
    drive_side(t + th * h, xe[0], P, breaks, coefs, dxe, v, sw, m // 6, m // 6 + 1)
    return sw[m]


@jit_borrowing
def first_switch(t, h, x, xn, K, cubic, P, breaks, coefs, sw0, sw1, xe, w, v, sw, dxe):
    """Fraction of the step (t, t + h] just past the first switch whose function changes
    sign inside it (Illinois method on the dense output); 1 when none does."""
    first = 1.0
    for m in range(NSW):
        ga, gb = sw0[m], sw1[m]
        if (ga > 0.0) == (gb > 0.0):
            continue
        a, b = 0.0, 1.0
        kept = 0
        for _ in range(60):
            c = b - gb * (b - a) / (gb - ga)
            if not (a < c < b):
                c = 0.5 * (a + b)
            gc = switch_at(t, h, c, x, xn, K, cubic, P, breaks, coefs, m, xe, w, v, sw, dxe)
            if (gc > 0.0) == (gb > 0.0):
                b, gb = c, gc
                ga = ga * 0.5 if kept == -1 else ga
                kept = -1
            else:
                a, ga = c, gc
                gb = gb * 0.5 if kept == 1 else gb
                kept = 1
            if b - a <= 1e-12:
                break
        first = min(first, b)
    return first


@jit_inline
def _stop_status(n_steps, max_steps, h, t):
    """Why the loop must stop before the next step (OK: it need not)."""
    if n_steps >= max_steps:
        return TOO_MANY_STEPS
    if h < 1e-14 * max(1.0, abs(t)):
        return STEP_TOO_SMALL
    return OK


@jit
def integrate(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound):
    """Adaptive DP5(4) over the plant's state from t_out[0]; returns (Y (len(t_out), NX) off
    the dense output, NaN after a failure, status, t_stop, x_stop, n_accepted, n_rejected).
    The first step is 1e-5 s (:func:`integrate_from` takes another)."""
    return integrate_from(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps,
                          state_bound, min(1e-5, h_max))


@jit
def integrate_from(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound,
                   h0):
    """:func:`integrate` with the first step h0 (a sampled controller's interval, which the
    error control shortens if it must: sim/plant_servo.py).

    A step inside which a switching function (voltage clamp, current limit, backlash edge)
    changes sign is redone up to just past the switch, so that no step straddles a corner.
    The error norm is the RMS over the states with atol < inf (the others are unused)."""
    Y = np.full((t_out.shape[0], NX), np.nan)
    x = x0.copy()
    status, t, n_acc, n_rej = dp5_loop(x, t_out, P, breaks, coefs, rtol, atol, h_max,
                                       max_steps, state_bound, h0, Y, workspace())
    return Y, status, t, x, n_acc, n_rej


@jit
def workspace():
    """The scratch arrays of :func:`dp5_loop` (a sampled loop makes them once per run)."""
    return (np.zeros((7, NX)), np.zeros((NQ, NQ)), np.zeros(NV), np.ones(NSW), np.ones(NSW),
            np.ones(NSW), np.empty(7), np.empty((1, NX)), np.empty(NX), np.empty(NX),
            np.empty(NX))


@jit_borrowing
def dp5_loop(x, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound, h0, Y,
             work):
    """:func:`integrate_from`'s loop: x advanced in place, Y's rows filled up to where it
    stops, scratch from :func:`workspace`; no reference counting, no allocation (as rhs()).
    Returns (status, t, n_accepted, n_rejected)."""
    K, M, v, sw0, sw1, sw, w, xe, dxe, xs, xn = work
    n_out = t_out.shape[0]
    n_used = 0
    for m in range(NX):
        n_used += 1 if math.isfinite(atol[m]) else 0
    t = t_out[0]
    t_end = t_out[n_out - 1]
    for m in range(NX):
        Y[0, m] = x[m]
    j_out = 1
    rhs(t, x, P, breaks, coefs, K[0], M, v, sw0)
    h, h_resume, facold = h0, 0.0, 1e-4  # h_resume: the size after a cut step
    n_acc, n_rej, rejected = 0, 0, False
    fresh = False  # K[0] is the slope just past a switch at the step's start
    while j_out < n_out:
        stop = _stop_status(n_acc + n_rej, max_steps, h, t)
        if stop != OK:
            return stop, t, n_acc, n_rej
        h = min(h, t_end - t)
        for s in range(1, 7):
            for m in range(NX):
                acc = 0.0
                for l in range(s):
                    acc += (_A[s, l] if s < 6 else _B[l]) * K[l, m]
                xs[m] = x[m] + h * acc
            if s < 6:
                rhs(t + _C[s] * h, xs, P, breaks, coefs, K[s], M, v, sw)
        for m in range(NX):
            xn[m] = xs[m]
        rhs(t + h, xn, P, breaks, coefs, K[6], M, v, sw1)
        err = 0.0
        bad = False
        for m in range(NX):
            if not math.isfinite(atol[m]):
                continue
            e = 0.0
            for l in range(7):
                e += _E[l] * K[l, m]
            err += (h * e / (atol[m] + rtol * max(abs(x[m]), abs(xn[m])))) ** 2
            bad = bad or not math.isfinite(xn[m]) or abs(xn[m]) > state_bound
        err = math.sqrt(err / max(n_used, 1))
        if bad:
            if h <= 1e-10:
                return DIVERGED, t, n_acc, n_rej
            h *= 0.25
            n_rej += 1
            rejected = True
            continue
        fac11 = err ** 0.17 if err > 0.0 else 0.0
        if err > 1.0:
            h = h / min(5.0, fac11 / 0.9)
            h_resume = 0.0
            n_rej += 1
            rejected = True
            continue
        th = first_switch(t, h, x, xn, K, False, P, breaks, coefs, sw0, sw1, xe, w, v, sw, dxe)
        if th < 1.0 and (th <= EVENT_EDGE or th * h <= EVENT_MIN_STEP) and not fresh:
            # the switch is at the step's start (the last step ended a hair short of it): the
            # first stage's slope, FSAL, is the old side's, and DP5's error estimate hardly
            # sees that stage; so the step is redone with the slope just past the switch
            dense_state(x, K, h, th, NX, w, xe, 0)
            rhs(t + th * h, xe[0], P, breaks, coefs, K[0], M, v, sw)
            fresh = True
            n_rej += 1
            continue
        if EVENT_EDGE < th < 1.0 - EVENT_EDGE and th * h > EVENT_MIN_STEP:
            # redo the step, to end just past the switch
            h_resume = h
            h = th * h
            n_rej += 1
            continue
        fac = max(0.1, min(5.0, fac11 / facold ** 0.04 / 0.9))
        h_new = h / fac if fac > 0.0 else 10.0 * h
        if rejected:
            h_new = min(h_new, h)
        facold = max(err, 1e-4)
        while j_out < n_out and t_out[j_out] <= t + h * (1.0 + 1e-13):
            dense_state(x, K, h, (t_out[j_out] - t) / h, NX, w, Y, j_out)
            j_out += 1
        t += h
        if j_out < n_out and t_end - t <= 1e-12 * max(1.0, abs(t_end)):
            for r in range(j_out, n_out):  # rounding left t a hair short of t_end
                for m in range(NX):
                    Y[r, m] = xn[m]
            j_out = n_out
        for m in range(NX):
            x[m] = xn[m]
            K[0, m] = K[6, m]
        for m in range(NSW):
            sw0[m] = sw1[m]
        n_acc += 1
        rejected, fresh = False, False
        h = min(max(h_new, h_resume), h_max)
        h_resume = 0.0
    return OK, t, n_acc, n_rej


@jit
def outputs(t_out, Y, P, breaks, coefs):
    """Per sample: voltages V, joint-side drive forces (thrust and external force excluded),
    the current-limit flag and the motor speeds, each (N, 4), by the same blocks as rhs()."""
    V, TAU, LIM, W, _, _ = outputs_and_reference(t_out, Y, P, breaks, coefs)
    return V, TAU, LIM, W


@jit
def outputs_and_reference(t_out, Y, P, breaks, coefs):
    """:func:`outputs` and the references r, r' of the four joints at t_out (N, 4 each: the
    numbers of Reference.evaluate, the same Horner sums), from one pass."""
    n = t_out.shape[0]
    V, TAU, LIM, W = np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 4))
    R, RD = np.zeros((n, 4)), np.zeros((n, 4))
    v = np.zeros(NV)
    sw = np.ones(NSW)
    dx = np.zeros(NX)
    for s in range(n):
        output_row(t_out[s], Y[s], P, breaks, coefs, dx, v, sw, V, TAU, LIM, W, s)
        for j in range(4):
            R[s, j] = v[V_R + j]
            RD[s, j] = v[V_RD + j]
    return V, TAU, LIM, W, R, RD


@jit_borrowing
def output_row(t, x, P, breaks, coefs, dx, v, sw, V, TAU, LIM, W, s):
    """Row s of :func:`outputs` at (t, x) into V, TAU, LIM, W (v, sw, dx: drive_side's
    scratch; v holds the references r, r' after it)."""
    drive_side(t, x, P, breaks, coefs, dx, v, sw, 0, 4)
    for j in range(4):
        V[s, j] = v[V_V + j]
        TAU[s, j] = v[V_TAU + j]
        LIM[s, j] = v[V_LIM + j]
        W[s, j] = v[V_W + j]


def python_rhs(P, breaks, coefs):
    """rhs() as ``f(t, x) -> dx`` with scratch of its own, for scipy's solve_ivp (the tight
    reference solutions of the tests and benchmarks)."""
    scratch = (np.zeros((NQ, NQ)), np.zeros(NV), np.ones(NSW))

    def f(t, x):
        dx = np.empty(NX)
        rhs(t, x, P, breaks, coefs, dx, *scratch)
        return dx

    return f


def used_states(P) -> np.ndarray:
    """Mask (NX,) of the states this plant integrates."""
    used = np.zeros(NX, dtype=bool)
    used[0:3] = used[4:7] = True
    used[3] = used[7] = P[P_DRIVEN4] != 0.0
    for j in range(4):
        o = P_DRIVE + j * P_STRIDE
        if P[o + D_ON] != 0.0:
            used[X_I + j] = True
            used[X_Z + j] = P[o + D_KI] > 0.0
            used[X_P + j] = used[X_PD + j] = P[o + D_FLEX] != 0.0
    return used
