"""A sampled PD/PID on a real plant (docs/control.md "On a real plant"): the robot file's
``[controller]`` with ``sample_rate`` driving the plant kernel (sim/plant_kernel.py).

At each instant t_k = k T the law reads each drive's motor encoder referred to its joint (the
plant kernel's y_j: p_j of a flexible drive, (G q)_j / G_jj of the spline's screw, else q_j;
quantized with ``encoder_counts``, its speed then by backward difference), computes the PD/PID
voltage of the continuous plant loop (same gains, feed-forward, coupling compensation and
anti-windup, the integral summed as z += e T) and holds it, clamped at +-Vs, until t_k+1 (one
sample later with ``delay``).  Between the instants the plant kernel runs with its gains at zero,
so its amplifier applies the held voltage, capped continuously at the current limit (the
amplifier's current loop), and no integrator step crosses an instant.

Computed torque under the PD adds the plant's inverse dynamics at the reference as the voltage
feed-forward R i_ff + Ke w_ref (:func:`feedforward_currents`, whose block the cascade of
sim/plant_cascade.py shares); the blocks here (encoder, reference mapping, hold, interval) are
the cascade's too.
"""

from __future__ import annotations

import math

import numpy as np

from . import plant_kernel as pk
from .servo import (FF_ACCELERATION, FF_INVERSE_DYNAMICS, FF_NONE, quantize,
                    rows_per_interval, samples)
from ..common.errors import InputError
from ..common.jit import jit, jit_inline
from ..model import rigid4
from ..model.controller_file import ModelError

C_T, C_DELAY, C_ENC = 0, 1, 2  # cfg: period (s), delay flag, encoder steps at the joints (4)
C_FF = C_ENC + 4  # the reference's feed-forward (F_* below), the PD's and the cascade's
# its block: mode, holding currents (4), the rotors' inertia with rigid gears (4 x 4), G^-T
F_MODE, F_IHOLD, F_MR, F_GINVT, NFF = 0, 1, 5, 21, 37
NCFG = C_FF + NFF


def refuse_unsupported(robot) -> None:
    """One line for what does not run on a plant yet: computed torque with a model error."""
    plant = "a robot with plant options ([drives.4], [spline], [payload], per-drive plant keys)"
    s = robot.controller.servo
    if s is not None and s.model_error != ModelError():
        raise InputError(f"{robot.name}: [controller] model_error runs on the paper's plant "
                         f"only; on {plant} computed torque uses the plant's own model")


def feedforward_block(robot, P) -> np.ndarray:
    """The F_* block of cfg: none for a PD, the acceleration through each drive's inertia for
    the cascade, the plant's inverse dynamics for computed torque (the holding currents then
    carry the known external force only: the model holds gravity)."""
    s = robot.controller.servo
    ff = np.zeros(NFF)
    ff[F_MODE] = (FF_INVERSE_DYNAMICS if s.feedforward == "inverse-dynamics" else
                  FF_ACCELERATION if s.cascade is not None else FF_NONE)
    ff[F_MR:F_GINVT] = rigid_rotor_inertia(P).ravel()
    ff[F_GINVT:NFF] = motor_torques_of_joint_forces(P).ravel()
    drive = [pk.P_DRIVE + j * pk.P_STRIDE for j in range(4)]
    on = np.array([P[o + pk.D_ON] != 0.0 for o in drive])
    if ff[F_MODE] == FF_INVERSE_DYNAMICS:
        known = np.array([P[o + pk.D_FEXT] for o in drive]) * (P[pk.P_FFT] != 0.0)
        eta_kt = np.array([P[o + pk.D_ETAKT] if P[o + pk.D_ON] else 1.0 for o in drive])
        hold = ff[F_GINVT:NFF].reshape(4, 4) @ -known / eta_kt
    else:
        hold = np.array([P[o + pk.D_VFF] / P[o + pk.D_R] if P[o + pk.D_ON] else 0.0
                         for o in drive])
    ff[F_IHOLD:F_MR] = np.where(on, hold, 0.0)
    return ff


def rigid_rotor_inertia(P) -> np.ndarray:
    """(4, 4): the rotors' inertia over q1..q4 with every gear rigid (p = q folded onto q)."""
    MR = P[pk.P_MR:pk.P_MR + 64].reshape(8, 8)
    fold = np.vstack([np.eye(4), np.eye(4)])
    return fold.T @ MR @ fold


def motor_torques_of_joint_forces(P) -> np.ndarray:
    """(4, 4) G^-T over the driven drives (zero elsewhere): tau_m = G^-T tau_joint."""
    G = P[pk.P_G:pk.P_G + 16].reshape(4, 4)
    used = np.flatnonzero(np.diag(G) > 0)
    out = np.zeros((4, 4))
    out[np.ix_(used, used)] = np.linalg.inv(G[np.ix_(used, used)].T)
    return out


