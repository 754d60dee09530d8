"""The closed loop of Fig. 9 as one right-hand side over flat arrays, and its Jacobian.

Blocks (docs/model.md "Controller and closed loop"): reference -> PD -> clamp at +-Vs -> DC motor
with armature inductance -> transmission -> rigid-body dynamics.  They are wired here once, as scalar
code over flat float64 arrays, so that numba compiles it (and the integrator around it, kernel.py)
to machine code; with numba missing, or NUMBA_DISABLE_JIT=1, the very same code runs as Python.

State layout ``x`` (12,): ``[q1 q2 q3 | qd1 qd2 qd3 | i1 i2 i3 | z1 z2 z3]`` (rad, rad, m |
rad/s, rad/s, m/s | A | rad s, rad s, m s): joints, motor currents, and the integral of the
joint error that a PID controller uses (with the paper's PD, ki = 0 and z has no effect).
Parameter layout ``P`` (NP,): see the ``P_*`` offsets; :func:`pack` fills it from a Robot.
A reference is the piecewise polynomial of motion/reference.py: ``breaks`` (m + 1,) and
``coefs`` (m, 6, 4); theta4 (column 3) is kinematic and not integrated.
"""

from __future__ import annotations

import numpy as np

from ..common.jit import jit as _jit, jit_inline as _jit_inline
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


@_jit_inline
def ref_acc(coefs, k, tau, hold, j):
    """Reference acceleration of joint j on piece k at local time tau (0 when holding)."""
    if hold:
        return 0.0
    a = 0.0
    for n in range(5, 1, -1):
        a = a * tau + n * (n - 1) * coefs[k, n, j]
    return a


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
    return thrust_at(P[P_SURF], P[P_F0], P[P_FC], x[2], x[5])


@_jit_inline
def thrust_at(surface, f0, per_feed, d3, d3_dot):
    """:func:`thrust_force` of the quill at d3 moving at d3_dot (a sampled controller's
    measurement, say), on scalars."""
    if d3 <= surface:
        return 0.0
    return -(f0 + per_feed * max(d3_dot, 0.0))


@_jit_inline
def control(e, ed, z, v_ff, P, j):
    """PD (or PID) law plus feed-forward, clamped at the supply voltage (Fig. 9).

    Returns (V clamped, dz/dt, u unclamped) with the anti-windup rule applied to the
    integral."""
    o = P_DRIVE + j * P_STRIDE
    return clamped_law(e, ed, z, v_ff, P[o + D_KP], P[o + D_KD], P[o + D_KI], P[o + D_VS],
                       P[o + D_AW], P[o + D_KB])


@_jit_inline
def clamped_law(e, ed, z, v_ff, kp, kd, ki, vs, aw, kb):
    """:func:`control` on its drive's gains.  Scalars only: a block with branches that is
    handed the array P costs the compiled right-hand side a third of its time (its reference
    counts are not pruned)."""
    u = kp * e + kd * ed + ki * z + v_ff
    v = min(max(u, -vs), vs)  # branch-free: the clamp's side changes often
    return v, windup_rate(e, u, v, ki, aw, kb), u


@_jit_inline
def windup_rate(e, u, v, ki, aw, kb):
    """dz/dt of the error integral under the anti-windup rule: e, unless the clamp holds
    (v != u) with an integral on, where clamping stops it while integrating would push deeper
    into saturation and back-calculation adds kb (v - u) / ki."""
    if v == u or ki <= 0.0:
        return e
    if aw == AW_CLAMPING:
        return 0.0 if e * u > 0.0 else e
    if aw == AW_BACKCALC:
        return e + kb * (v - u) / ki
    return e


@_jit_inline
def drive(t_ref, k, tau, hold, x, f_thrust, P, coefs, j):
    """Block chain of driven joint j: reference -> PD(+I, feed-forward) -> clamp -> motor ->
    transmission.  Returns (di/dt, dz/dt, generalized force Q_j, clamped voltage, unclamped
    demand u)."""
    o = P_DRIVE + j * P_STRIDE
    r, rd = ref_joint(coefs, k, tau, hold, j)
    # the thrust's feed-forward on the quill (P_FFT = 1), branch-free: exactly v_ff without it
    v_ff = P[o + D_VFF] - P[P_FFT] * (j == 2) * P[o + D_RFF] * f_thrust
    v, dz, u = control(r - x[j], rd - x[3 + j], x[9 + j], v_ff, P, j)
    di, Q = motor(v, x, P, j)
    return di, dz, Q, v, u


@_jit_inline
def motor(v, x, P, j):
    """(di/dt, generalized force Q_j) of driven joint j's motor and transmission at the
    voltage v."""
    o = P_DRIVE + j * P_STRIDE
    w = x[3 + j]
    i = x[6 + j]
    di = (v - P[o + D_R] * i - P[o + D_KEK] * w) * P[o + D_INVL]  # motor (45-46)
    Q = P[o + D_KETAKT] * i - P[o + D_BK2] * w + P[o + D_FEXT]  # transmission (47-51)
    return di, Q


