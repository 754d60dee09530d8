"""A control law of one's own on a real plant (docs/control.md "On a real plant"): the law
runs sampled, as the robot file's PD does there (sim/plant_servo.py), its voltages clamped at
+-Vs and held over each interval, capped continuously at the amplifier's current limit.

The instants t_k = k T: T from the file's ``sample_rate`` (its ``current_sample_rate`` under a
cascade, ``slow`` then true at every ``current_sample_rate / sample_rate``-th call), else
8 kHz, with the file's ``delay`` and ``encoder_counts``.  At each the law reads, per drive slot
j = 1..4, what the built-in PD reads: the motor encoder referred to its joint (quantized) and
its speed (by backward difference with an encoder; read at the position loop's instants and
held between them), the motor current, and the drive's reference with its speed and
acceleration, mapped to the motor as the PD's are (the spline's coupling compensation).  A
slot without a drive (theta4 kinematic) reads its reference as its position and 0 A; its
voltage is not applied.  The law replaces the file's controller: the feed-forward (gravity,
the drilling thrust's, computed torque's) and any integral are its own to make.

The loop over the instants runs in Python; the plant between them is the compiled interval of
sim/plant_servo.py.  A numba law is called compiled, a Python callable as Python.
"""

from __future__ import annotations

import numpy as np

from . import plant_kernel as pk
from .plant_servo import (C_DELAY, C_ENC, C_T, NCFG, encoder, encoder_steps, instant,
                          interval, loop_start, mapped_to_motor, output_arrays,
                          plant_parameters)
from .servo import quantize
from .servo_run import settings_of, user_law
from ..common.errors import InputError
from ..common.jit import jit


def plant_law(controller, params, memory):
    """(law, S, mem) of a user's controller over 4 drive slots (servo_run.user_law): a Python
    callable ``f(t, q, qd, i, (r, rd, rdd))`` returns 4 voltages."""
    return user_law(controller, params, memory, n=4,
                    must="on a robot with plant options it must return four finite voltages, "
                         "one per drive slot (the fourth ignored without [drives.4])")


def loop_config(settings, P) -> np.ndarray:
    """plant_servo's cfg for a user's law: its call period, delay and encoder steps (no
    feed-forward: the law makes its own)."""
    cfg = np.zeros(NCFG)
    cfg[C_T] = 1.0 / (settings.sample_rate if settings.cascade is None else
                      settings.current_sample_rate)
    cfg[C_DELAY] = 1.0 if settings.delay else 0.0
    cfg[C_ENC:C_ENC + 4] = encoder_steps(settings, P)
    return cfg


@jit
def read_inputs(t, x, P, cfg, breaks, coefs, slow, t_slow, y_old, qd_held, q, qd, i, r, rd,
                rdd, rv):
    """The law's inputs at instant t (the module's docstring) into q, qd, i, r, rd, rdd (4,):
    the positions at every call, the speeds at a slow instant (an encoder's by backward
    difference over t_slow, from y_old, its reading at the last one), held in qd_held between
    them, as the paper loop's servo.measure does; rv (3, 4): scratch."""
    kp, tau, hold = pk.ref_piece(t, breaks)
    for j in range(4):
        rv[0, j], rv[1, j], rv[2, j] = pk.ref_joint3(coefs, kp, tau, hold, j)
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        if P[o + pk.D_ON] == 0.0:
            q[j], qd[j], i[j] = rv[0, j], rv[1, j], 0.0
            r[j], rd[j], rdd[j] = rv[0, j], rv[1, j], rv[2, j]
            continue
        y, yd = encoder(P, x, rv[:2, 3], j)
        step = cfg[C_ENC + j]
        if step != 0.0:
            y = quantize(y, step)
        if slow:
            if step != 0.0:
                yd = (y - y_old[j]) / t_slow
                y_old[j] = y
            qd_held[j] = yd
        q[j], qd[j], i[j] = y, qd_held[j], x[pk.X_I + j]
        r[j], rd[j], rdd[j] = (mapped_to_motor(P, rv, 0, j), mapped_to_motor(P, rv, 1, j),
                               mapped_to_motor(P, rv, 2, j))


@jit
def apply_voltages(P, v, u) -> bool:
    """The law's voltages v clamped at +-Vs into u (0 for a slot without a drive), v zeroed
    for the next call; False (u as it was) if a driven slot's voltage is not finite."""
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        if P[o + pk.D_ON] != 0.0 and not np.isfinite(v[j]):
            return False
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        u[j] = min(max(v[j], -P[o + pk.D_VS]), P[o + pk.D_VS]) if P[o + pk.D_ON] != 0.0 else 0.0
        v[j] = 0.0
    return True


def integrate_user_law(robot, x0, P, run, breaks, coefs, state_bound, law, S, mem):
    """Run the sampled loop with ``law`` (:func:`plant_law`'s, its parameters S and memory
    mem) for plant_run: plant_servo.integrate_sampled's tuple."""
    t_out = run.t
    settings = settings_of(robot)
    n_fast = 1 if settings.cascade is None else settings.current_per_sample
    cfg = loop_config(settings, P)
    Pp = plant_parameters(P)
    T = cfg[C_T]
    Y, outs = output_arrays(len(t_out))
    tol = (run.rtol, run.atol, run.h_max, run.max_steps, state_bound)
    q, qd, i, r, rd, rdd, v, u, held, y_old, qd_held = (np.zeros(4) for _ in range(11))
    rv = np.zeros((3, 4))
    x, n_samples, steps, scratch = loop_start(x0, t_out, P, cfg, breaks, coefs, y_old, Y)
    rows, delay, t_slow = (Y, *outs), float(cfg[C_DELAY]), n_fast * T
    j_out, status, t_stop = 1, pk.OK, float(t_out[-1])
    for k in range(n_samples):
        tk, tk1 = instant(t_out, T, k, n_samples)
        slow = k % n_fast == 0
        read_inputs(tk, x, P, cfg, breaks, coefs, slow, t_slow, y_old, qd_held, q, qd, i, r,
                    rd, rdd, rv)
        law(tk, slow, q, qd, i, r, rd, rdd, S, mem, v)
        if not apply_voltages(P, v, u):
            raise InputError(f"controller wrote voltages {v!r} at t = {tk:.6g} s; they must "
                             "be finite")
        status, t_stop, j_out = interval(x, u, held, k, tk, tk1, delay, t_out, j_out, Pp,
                                         breaks, coefs, tol, steps, rows, scratch)
        if status != pk.OK:
            break
    return Y, outs, int(status), float(t_stop), x, int(steps[0]), int(steps[1])