@jit
def feedforward_currents(P, ff, rv, M, i_ff):
    """Each drive's feed-forward current at the reference rv (3, 4): the motor torque of
    G^-T tau, tau = diag(M(r)) r'' (FF_ACCELERATION) or M(r) r'' + bias(r, r') (the plant's
    inverse dynamics: bodies, payload, rotors with rigid gears), plus the motor's friction at
    the reference's speed, over eta KT; 0 with FF_NONE.  M (4, 4): scratch."""
    mode = ff[F_MODE]
    b = rigid4.mass_bias_at(rv[0, 1], rv[0, 3], rv[1, 0], rv[1, 1], rv[1, 3], P, pk.P_C, M)
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        i_ff[j] = 0.0
        if mode == FF_NONE or P[o + pk.D_ON] == 0.0:
            continue
        tm = 0.0
        for m in range(4):
            tau = b[m] if mode == FF_INVERSE_DYNAMICS else 0.0
            for c in range(4):
                if mode == FF_INVERSE_DYNAMICS or c == m:
                    tau += (M[m, c] + ff[F_MR + 4 * m + c]) * rv[2, c]
            tm += ff[F_GINVT + 4 * j + m] * tau
        w_ref = P[pk.P_G + 5 * j] * drive_reference(P, rv, j)[1]
        tm += P[o + pk.D_B] * w_ref + pk.friction(P[o + pk.D_FC], P[o + pk.D_FS],
                                                  P[o + pk.D_VST], P[o + pk.D_VREG], w_ref)
        i_ff[j] = tm / P[o + pk.D_ETAKT]


@jit
def feedforward_voltages(t, P, Pc, ff, breaks, coefs, rv, M, i_ff):
    """Computed torque under the PD: Pc's D_VFF = R (i_ff + i_hold) + Ke w_ref of each drive at
    instant t (the PD's law then adds it)."""
    kp, tau, hold = pk.ref_piece(t, breaks)
    for j in range(4):
        rv[0, j], rv[1, j], rv[2, j] = pk.ref_joint3(coefs, kp, tau, hold, j)
    feedforward_currents(P, ff, rv, M, i_ff)
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        w_ref = P[pk.P_G + 5 * j] * drive_reference(P, rv, j)[1]
        Pc[o + pk.D_VFF] = P[o + pk.D_R] * (i_ff[j] + ff[F_IHOLD + j]) + P[o + pk.D_KE] * w_ref


def loop_config(robot, P) -> np.ndarray:
    """cfg of :func:`sampled_loop`: one encoder count of motor j seen at its joint."""
    s = robot.controller.servo
    cfg = np.zeros(NCFG)
    cfg[C_T] = 1.0 / s.sample_rate
    cfg[C_DELAY] = 1.0 if s.delay else 0.0
    cfg[C_ENC:C_ENC + 4] = encoder_steps(s, P)
    cfg[C_FF:C_FF + NFF] = feedforward_block(robot, P)
    return cfg


def encoder_steps(servo, P) -> np.ndarray:
    """One encoder count of each motor seen at its joint (0: exact readings)."""
    steps = np.zeros(4)
    if servo.encoder_counts is not None:
        for j in range(4):
            k = P[pk.P_G + 5 * j]
            steps[j] = 2.0 * math.pi / (k * servo.encoder_counts) if k > 0 else 0.0
    return steps


def plant_parameters(P: np.ndarray) -> np.ndarray:
    """A copy of P with the controller off (gains 0, no thrust feed-forward): the amplifier's
    demand is then P[D_VFF], which the loop sets to the held voltage."""
    Pp = P.copy()
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        Pp[o + pk.D_KP] = Pp[o + pk.D_KD] = Pp[o + pk.D_KI] = Pp[o + pk.D_VFF] = 0.0
    Pp[pk.P_FFT] = 0.0
    return Pp


@jit_inline
def encoder(P, x, r4, j):
    """Drive j's motor encoder referred to its joint and its speed, as pk.drives reads them
    (r4: theta4 and its speed when theta4 is not driven)."""
    o = pk.P_DRIVE + j * pk.P_STRIDE
    g = pk.P_G + 4 * j
    if P[o + pk.D_FLEX] != 0.0:
        return x[pk.X_P + j], x[pk.X_PD + j]
    if P[o + pk.D_CPL] == 0.0:
        return x[pk.X_Q + j], x[pk.X_QD + j]
    y, yd = 0.0, 0.0
    for m in range(4):
        q, qd = (r4[0], r4[1]) if m == 3 and P[pk.P_DRIVEN4] == 0.0 else (x[m], x[4 + m])
        y += P[g + m] * q
        yd += P[g + m] * qd
    return y / P[g + j], yd / P[g + j]


