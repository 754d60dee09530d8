"""Sampled (digital) control on top of the compiled plant: PD/PID, the cascade, computed torque.

Between two sample instants the controller's voltages are held (zero-order hold), so the plant
is the kernel's right-hand side with its PD gains at zero, whose voltage is then
clamp(P[D_VFF], +-Vs) (kernel.control, kernel.drive).  :func:`sampled_loop` walks the sample
instants in compiled code: it measures (encoder quantization, velocity by backward difference),
calls the control law, holds its clamped voltages (one sample later with ``delay``) and
integrates the plant from one instant to the next, so that no integrator step crosses an
instant: an interval short against L/R by the explicit step of sim/held.py, a longer one by
``kernel.integrate_into`` (RODAS4); output times inside an interval come from the dense output.

A control law is a compiled function (numba ``@njit``) of the signature of :data:`LAW_DOC`; the
built-in :func:`builtin_law` (PD/PID or cascade, with the inverse-dynamics feed-forward) is one.
"""

from __future__ import annotations

import math

import numpy as np

from . import kernel
from .held import EXPLICIT_SPAN_TAUS, electrical_time, held_rhs, held_span, new_voltages
from ..common.jit import jit as _jit, jit_borrowing as _jit_borrowing, jit_counting
from ..common.jit import jit_inline as _jit_inline
from ..model.fastkin import sincos

LAW_DOC = """law(t, slow, q, qd, i, r, rd, rdd, S, mem, v) -> None, writing v (3,), V.
t: the sample instant (s); slow: True at the position/velocity loops' instants (every
current-loop sample is a call); q, qd, i: measured joints (rad, rad, m), their speeds and the
motor currents (3,); r, rd, rdd: the reference and its first two derivatives (3,); S: the law's
parameters (float64 array, read-only); mem: its memory (float64 array, kept between calls)."""

# cfg: what the loop itself needs
C_T, C_NFAST, C_DELAY, C_ENC = 0, 1, 2, 3  # fast period s, fast samples per slow, delay, steps
NCFG = 6
# S of builtin_law: header, the robot's P, the model's P (computed torque), gains per drive
S_MODE, S_FF, S_TSLOW, S_TFAST, S_DELAY = range(5)
S_P = 8
S_PM = S_P + kernel.NP
S_G = S_PM + kernel.NP
G_POS, G_VEL, G_VELI, G_CUR, G_CURI, G_ILIM = range(6)
G_STRIDE = 6
NS = S_G + 3 * G_STRIDE
MODE_PD, MODE_CASCADE = 0.0, 1.0
FF_NONE, FF_ACCELERATION, FF_INVERSE_DYNAMICS = 0.0, 1.0, 2.0
# mem of builtin_law per drive: PID integral, velocity and current integrals, held and next
# current command; then the model's forces (3, scratch) and a flag
M_Z, M_ZV, M_ZI, M_IC, M_ICN = range(5)
M_STRIDE = 5
M_TAU = 3 * M_STRIDE
M_STARTED = M_TAU + 3  # 0 before the first call
NMEM = M_STARTED + 1


@_jit_inline
def clamp(u, lim):
    return min(max(u, -lim), lim)


@_jit_inline
def reference_at(t, breaks, coefs, r, rd, rdd):
    """r, rd, rdd (3,) of the reference at t."""
    k, tau, hold = kernel.ref_piece(t, breaks)
    for j in range(3):
        r[j], rd[j] = kernel.ref_joint(coefs, k, tau, hold, j)
        rdd[j] = kernel.ref_acc(coefs, k, tau, hold, j)


@_jit
def model_forces(P, r, rd, rdd, tau):
    """tau = M(r) rdd + bias(r, rd) of the model whose coefficients P holds (dynamics.py)."""
    s2, c2 = sincos(r[1])
    h = P[kernel.P_H]
    m11 = P[kernel.P_M11_0] + P[kernel.P_M11_C] * c2
    m12 = P[kernel.P_M12_0] + h * c2
    m13 = P[kernel.P_M13]
    tau[0] = m11 * rdd[0] + m12 * rdd[1] + m13 * rdd[2] - 2.0 * h * s2 * rd[0] * rd[1] \
        - h * s2 * rd[1] * rd[1]
    tau[1] = m12 * rdd[0] + P[kernel.P_M22] * rdd[1] + m13 * rdd[2] + h * s2 * rd[0] * rd[0]
    tau[2] = m13 * (rdd[0] + rdd[1]) + P[kernel.P_M33] * rdd[2] - P[kernel.P_G3]