@_jit_inline
def clamp_gap(t, x, P, breaks, coefs, j, side):
    """u - Vs (side +1) or u + Vs (side -1) of driven joint j at (t, x): the demand's distance
    from the clamp's corner, whose sign tells on which side of it the drive is."""
    k, tau, hold = ref_piece(t, breaks)
    u = drive(t, k, tau, hold, x, thrust_force(x, P), P, coefs, j)[4]
    return u - side * P[P_DRIVE + j * P_STRIDE + D_VS]


@_jit_inline
def mass_adjugate(P, c2):
    """The adjugate of the symmetric mass matrix M(q2) (entries 00 01 02 11 12 22) and 1 / det M:
    M^-1 = adjugate * (1 / det M).  M13 = M23 (rotor 3)."""
    a = P[P_M11_0] + P[P_M11_C] * c2
    b = P[P_M12_0] + P[P_H] * c2
    c = P[P_M13]
    d = P[P_M22]
    f = P[P_M33]
    A00 = d * f - c * c
    A01 = c * c - b * f
    A02 = b * c - c * d
    inv = 1.0 / (a * A00 + b * A01 + c * A02)
    return A00, A01, A02, a * f - c * c, b * c - a * c, a * d - b * b, inv


@_jit_inline
def rhs(t, x, P, breaks, coefs, dx):
    """dx/dt of the closed loop at (t, x), written into dx (NX,).  Allocates nothing."""
    rhs_sides(t, x, P, breaks, coefs, dx)


@_jit_inline
def rhs_sides(t, x, P, breaks, coefs, dx):
    """:func:`rhs`; returns the three drives' clamp sides (+1 at +Vs, -1 at -Vs, 0 between)."""
    k, tau, hold = ref_piece(t, breaks)
    f_thrust = thrust_force(x, P)
    Q0 = Q1 = Q2 = 0.0
    s0 = s1 = s2 = 0
    for j in range(3):  # a loop, not three inlined copies: 25 % faster compiled
        dx[6 + j], dx[9 + j], Q, v, u = drive(t, k, tau, hold, x, f_thrust, P, coefs, j)
        side = int(u > v) - int(u < v)  # +1 clamped at +Vs, -1 at -Vs, 0 in between
        if j == 0:
            Q0, s0 = Q, side
        elif j == 1:
            Q1, s1 = Q, side
        else:
            Q2, s2 = Q, side
    rigid_body(x, P, Q0, Q1, Q2 + f_thrust, dx)
    return s0, s1, s2


@_jit_inline
def rigid_body(x, P, Q0, Q1, Q2, dx):
    """dx[0:6] = (qd, qdd) of the rigid-body dynamics under the generalized forces Q."""
    s2, c2 = sincos(x[1])
    h = P[P_H] * s2
    w1, w2 = x[3], x[4]
    # M qdd = Q - bias  (eq. 42-44), M symmetric: solve by its adjugate
    r0 = Q0 + 2.0 * h * w1 * w2 + h * w2 * w2
    r1 = Q1 - h * w1 * w1
    r2 = Q2 + P[P_G3]
    A00, A01, A02, A11, A12, A22, inv = mass_adjugate(P, c2)
    dx[0] = w1
    dx[1] = w2
    dx[2] = x[5]
    dx[3] = (A00 * r0 + A01 * r1 + A02 * r2) * inv
    dx[4] = (A01 * r0 + A11 * r1 + A12 * r2) * inv
    dx[5] = (A02 * r0 + A12 * r1 + A22 * r2) * inv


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



@_jit_inline
def ref_rates(coefs, k, tau, hold, j):
    """Reference velocity and acceleration of joint j on piece k at local time tau (0 in a
    hold): the explicit time dependence of the loop, for the Jacobian's df/dt."""
    if hold:
        return 0.0, 0.0
    dp = 0.0
    for n in range(5, 1, -1):
        dp = dp * tau + n * coefs[k, n, j]
    return dp * tau + coefs[k, 1, j], ref_acc(coefs, k, tau, hold, j)