@jit_inline
def drive_reference(P, rv, j):
    """Joint j's reference and its speed, mapped to the motor's (compensate) as pk.drives does;
    rv (>= 2, 4): the joints' references and speeds."""
    return mapped_to_motor(P, rv, 0, j), mapped_to_motor(P, rv, 1, j)


@jit_inline
def mapped_to_motor(P, rv, row, j):
    """Row ``row`` of the joints' references rv (position, speed, acceleration) as drive j's
    motor sees it, referred to joint j: (G rv)_j / G_jj under ``compensate`` for a coupled
    drive (the spline's), else rv[row, j]."""
    o = pk.P_DRIVE + j * pk.P_STRIDE
    if P[pk.P_COMP] == 0.0 or P[o + pk.D_CPL] == 0.0:
        return rv[row, j]
    g = pk.P_G + 4 * j
    a = 0.0
    for m in range(4):
        a += P[g + m] * rv[row, m]
    return a / P[g + j]


@jit
def law(t, x, P, cfg, breaks, coefs, y_old, z, u_out, rv):
    """The PD/PID voltage of every drive at instant t (clamped at +-Vs) into u_out; the
    integrals z summed by the rectangle rule; y_old: the previous encoder readings; rv (2, 4):
    scratch for the references."""
    kp, tau, hold = pk.ref_piece(t, breaks)
    for j in range(4):
        rv[0, j], rv[1, j] = pk.ref_joint(coefs, kp, tau, hold, j)
    f_thrust = pk.thrust_at(x, P)
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        if P[o + pk.D_ON] == 0.0:
            continue
        y, yd = encoder(P, x, rv[:, 3], j)
        step = cfg[C_ENC + j]
        if step != 0.0:
            y = quantize(y, step)
            yd = (y - y_old[j]) / cfg[C_T]
            y_old[j] = y
        r, rd = drive_reference(P, rv, j)
        v_ff = P[o + pk.D_VFF]
        if j == 2 and P[pk.P_FFT] != 0.0:
            v_ff -= P[o + pk.D_RFF] * f_thrust
        e = r - y
        u = P[o + pk.D_KP] * e + P[o + pk.D_KD] * (rd - yd) + P[o + pk.D_KI] * z[j] + v_ff
        u_out[j] = min(max(u, -P[o + pk.D_VS]), P[o + pk.D_VS])
        z[j] += pk.windup(P, o, e, u, u_out[j]) * cfg[C_T]


@jit
def first_readings(t, x, P, cfg, breaks, coefs, y_old):
    """The encoders' readings of the resting start (the first backward difference's base)."""
    r4 = np.zeros(2)
    kp, tau, hold = pk.ref_piece(t, breaks)
    r4[0], r4[1], _ = pk.ref_joint3(coefs, kp, tau, hold, 3)
    for j in range(4):
        y_old[j] = quantize(encoder(P, x, r4, j)[0], cfg[C_ENC + j])


@jit
def hold_voltages(u, held, Pp, delay, first):
    """The voltages u (4,) of an instant held for its interval (P[D_VFF] of Pp): with the
    one-sample delay the previous instant's (the first one's as if computed just before t0)."""
    for j in range(4):
        if first or delay == 0.0:
            held[j] = u[j]
        Pp[pk.P_DRIVE + j * pk.P_STRIDE + pk.D_VFF] = held[j]
        if delay != 0.0:
            held[j] = u[j]


@jit
def interval(x, u, held, k, tk, tk1, delay, t_out, j_out, Pp, breaks, coefs, tol, steps, outs,
             scratch):
    """Hold the voltages u of instant k (:func:`hold_voltages`) and integrate the plant from
    tk to tk1, x advanced in place: its rows of t_out (from j_out) into outs = (Y, V, TAU,
    LIM, W), the outputs of pk.outputs (row 0's in the first interval).  tol: (rtol, atol,
    h_max, max_steps, state_bound); steps (2,): the accepted and rejected steps so far,
    counted on; scratch: (the interval's times and rows, pk.workspace()), made once by
    :func:`loop_scratch`.  Returns (status, t_stop: tk1 unless it failed, the next j_out);
    NaN rows after a failure."""
    hold_voltages(u, held, Pp, delay, k == 0)
    rtol, atol, h_max, max_steps, state_bound = tol
    Y, V, TAU, LIM, W = outs
    tl, Yl, work = scratch
    n_out = t_out.shape[0]
    first = 0 if k == 0 else j_out
    n = 1
    tl[0] = tk
    while j_out < n_out and t_out[j_out] <= tk1:
        tl[n] = t_out[j_out]
        n += 1
        j_out += 1
    tl[n] = tk1
    Yl[:n + 1] = np.nan
    status, t_stop, na, nr = pk.dp5_loop(
        x, tl[:n + 1], Pp, breaks, coefs, rtol, atol, h_max, max_steps - steps[0] - steps[1],
        state_bound, min(tk1 - tk, h_max), Yl, work)
    steps[0] += na
    steps[1] += nr
    _, _, v, _, _, sw, _, _, dx, _, _ = work
    for s in range(first, j_out):  # with row 0 in the first interval
        r = n - (j_out - first) + s - first
        Y[s] = Yl[r]
        pk.output_row(tl[r], Yl[r], Pp, breaks, coefs, dx, v, sw, V, TAU, LIM, W, s)
    if status != pk.OK:
        for s in range(first, n_out):
            Y[s] = np.nan
        return status, t_stop, j_out
    return status, tk1, j_out


