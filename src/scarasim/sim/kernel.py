"""The closed loop of Fig. 9 as one right-hand side over flat arrays, and its integrator.

Blocks (docs/model.md "Controller and closed loop"): reference -> PD -> clamp at +-Vs -> DC motor
with armature inductance -> transmission -> rigid-body dynamics.  They are wired here once, as scalar
code over flat float64 arrays, so that numba compiles it (and the integrator around it) to
machine code; with numba missing, or NUMBA_DISABLE_JIT=1, the very same code runs as Python.

State layout ``x`` (12,): ``[q1 q2 q3 | qd1 qd2 qd3 | i1 i2 i3 | z1 z2 z3]`` (rad, rad, m |
rad/s, rad/s, m/s | A | rad s, rad s, m s): joints, motor currents, and the integral of the
joint error that a PID controller uses (with the paper's PD, ki = 0 and z has no effect).
Parameter layout ``P`` (NP,): see the ``P_*`` offsets; :func:`pack` fills it from a Robot.
A reference is the piecewise polynomial of motion/reference.py: ``breaks`` (m + 1,) and
``coefs`` (m, 6, 4); theta4 (column 3) is kinematic and not integrated.
"""

from __future__ import annotations

import math

import numpy as np

from ..common.jit import COMPILED, jit as _jit, jit_inline as _jit_inline  # noqa: F401
from ..common.jit import jit_parallel as _jit_parallel, prange
from ..model.drives import drive_constants
from ..model.dynamics import inertia_coefficients
from ..model.fastkin import sincos

NX = 12
# rigid-body block: dynamics.inertia_coefficients, in its order
P_M11_0, P_M11_C, P_M12_0, P_H, P_M22, P_M13, P_M33, P_G3 = range(8)
# drilling thrust on the quill while d3 > P_SURF: -(P_F0 + P_FC max(d3', 0)) N; P_FFT = 1
# adds its feed-forward voltage (the "known external force")
P_SURF, P_F0, P_FC, P_FFT = range(8, 12)
# per driven joint j at P_DRIVE + j * P_STRIDE (drives.drive_constants and the controller)
P_DRIVE, P_STRIDE = 12, 16
(D_KETAKT, D_BK2, D_R, D_L, D_KEK, D_VS, D_KP, D_KD, D_FEXT, D_K, D_KI, D_AW, D_KB, D_VFF,
 D_RFF, D_INVL) = range(16)
NP = P_DRIVE + 3 * P_STRIDE
AW_NONE, AW_CLAMPING, AW_BACKCALC = 0.0, 1.0, 2.0

# status codes of integrate()
OK, DIVERGED, STEP_TOO_SMALL, TOO_MANY_STEPS = 0, 1, 2, 3


def pack(robot, *, rotor_coupling: bool = True, kp=None, kd=None, ki=None,
         external_force=None, thrust=None, gravity_feedforward=None,
         force_feedforward=None) -> np.ndarray:
    """The parameter vector P of a robot (its controller unless overridden here).

    ``external_force`` (3,) is a constant generalized force on (theta1, theta2, d3) (N m, N);
    ``thrust = (d3_surface, F0, C)`` is a drilling thrust -(F0 + C max(d3', 0)) on the quill
    while d3 > d3_surface.  The feed-forward flags default to the robot file's.
    """
    robot.require_controller()
    c = inertia_coefficients(robot, rotor_coupling=rotor_coupling)
    P = np.zeros(NP)
    P[P_M11_0], P[P_M11_C], P[P_M12_0], P[P_H] = c.m11_0, c.m11_c2, c.m12_0, c.h
    P[P_M22], P[P_M13], P[P_M33], P[P_G3] = c.m22, c.m13, c.m33, c.gravity
    ctl = robot.controller
    kp = ctl.kp if kp is None else kp
    kd = ctl.kd if kd is None else kd
    ki = ctl.ki if ki is None else ki
    gff = ctl.gravity_feedforward if gravity_feedforward is None else gravity_feedforward
    fff = ctl.force_feedforward if force_feedforward is None else force_feedforward
    f = (0.0, 0.0, 0.0) if external_force is None else external_force
    if thrust is not None:
        P[P_SURF], P[P_F0], P[P_FC] = thrust
    else:
        P[P_SURF] = np.inf
    P[P_FFT] = 1.0 if fff else 0.0
    aw = {"none": AW_NONE, "clamping": AW_CLAMPING, "back-calculation": AW_BACKCALC}
    for j, d in enumerate(robot.drives):
        o = P_DRIVE + j * P_STRIDE
        dc = drive_constants(d)
        P[o + D_KETAKT] = dc.force_per_amp
        P[o + D_BK2] = dc.damping
        P[o + D_R] = d.R
        P[o + D_L] = d.L
        P[o + D_INVL] = 1.0 / d.L
        P[o + D_KEK] = dc.emf_per_speed
        P[o + D_VS] = d.Vs
        P[o + D_KP] = kp[j]
        P[o + D_KD] = kd[j]
        P[o + D_FEXT] = f[j]
        P[o + D_K] = d.k
        P[o + D_KI] = ki[j]
        P[o + D_AW] = aw[ctl.anti_windup]
        P[o + D_KB] = ctl.kb[j]
        # feed-forward: the voltage R i whose current holds the load at rest; statics give
        # Q = bias - f = (0, 0, -m3 g) - f: the quill drive pulls up against gravity
        hold = -(P[P_G3] if (gff and j == 2) else 0.0) - (f[j] if fff else 0.0)
        P[o + D_VFF] = d.R * hold / dc.force_per_amp
        P[o + D_RFF] = d.R / dc.force_per_amp  # volts per newton of thrust
    return P