@_jit_inline
def _drive_jacobian(t, x, P, k, tau, hold, coefs, nx, dthr_w3, J, ft, j):
    """Rows di_j/dt (and dz_j/dt) of the Jacobian and of df/dt: the PD law is linear in the
    state between the clamp's corners and constant beyond them."""
    o = P_DRIVE + j * P_STRIDE
    r, rd = ref_joint(coefs, k, tau, hold, j)
    rd_t, rdd = ref_rates(coefs, k, tau, hold, j)
    ff = j == 2 and P[P_FFT] != 0.0
    dvff_w3 = P[o + D_RFF] * -dthr_w3 if ff else 0.0  # the thrust's feed-forward voltage
    v_ff = P[o + D_VFF] - (P[o + D_RFF] * thrust_force(x, P) if ff else 0.0)
    e = r - x[j]
    u = P[o + D_KP] * e + P[o + D_KD] * (rd - x[3 + j]) + P[o + D_KI] * x[9 + j] + v_ff
    lin = 1.0 if -P[o + D_VS] < u < P[o + D_VS] else 0.0  # dV/du: 1 inside the clamp
    inv_l = P[o + D_INVL]
    u_t = P[o + D_KP] * rd_t + P[o + D_KD] * rdd  # du/dt at a fixed state
    J[6 + j, 6 + j] = -P[o + D_R] * inv_l
    J[6 + j, 3 + j] = (-P[o + D_KEK] - lin * P[o + D_KD]) * inv_l
    J[6 + j, j] = -lin * P[o + D_KP] * inv_l
    if ff:
        J[8, 5] += lin * dvff_w3 * inv_l
    ft[6 + j] = lin * u_t * inv_l
    if nx == NX:
        J[6 + j, 9 + j] = lin * P[o + D_KI] * inv_l
        ki = P[o + D_KI]
        J[9 + j, j] = -1.0
        ft[9 + j] = rd_t
        if lin == 0.0 and ki > 0.0:
            if P[o + D_AW] == AW_CLAMPING and e * u > 0.0:  # dz = 0
                J[9 + j, j] = 0.0
                ft[9 + j] = 0.0
            elif P[o + D_AW] == AW_BACKCALC:  # dz = e + kb (V - u) / ki, V fixed
                kb = P[o + D_KB] / ki
                J[9 + j, j] = -1.0 + kb * P[o + D_KP]
                J[9 + j, 3 + j] = kb * (P[o + D_KD] - dvff_w3)
                J[9 + j, 9 + j] = -kb * ki
                ft[9 + j] = rd_t - kb * u_t


@_jit
def jacobian(t, x, f, P, breaks, coefs, nx, J, ft):
    """The Jacobian df/dx of the closed loop at (t, x) (f: :func:`rhs` there) into J[:nx, :nx]
    and the explicit time derivative df/dt into ft[:nx], analytic (tests/test_stiff_integrator.py checks it against
    central differences of :func:`rhs`).  At a clamp's corner or the plate surface it is one
    side's; the integrator never steps across those."""
    for a in range(nx):
        ft[a] = 0.0
        for b in range(nx):
            J[a, b] = 0.0
    k, tau, hold = ref_piece(t, breaks)
    below = x[2] > P[P_SURF]
    dthr_w3 = -P[P_FC] if (below and x[5] > 0.0) else 0.0
    for j in range(3):
        J[j, 3 + j] = 1.0
        _drive_jacobian(t, x, P, k, tau, hold, coefs, nx, dthr_w3, J, ft, j)
    # qdd = M(q2)^-1 r(q2, qd, i): columns q2, qd1..qd3, i1..i3
    s2, c2 = sincos(x[1])
    w1, w2 = x[3], x[4]
    m00, m01, m02, m11, m12, m22, inv = mass_adjugate(P, c2)
    mi = ((m00 * inv, m01 * inv, m02 * inv), (m01 * inv, m11 * inv, m12 * inv),
          (m02 * inv, m12 * inv, m22 * inv))
    h = P[P_H] * s2
    hc = P[P_H] * c2
    qdd = (f[3], f[4], f[5])
    # dr/dq2 - dM/dq2 qdd  (dM11 = -M11_C s2, dM12 = -H s2)
    g0 = hc * (2.0 * w1 * w2 + w2 * w2) + P[P_M11_C] * s2 * qdd[0] + P[P_H] * s2 * qdd[1]
    g1 = -hc * w1 * w1 + P[P_H] * s2 * qdd[0]
    dr_w1 = (-P[P_DRIVE + D_BK2] + 2.0 * h * w2, -2.0 * h * w1, 0.0)
    dr_w2 = (2.0 * h * (w1 + w2), -P[P_DRIVE + P_STRIDE + D_BK2], 0.0)
    dr_w3 = -P[P_DRIVE + 2 * P_STRIDE + D_BK2] + dthr_w3
    for m in range(3):
        row = mi[m]
        J[3 + m, 1] = row[0] * g0 + row[1] * g1
        J[3 + m, 3] = row[0] * dr_w1[0] + row[1] * dr_w1[1]
        J[3 + m, 4] = row[0] * dr_w2[0] + row[1] * dr_w2[1]
        J[3 + m, 5] = row[2] * dr_w3
        for j in range(3):
            J[3 + m, 6 + j] = row[j] * P[P_DRIVE + j * P_STRIDE + D_KETAKT]


@_jit
def reference_into(t, breaks, coefs, Q, QD):
    """Reference positions Q (N, 4) and velocities QD (N, 4) at the times t (N,), all four
    joints: the same numbers, bit for bit, as Reference.evaluate's (the same Horner sums in the
    same order), without its temporaries."""
    for s in range(t.shape[0]):
        k, tau, hold = ref_piece(t[s], breaks)
        for j in range(4):
            Q[s, j], QD[s, j] = ref_joint(coefs, k, tau, hold, j)