@jit
def loop_scratch(t_out, T, n_samples):
    """:func:`interval`'s scratch for a loop of n_samples periods T over t_out: its times and
    rows, room for the most an interval holds (servo.rows_per_interval), and the integrator's
    workspace."""
    rows = rows_per_interval(t_out, t_out[0], T, n_samples)
    return np.empty(rows), np.empty((rows, pk.NX)), pk.workspace()


@jit
def loop_start(x0, t_out, P, cfg, breaks, coefs, y_old, Y):
    """What a sampled loop on a plant sets up before its first instant: (x, a copy of x0; the
    number of instants; the accepted and rejected steps, 0; :func:`interval`'s scratch), with
    y_old the encoders' first readings and Y[0] = x0."""
    T = cfg[C_T]
    n_samples = samples(t_out[0], t_out[t_out.shape[0] - 1], T)
    x = x0.copy()
    first_readings(t_out[0], x, P, cfg, breaks, coefs, y_old)
    Y[0] = x
    return x, n_samples, np.zeros(2, dtype=np.int64), loop_scratch(t_out, T, n_samples)


@jit_inline
def instant(t_out, T, k, n_samples):
    """Instant k's interval (t_k, t_k+1) over t_out, the last one ending at t_out's end."""
    t0, t_end = t_out[0], t_out[t_out.shape[0] - 1]
    return t0 + k * T, t_end if k == n_samples - 1 else t0 + (k + 1) * T


def output_arrays(n: int):
    """(Y, (V, TAU, LIM, W)) of a sampled loop's n output rows."""
    return np.empty((n, pk.NX)), tuple(np.zeros((n, 4)) for _ in range(4))


@jit
def sampled_loop(x0, t_out, P, Pp, breaks, coefs, cfg, rtol, atol, h_max, max_steps,
                 state_bound, Y, V, TAU, LIM, W):
    """Integrate the sampled loop over t_out (t_out[0]: the first instant): states into Y,
    per row the outputs of pk.outputs (held voltage, forces, limit flag, motor speeds) of the
    interval that ends at or contains it.  Returns (status, t_stop, x_stop, n_acc, n_rej)."""
    T = cfg[C_T]
    tol, outs = (rtol, atol, h_max, max_steps, state_bound), (Y, V, TAU, LIM, W)
    z, y_old, u, held = np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4)
    Pc, rv, M, i_ff = P.copy(), np.zeros((3, 4)), np.zeros((4, 4)), np.zeros(4)
    rv_law = np.zeros((2, 4))
    ff = cfg[C_FF:C_FF + NFF]
    x, n_samples, steps, scratch = loop_start(x0, t_out, P, cfg, breaks, coefs, y_old, Y)
    j_out, status, t_stop = 1, pk.OK, t_out[t_out.shape[0] - 1]
    for k in range(n_samples):
        tk, tk1 = instant(t_out, T, k, n_samples)
        if ff[F_MODE] == FF_NONE:
            law(tk, x, P, cfg, breaks, coefs, y_old, z, u, rv_law)
        else:  # computed torque: the PD's feed-forward voltage of this instant
            feedforward_voltages(tk, P, Pc, ff, breaks, coefs, rv, M, i_ff)
            law(tk, x, Pc, cfg, breaks, coefs, y_old, z, u, rv_law)
        status, t_stop, j_out = interval(x, u, held, k, tk, tk1, cfg[C_DELAY], t_out, j_out,
                                         Pp, breaks, coefs, tol, steps, outs, scratch)
        if status != pk.OK:
            break
    return status, t_stop, x, steps[0], steps[1]


def integrate_sampled(robot, x0, P, run, breaks, coefs, state_bound):
    """Run :func:`sampled_loop` for plant_run: (Y, (V, TAU, LIM, W), status, t_stop, x_stop,
    n_acc, n_rej)."""
    Y, outs = output_arrays(len(run.t))
    status, t_stop, x_stop, n_acc, n_rej = sampled_loop(
        x0, run.t, P, plant_parameters(P), breaks, coefs, loop_config(robot, P), run.rtol,
        run.atol, run.h_max, run.max_steps, state_bound, Y, *outs)
    return Y, outs, status, t_stop, x_stop, n_acc, n_rej