@_jit_inline
def ref_piece(t, breaks):
    """(piece k, local time tau, hold) of the reference at t: hold outside the breaks."""
    m = breaks.shape[0] - 1
    if t <= breaks[0]:
        return 0, 0.0, t < breaks[0]
    if t >= breaks[m]:
        return m - 1, breaks[m] - breaks[m - 1], t > breaks[m]
    lo = 0
    hi = m
    while hi - lo > 1:  # bisection: breaks[lo] <= t < breaks[hi]
        mid = (lo + hi) // 2
        if breaks[mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo, t - breaks[lo], False


@_jit_inline
def ref_joint(coefs, k, tau, hold, j):
    """Reference position and velocity of joint j on piece k at local time tau (Horner)."""
    p = 0.0
    dp = 0.0
    for n in range(5, 0, -1):
        p = p * tau + coefs[k, n, j]
        dp = dp * tau + n * coefs[k, n, j]
    p = p * tau + coefs[k, 0, j]
    return p, (0.0 if hold else dp)


@_jit
def ref_eval(t, breaks, coefs, r, rd):
    """Reference position r[0:3] and velocity rd[0:3] at time t (hold outside the breaks)."""
    k, tau, hold = ref_piece(t, breaks)
    for j in range(3):
        r[j], rd[j] = ref_joint(coefs, k, tau, hold, j)


@_jit_inline
def thrust_force(x, P):
    """Drilling thrust on the quill (N, negative: it pushes the tool up), 0 above the plate."""
    if x[2] <= P[P_SURF]:
        return 0.0
    return -(P[P_F0] + P[P_FC] * max(x[5], 0.0))


@_jit_inline
def control(e, ed, z, v_ff, P, j):
    """PD (or PID) law plus feed-forward, clamped at the supply voltage (Fig. 9).

    Returns (V clamped, dz/dt, u unclamped) with the anti-windup rule applied to the
    integral."""
    o = P_DRIVE + j * P_STRIDE
    u = P[o + D_KP] * e + P[o + D_KD] * ed + P[o + D_KI] * z + v_ff
    vs = P[o + D_VS]
    v = u
    if v > vs:
        v = vs
    elif v < -vs:
        v = -vs
    dz = e
    if v != u and P[o + D_KI] > 0.0:
        if P[o + D_AW] == AW_CLAMPING:
            if e * u > 0.0:  # integrating would push deeper into saturation
                dz = 0.0
        elif P[o + D_AW] == AW_BACKCALC:
            dz = e + P[o + D_KB] * (v - u) / P[o + D_KI]
    return v, dz, u


@_jit_inline
def drive(t_ref, k, tau, hold, x, f_thrust, P, coefs, j):
    """Block chain of driven joint j: reference -> PD(+I, feed-forward) -> clamp -> motor ->
    transmission.  Returns (di/dt, dz/dt, generalized force Q_j, clamped voltage, unclamped
    demand u)."""
    o = P_DRIVE + j * P_STRIDE
    r, rd = ref_joint(coefs, k, tau, hold, j)
    v_ff = P[o + D_VFF]
    if j == 2 and P[P_FFT] != 0.0:
        v_ff -= P[o + D_RFF] * f_thrust
    v, dz, u = control(r - x[j], rd - x[3 + j], x[9 + j], v_ff, P, j)
    w = x[3 + j]
    i = x[6 + j]
    di = (v - P[o + D_R] * i - P[o + D_KEK] * w) * P[o + D_INVL]  # motor (45-46)
    Q = P[o + D_KETAKT] * i - P[o + D_BK2] * w + P[o + D_FEXT]  # transmission (47-51)
    return di, dz, Q, v, u


@_jit_inline
def clamp_gap(t, x, P, breaks, coefs, j, side):
    """u - Vs (side +1) or u + Vs (side -1) of driven joint j at (t, x): the demand's distance
    from the clamp's corner, whose sign tells on which side of it the drive is."""
    k, tau, hold = ref_piece(t, breaks)
    u = drive(t, k, tau, hold, x, thrust_force(x, P), P, coefs, j)[4]
    return u - side * P[P_DRIVE + j * P_STRIDE + D_VS]


@_jit
def rhs(t, x, P, breaks, coefs, dx):
    """dx/dt of the closed loop at (t, x), written into dx (NX,).  Allocates nothing."""
    rhs_sides(t, x, P, breaks, coefs, dx)


@_jit_inline
def rhs_sides(t, x, P, breaks, coefs, dx):
    """:func:`rhs`; returns the three drives' clamp sides (+1 at +Vs, -1 at -Vs, 0 between)."""
    k, tau, hold = ref_piece(t, breaks)
    f_thrust = thrust_force(x, P)
    dx[6], dx[9], Q0, v0, u0 = drive(t, k, tau, hold, x, f_thrust, P, coefs, 0)
    dx[7], dx[10], Q1, v1, u1 = drive(t, k, tau, hold, x, f_thrust, P, coefs, 1)
    dx[8], dx[11], Q2, v2, u2 = drive(t, k, tau, hold, x, f_thrust, P, coefs, 2)
    Q2 += f_thrust
    s2, c2 = sincos(x[1])
    h = P[P_H] * s2
    w1, w2 = x[3], x[4]
    # M qdd = Q - bias  (eq. 42-44), M symmetric: solve by its adjugate
    a = P[P_M11_0] + P[P_M11_C] * c2
    b = P[P_M12_0] + P[P_H] * c2
    c = P[P_M13]
    d = P[P_M22]
    e = P[P_M13]
    f = P[P_M33]
    r0 = Q0 + 2.0 * h * w1 * w2 + h * w2 * w2
    r1 = Q1 - h * w1 * w1
    r2 = Q2 + P[P_G3]
    A00 = d * f - e * e
    A01 = c * e - b * f
    A02 = b * e - c * d
    A11 = a * f - c * c
    A12 = b * c - a * e
    A22 = a * d - b * b
    inv = 1.0 / (a * A00 + b * A01 + c * A02)
    dx[0] = w1
    dx[1] = w2
    dx[2] = x[5]
    dx[3] = (A00 * r0 + A01 * r1 + A02 * r2) * inv
    dx[4] = (A01 * r0 + A11 * r1 + A12 * r2) * inv
    dx[5] = (A02 * r0 + A12 * r1 + A22 * r2) * inv
    # clamp sides: +1 clamped at +Vs, -1 at -Vs, 0 in between (branch-free)
    return (int(u0 > v0) - int(u0 < v0), int(u1 > v1) - int(u1 < v1),
            int(u2 > v2) - int(u2 < v2))


@_jit
def outputs_into(t_out, Y, P, breaks, coefs, V, Q):
    """Clamped voltages V (N, 3) and drive forces Q (N, 3, thrust excluded) at the samples,
    computed by the same blocks as rhs(), written into V and Q."""
    for s in range(t_out.shape[0]):
        x = Y[s]
        k, tau, hold = ref_piece(t_out[s], breaks)
        f_thrust = thrust_force(x, P)
        for j in range(3):
            _, _, q, v, _ = drive(t_out[s], k, tau, hold, x, f_thrust, P, coefs, j)
            V[s, j] = v
            Q[s, j] = q - P[P_DRIVE + j * P_STRIDE + D_FEXT]


@_jit
def outputs(t_out, Y, P, breaks, coefs):
    """:func:`outputs_into` with new arrays: (V (N, 3), Q (N, 3))."""
    n = t_out.shape[0]
    V = np.empty((n, 3))
    Q = np.empty((n, 3))
    outputs_into(t_out, Y, P, breaks, coefs, V, Q)
    return V, Q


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


#: A clamp corner within this fraction of a step's ends is left inside the step: the part of
#: the step beyond the corner is too short to matter.
EVENT_EDGE = 1e-6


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


@_jit
def corner_fraction(t, h, x, xn, K, nx, P, breaks, coefs, j, side, w, xe):
    """Fraction of the step (t, t + h] just past the corner (side +1: +Vs, -1: -Vs) of joint
    j's clamp, located on the dense output by the Illinois method; 1 when the step's ends do
    not bracket it."""
    ga = clamp_gap(t, x, P, breaks, coefs, j, side)
    gb = clamp_gap(t + h, xn, P, breaks, coefs, j, side)
    if ga * gb > 0.0 or gb == 0.0:
        return 1.0
    a, b = 0.0, 1.0
    kept = 0  # which end the last two updates kept (Illinois: halve a stuck end's value)
    for m in range(nx, NX):
        xe[0, m] = x[m]
    for _ in range(60):
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        dense_state(x, K, h, c, nx, w, xe, 0)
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
def clamp_event(t, h, x, xn, K, nx, P, breaks, coefs, sides, sides_new, w, xe):
    """Fraction of the step (t, t + h] just past the first clamp corner inside it, or 0 when
    none lies inside (away from the step's ends); sides, sides_new: the three clamp sides at
    t and t + h."""
    first = 1.0
    for j in range(3):
        old, new = sides[j], sides_new[j]
        if new != old:
            side = float(old if old != 0 else new)  # the corner met first
            first = min(first, corner_fraction(t, h, x, xn, K, nx, P, breaks, coefs, j, side,
                                               w, xe))
    if EVENT_EDGE < first < 1.0 - EVENT_EDGE:
        return first
    return 0.0


@_jit
def integrate(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound):
    """:func:`integrate_into` with a new output array; same returns with Y first."""
    Y = np.empty((t_out.shape[0], NX))
    status, t, x, n_acc, n_rej = integrate_into(x0, t_out, P, breaks, coefs, rtol, atol, h_max,
                                                max_steps, state_bound, Y)
    return Y, status, t, x, n_acc, n_rej


@_jit
def integrate_into(x0, t_out, P, breaks, coefs, rtol, atol, h_max, max_steps, state_bound, Y):
    """Integrate the closed loop from t_out[0] with adaptive Dormand-Prince 5(4).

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
    # without integral action z has no effect: integrate the 9 physical states only
    nx = NX
    if P[P_DRIVE + D_KI] == 0.0 and P[P_DRIVE + P_STRIDE + D_KI] == 0.0 \
            and P[P_DRIVE + 2 * P_STRIDE + D_KI] == 0.0:
        nx = 9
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
            for m in range(nx):
                acc = 0.0
                for l in range(s):
                    acc += _A[s, l] * K[l, m]
                xs[m] = x[m] + h * acc
            rhs(t + _C[s] * h, xs, P, breaks, coefs, K[s])
        for m in range(nx):
            acc = 0.0
            for l in range(6):
                acc += _B[l] * K[l, m]
            xn[m] = x[m] + h * acc
        sides_new = rhs_sides(t + h, xn, P, breaks, coefs, K[6])
        err = 0.0
        finite = True
        for m in range(nx):
            e = 0.0
            for l in range(7):
                e += _E[l] * K[l, m]
            sc = atol[m] + rtol * max(abs(x[m]), abs(xn[m]))
            err += (h * e / sc) ** 2
            if not math.isfinite(xn[m]) or abs(xn[m]) > state_bound:
                finite = False
        err = math.sqrt(err / nx)
        if not finite:
            if h > 1e-10:  # maybe only a too-large step: retry smaller before declaring divergence
                h *= 0.25
                n_rej += 1
                rejected = True
                continue
            return DIVERGED, t, x, n_acc, n_rej
        # step size control with Hairer's stabilized (PI) controller, as in DOPRI5
        fac11 = err ** 0.17 if err > 0.0 else 0.0
        if err <= 1.0:
            th_event = 0.0
            if sides_new != sides:
                th_event = clamp_event(t, h, x, xn, K, nx, P, breaks, coefs, sides, sides_new,
                                       w, xe)
            if th_event > 0.0:  # redo the step, to end just past the clamp's corner
                h_resume = h
                h = th_event * h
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
            if j_out < n_out and t_end - t <= 1e-12 * max(1.0, abs(t_end)):
                for jj in range(j_out, n_out):  # rounding left t a hair short of t_end
                    for m in range(NX):
                        Y[jj, m] = xn[m] if m < nx else 0.0
                j_out = n_out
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