@_jit_inline
def feedforward_current(mode, model_force, inertia, rdd, rd, friction, force_per_amp):
    """The current command's feed-forward of a drive (A): the model's force (computed torque)
    or the acceleration through the diagonal inertia, plus friction, over k eta KT.

    The law's blocks with branches take scalars only: one handed an array keeps its reference
    counting in the compiled loop (a third of the law's cost)."""
    if mode == FF_NONE:
        return 0.0
    force = model_force if mode == FF_INVERSE_DYNAMICS else inertia * rdd
    return (force + friction * rd) / force_per_amp


@_jit_borrowing  # (its arrays are the loop's: no reference counting, 1/5 of the cost)
def builtin_law(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
    """PD/PID or the cascade, each with its feed-forward; :data:`LAW_DOC` for the arguments."""
    if S[S_FF] == FF_INVERSE_DYNAMICS:  # (the only view made)
        model_forces(S[S_PM:S_G], r, rd, rdd, mem[M_TAU:M_TAU + 3])
    c2 = sincos(r[1])[1] if S[S_FF] == FF_ACCELERATION else 0.0
    for j in range(3):
        o = S_PM + kernel.P_DRIVE + j * kernel.P_STRIDE
        if j == 0:  # the model's diagonal inertia
            inertia = S[S_PM + kernel.P_M11_0] + S[S_PM + kernel.P_M11_C] * c2
        else:
            inertia = S[S_PM + kernel.P_M22] if j == 1 else S[S_PM + kernel.P_M33]
        i_ff = feedforward_current(S[S_FF], mem[M_TAU + j], inertia, rdd[j], rd[j],
                                   S[o + kernel.D_BK2], S[o + kernel.D_KETAKT])
        if S[S_MODE] == MODE_PD:
            if slow:  # (the PD has no faster loop)
                v[j], mem[j * M_STRIDE + M_Z] = pd_voltage(S, j, q, qd, r, rd,
                                                           mem[j * M_STRIDE + M_Z], i_ff)
            continue
        # the cascade, its array reads and writes here (the blocks take scalars)
        g, m, o = S_G + j * G_STRIDE, j * M_STRIDE, S_P + kernel.P_DRIVE + j * kernel.P_STRIDE
        if slow:
            i_hold = S[o + kernel.D_VFF] / S[o + kernel.D_R]  # gravity / known force ff
            ic, mem[m + M_ZV] = cascade_current_command(
                S[g + G_POS], S[g + G_VEL], S[g + G_VELI], S[g + G_ILIM], S[S_TSLOW],
                r[j] - q[j], rd[j], qd[j], mem[m + M_ZV], i_ff, i_hold)
            mem[m + M_IC], mem[m + M_ICN] = delayed(ic, mem[m + M_ICN], S[S_DELAY],
                                                    mem[M_STARTED])
        v[j], mem[m + M_ZI] = cascade_voltage(
            S[g + G_CUR], S[g + G_CURI], S[o + kernel.D_VS], S[S_TFAST], mem[m + M_IC] - i[j],
            mem[m + M_ZI], S[o + kernel.D_KEK] * qd[j])
    mem[M_STARTED] = 1.0


@_jit_inline
def pd_voltage(S, j, q, qd, r, rd, z, i_ff):
    """(V, the integral after the sample) of kernel.control's PD/PID with its feed-forward at
    one instant, the integral summed by the rectangle rule; plus the model motor's R i_ff +
    back EMF under computed torque.  Every array is read before the first branch (an array
    still in use after one costs its reference counting)."""
    o = kernel.P_DRIVE + j * kernel.P_STRIDE
    pr, pm = S_P + o, S_PM + o  # the robot's and the model's drive j
    e, ed = r[j] - q[j], rd[j] - qd[j]
    kp, kd, ki = S[pr + kernel.D_KP], S[pr + kernel.D_KD], S[pr + kernel.D_KI]
    vs, aw, kb = S[pr + kernel.D_VS], S[pr + kernel.D_AW], S[pr + kernel.D_KB]
    v_robot, mode, T = S[pr + kernel.D_VFF], S[S_FF], S[S_TSLOW]
    r_iff, emf = S[pm + kernel.D_R] * i_ff, S[pm + kernel.D_KEK] * rd[j]
    thrust_ff, per_newton = (j == 2) * S[S_P + kernel.P_FFT], S[pr + kernel.D_RFF]
    thrust = kernel.thrust_at(S[S_P + kernel.P_SURF], S[S_P + kernel.P_F0],
                              S[S_P + kernel.P_FC], q[2], qd[2])
    v_ff = pd_feedforward(v_robot, mode, r_iff, emf, thrust_ff, per_newton * thrust)
    v, dz, _ = kernel.clamped_law(e, ed, z, v_ff, kp, kd, ki, vs, aw, kb)
    return v, z + dz * T


@_jit_inline
def pd_feedforward(v_ff, mode, r_iff, emf, thrust_ff, thrust_v):
    """The PD's feed-forward voltage: the robot's, plus the model motor's R i_ff + back EMF
    under computed torque, minus the measured thrust's (thrust_ff: 1 on the quill with
    force_feedforward)."""
    if mode == FF_INVERSE_DYNAMICS:
        v_ff += r_iff + emf
    if thrust_ff != 0.0:
        v_ff -= thrust_v
    return v_ff


@_jit_inline
def pi_step(err, z, kp, ki, ff_a, ff_b, limit, T):
    """(output clamped at +-limit, integral after the sample) of a PI controller at one sample,
    with clamping anti-windup: no integrating deeper into the clamp."""
    u = kp * err + ki * z + ff_a + ff_b
    out = clamp(u, limit)
    if out == u or err * u <= 0.0:
        z += err * T
    return out, z


@_jit_inline
def delayed(command, pending, delay, started):
    """(the command in effect now, the one pending for the next sample): with the one-sample
    delay the previous one, except at the first sample (the drive ran before t0)."""
    if delay == 0.0:
        return command, pending
    return (pending if started != 0.0 else command), command


@_jit_inline
def cascade_current_command(k_pos, k_vel, k_vel_i, i_limit, T, e, rd, qd, z_vel, i_ff, i_hold):
    """Position P and velocity PI of a drive at a slow sample: (its current command, clamped
    at +-i_limit; the velocity integral after the sample); e: the position error."""
    e_vel = k_pos * e + rd - qd
    return pi_step(e_vel, z_vel, k_vel, k_vel_i, i_ff, i_hold, i_limit, T)


@_jit_inline
def cascade_voltage(k_cur, k_cur_i, vs, T, e_cur, z_cur, emf):
    """Current PI of a drive with back-EMF feed-forward: (its voltage, clamped at +-Vs; the
    current integral after the sample); e_cur: the current error."""
    return pi_step(e_cur, z_cur, k_cur, k_cur_i, emf, 0.0, vs, T)


@_jit
def rows_per_interval(t_out, t0, T, n_samples):
    """Most output times in one sample interval, plus its two ends."""
    most = 0
    j = 1
    for k in range(n_samples):
        tk1 = t_out[t_out.shape[0] - 1] if k == n_samples - 1 else t0 + (k + 1) * T
        n = 0
        while j < t_out.shape[0] and t_out[j] <= tk1:
            n += 1
            j += 1
        most = max(most, n)
    return most + 2


@_jit_inline
def quantize(x, step):
    """x read by an encoder of this step (0: exactly): the nearest multiple of the step."""
    return x if step == 0.0 else round(x / step) * step


@_jit_inline
def measure(x, cfg, q, q_slow, qd, slow, t_slow):
    """Measured positions q (quantized at the encoder's step, when it has one) and, at a slow
    instant, the speed qd: backward difference of the positions with an encoder, else exact."""
    for j in range(3):
        step = cfg[C_ENC + j]
        q[j] = quantize(x[j], step)
        if slow:
            if step == 0.0:
                qd[j] = x[3 + j]
            else:
                qd[j] = (q[j] - q_slow[j]) / t_slow
                q_slow[j] = q[j]


def workspace(x0, t_out, cfg):
    """The scratch arrays of :func:`sampled_loop`, which allocates none itself (so it runs
    without reference counting): (x: the state, x0 to start; tl, Yl: an interval's times and
    states; K (7, NX): the explicit step's stages; vec (4, NX): its xs, xn, err_est, f;
    w (7,); buf (9, 3): the measurements, reference, voltages)."""
    t0, T = t_out[0], cfg[C_T]
    n = samples(t0, t_out[t_out.shape[0] - 1], T)
    rows = rows_per_interval(t_out, t0, T, n)
    return (np.array(x0, dtype=float), np.empty(rows), np.empty((rows, kernel.NX)),
            np.zeros((7, kernel.NX)), np.zeros((4, kernel.NX)), np.zeros(7), np.zeros((9, 3)))


@_jit
def samples(t0, t_end, T):
    """The number of sample intervals from t0 to t_end (the last one maybe shorter)."""
    return max(1, int(math.ceil((t_end - t0) / T - 1e-9)))


@jit_counting  # (it allocates, called from the loop without reference counting)
def rodas_span(x, tl, Pp, breaks, coefs, rtol, atol, h_max, max_steps, state_bound, Yl):
    """kernel.integrate_into over the times tl, x advanced in place (it returns a new array,
    which :func:`sampled_loop`, compiled without reference counting, must not receive):
    (status, the time reached, n_accepted, n_rejected)."""
    status, t_stop, x_stop, na, nr = kernel.integrate_into(
        x, tl, Pp, breaks, coefs, rtol, atol, h_max, max_steps, state_bound, Yl)
    for m in range(kernel.NX):
        x[m] = x_stop[m]
    return status, t_stop, na, nr


@_jit_inline
def walk_samples(t_out, Pp, breaks, coefs, cfg, law, S, mem, rtol, atol, h_max, max_steps,
                 state_bound, Y, V, work):
    """Integrate the sampled closed loop over t_out (t_out[0]: the first sample instant).

    Pp: the plant's parameters (kernel.P with the gains at zero: :func:`plant_parameters`);
    cfg (NCFG,): fast period, fast samples per slow sample, delay, encoder steps (3, 0: none);
    work: :func:`workspace`, its x the start, advanced to the end (or where the run stopped).
    Writes the states at t_out into Y and the held voltages into V (row s: the voltage of the
    interval that ends at or contains t_out[s]); returns (status as kernel.integrate_into's,
    the time reached, n_accepted, n_rejected).
    """
    x, tl, Yl, K, vec, w, buf = work
    q, q_slow, qd, r, rd, rdd, v, held, i = buf[0], buf[1], buf[2], buf[3], buf[4], buf[5], \
        buf[6], buf[7], buf[8]
    xs, xn, err_est, f = vec[0], vec[1], vec[2], vec[3]  # held_span's scratch
    slope = K[0]
    n_out = t_out.shape[0]
    T = cfg[C_T]
    n_fast = int(cfg[C_NFAST])
    t0 = t_out[0]
    t_end = t_out[n_out - 1]
    n_samples = samples(t0, t_end, T)
    slope_at_x = False  # K[0] holds the slope at x (FSAL), up to the new voltages
    explicit_span = EXPLICIT_SPAN_TAUS * electrical_time(Pp)
    h = T  # the explicit step's size
    for j in range(3):  # the encoder has read the resting start
        q_slow[j] = quantize(x[j], cfg[C_ENC + j])
    for m in range(kernel.NX):
        Y[0, m] = x[m]
    j_out = 1
    n_acc = 0
    n_rej = 0
    for k in range(n_samples):
        tk = t0 + k * T
        tk1 = t_end if k == n_samples - 1 else t0 + (k + 1) * T
        slow = k % n_fast == 0
        measure(x, cfg, q, q_slow, qd, slow, T * n_fast)
        reference_at(tk, breaks, coefs, r, rd, rdd)
        for j in range(3):
            i[j] = x[6 + j]
        law(tk, slow, q, qd, i, r, rd, rdd, S, mem, v)
        for j in range(3):
            o = kernel.P_DRIVE + j * kernel.P_STRIDE
            vj = clamp(v[j], Pp[o + kernel.D_VS])
            if k == 0 or cfg[C_DELAY] == 0.0:
                held[j] = vj  # (delayed: the first value as if computed just before t0)
            Pp[o + kernel.D_VFF] = held[j]
            if cfg[C_DELAY] != 0.0:
                held[j] = vj
            if k == 0:
                V[0, j] = Pp[o + kernel.D_VFF]
        n = 1
        tl[0] = tk
        first = j_out
        while j_out < n_out and t_out[j_out] <= tk1:
            tl[n] = t_out[j_out]
            n += 1
            j_out += 1
        tl[n] = tk1
        budget = max_steps - n_acc - n_rej
        if tk1 - tk <= explicit_span:  # sim/held.py: a span short against L/R, explicitly
            if slope_at_x:
                new_voltages(x, Pp, slope)
            else:
                held_rhs(x, Pp, slope)
            status, t_stop, h, na, nr = held_span(
                tl, n + 1, x, Pp, rtol, atol, h, h_max, budget, state_bound, K, xs, xn, err_est,
                f, w, Yl)
            slope_at_x = True
        else:  # L-stable: the electrical mode does not bound the step
            status, t_stop, na, nr = rodas_span(x, tl[:n + 1], Pp, breaks, coefs, rtol, atol,
                                                h_max, budget, state_bound, Yl[:n + 1])
            slope_at_x = False
        n_acc += na
        n_rej += nr
        for s in range(first, j_out):
            for m in range(kernel.NX):
                Y[s, m] = Yl[s - first + 1, m]
            for j in range(3):
                V[s, j] = Pp[kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_VFF]
        if status != kernel.OK:
            for s in range(first, n_out):
                Y[s, :] = np.nan
            return status, t_stop, n_acc, n_rej
    return kernel.OK, t_end, n_acc, n_rej


@_jit_borrowing
def builtin_loop(t_out, Pp, breaks, coefs, cfg, S, mem, rtol, atol, h_max, max_steps,
                 state_bound, Y, V, work):
    """:func:`walk_samples` of :func:`builtin_law` without reference counting: its arrays are
    borrowed from the caller and :func:`workspace`, so the loop's blocks and the law's
    arguments cost no atomic operations (docs/control.md "Performance").  The law is not an
    argument: numba keys a function argument's type by its address, so a loop taking one
    is compiled again in every process and never found in the disk cache."""
    return walk_samples(t_out, Pp, breaks, coefs, cfg, builtin_law, S, mem, rtol, atol, h_max,
                        max_steps, state_bound, Y, V, work)


def sampled_loop(t_out, Pp, breaks, coefs, cfg, law, S, mem, rtol, atol, h_max, max_steps,
                 state_bound, Y, V, work):
    """:func:`builtin_loop` with the arguments of the other loops (law: builtin_law)."""
    assert law is builtin_law
    return builtin_loop(t_out, Pp, breaks, coefs, cfg, S, mem, rtol, atol, h_max, max_steps,
                        state_bound, Y, V, work)


@jit_counting
def sampled_loop_counted(t_out, Pp, breaks, coefs, cfg, law, S, mem, rtol, atol, h_max,
                         max_steps, state_bound, Y, V, work):
    """:func:`walk_samples` for a user's compiled law, which may allocate arrays: numba
    compiles a law with its caller's reference counting, and an allocation needs it."""
    return walk_samples(t_out, Pp, breaks, coefs, cfg, law, S, mem, rtol, atol, h_max,
                        max_steps, state_bound, Y, V, work)


def is_compiled(law) -> bool:
    """Whether law is a numba-compiled function (a dispatcher)."""
    return hasattr(law, "py_func") and hasattr(law, "signatures")


def loop_for(law):
    """The loop that runs ``law``: :func:`sampled_loop` for the built-in law,
    :func:`sampled_loop_counted` for another compiled one, :func:`walk_samples` run as Python
    for a Python callable (the plant's integration between samples stays compiled)."""
    if law is builtin_law:
        return sampled_loop
    if is_compiled(law):
        return sampled_loop_counted
    return getattr(walk_samples, "py_func", walk_samples)


def plant_parameters(P: np.ndarray) -> np.ndarray:
    """A copy of P whose controller is switched off (gains 0, no thrust feed-forward): its
    voltage is then clamp(P[D_VFF], +-Vs), which the sampled loop sets at each instant."""
    Pp = P.copy()
    for j in range(3):
        o = kernel.P_DRIVE + j * kernel.P_STRIDE
        Pp[o + kernel.D_KP] = Pp[o + kernel.D_KD] = Pp[o + kernel.D_KI] = 0.0
        Pp[o + kernel.D_VFF] = 0.0
    Pp[kernel.P_FFT] = 0.0
    return Pp


def loop_config(servo, drives, fast_rate: float) -> np.ndarray:
    """cfg of :func:`sampled_loop` for ServoSettings ``servo`` (a voltage every 1/fast_rate)."""
    cfg = np.zeros(NCFG)
    cfg[C_T] = 1.0 / fast_rate
    cfg[C_NFAST] = round(fast_rate / servo.sample_rate)
    cfg[C_DELAY] = 1.0 if servo.delay else 0.0
    if servo.encoder_counts is not None:
        for j, d in enumerate(drives):  # one count of the motor, seen at the joint
            cfg[C_ENC + j] = 2.0 * math.pi / (d.k * servo.encoder_counts)
    return cfg
