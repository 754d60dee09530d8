"""The cascade on a real plant (docs/control.md "On a real plant"): per driven drive a P position
loop and a PI velocity loop at ``sample_rate``, a PI current loop at ``current_sample_rate``,
driving the plant kernel (sim/plant_kernel.py) as the sampled PD of sim/plant_servo.py does.

At each slow instant a drive reads its motor encoder referred to its joint (plant_servo.encoder:
the motor side of a flexible gear, the spline's screw with its coupling; quantized with
``encoder_counts``, its speed then by backward difference) and computes its current command
(servo.cascade_current_command: velocity and acceleration feed-forward, the holding current,
clamped at the drive's current limit, one slow sample later with ``delay``).  At each fast
instant the current PI (servo.cascade_voltage, back-EMF feed-forward Ke k y') turns the command
into a voltage, clamped at +-Vs, held until the next fast instant (one later with ``delay``).

The acceleration feed-forward is the reference's acceleration through each drive's inertia at
the reference (the bodies' M_jj(r) plus the rotors', gears taken rigid), plus the motor's own
friction at the reference's motor speed, turned into motor torques by G^-T (the spline's screw
and spline motors share theta4's torque); under computed torque the plant's whole inverse
dynamics takes its place (plant_servo.feedforward_currents).  The tuning rule's gains come from
the plant's inertias, a flexible drive's velocity bandwidth capped at its link's anti-resonance.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from . import plant_kernel as pk
from .plant_servo import (C_DELAY, C_ENC, C_FF, F_IHOLD, NFF, drive_reference, encoder,
                          encoder_steps, feedforward_block, feedforward_currents, instant,
                          interval, loop_start, rigid_rotor_inertia)
from .servo import (G_CURI, G_CUR, G_ILIM, G_POS, G_STRIDE, G_VEL, G_VELI,
                    cascade_current_command, cascade_voltage, delayed, quantize)
from ..common.jit import jit
from ..model import rigid4
from ..model.controller_file import (POSITION_PER_VELOCITY, CascadeGains,
                                     default_cascade_gains)

# cfg: C_T, C_DELAY, C_ENC and the feed-forward block C_FF as plant_servo's (its blocks read
# them), then the cascade's
C_T = 0  # the current loop's period (s)
C_TSLOW, C_NFAST = C_FF + NFF, C_FF + NFF + 1  # the slow period (s), fast instants per slow one
C_GAIN = C_NFAST + 1  # per drive the gains G_POS..G_ILIM of servo.py
NCFG = C_GAIN + 4 * G_STRIDE
# mem per drive: velocity and current integrals, the current command in effect and pending,
# the encoder's reading and speed at the last slow instant; then the started flag
M_ZV, M_ZI, M_IC, M_ICN, M_Y, M_YD = (4 * m for m in range(6))
M_STARTED = 24
NMEM = M_STARTED + 1
ANTIRESONANCE_SHARE = 1.0  # a flexible drive's velocity bandwidth: at most this x sqrt(K / J)
RULE_POSES = 8  # theta4 values the tuning rule's largest inertia is taken over (payload offset)


def drive_gains(robot, P) -> np.ndarray:
    """(4, G_STRIDE): the cascade's gains per drive; drives 1..3 the file's where it gives
    them, else (and drive 4 always) the tuning rule's on the plant's largest inertia.  The
    current limit: the drive's ``current_limit`` where the file gives one (lowered to the
    cascade's ``current_limit`` if that is given too), else the cascade's (default Vs / R)."""
    servo = robot.controller.servo
    drives = rigid4.all_drives(robot)
    on = [j for j, d in enumerate(drives) if d is not None]
    G = P[pk.P_G:pk.P_G + 16].reshape(4, 4)
    # each drive with its gear k of the plant (the spline's screw: n3 2 pi / lead)
    equivalent = [SimpleNamespace(L=d.L, R=d.R, Vs=d.Vs, KT=d.KT, Ke=d.Ke, B=d.B, k=G[j, j],
                                  efficiency=d.efficiency) for j, d in enumerate(drives)
                  if d is not None]
    most = largest_inertia(P)  # (8 poses of the mass matrix: once)
    rule = default_cascade_gains(equivalent, most[on], servo.sample_rate,
                                 servo.current_sample_rate)
    gains = np.zeros((4, G_STRIDE))
    gains[on] = np.column_stack([np.full(len(on), rule.position[0]), rule.velocity,
                                 rule.velocity_integral, rule.current, rule.current_integral,
                                 rule.current_limit])
    below_antiresonance(P, gains, most)
    own = servo.cascade
    for col, name in enumerate(CascadeGains.__dataclass_fields__):  # G_POS .. G_ILIM
        given = getattr(own, name)
        if given is not None:
            gains[:3, col] = given
    for j in on:
        plant_limit = robot.plant.extras[j].current_limit
        if plant_limit is not None:
            mine = own.current_limit[j] if own.current_limit and j < 3 else math.inf
            gains[j, G_ILIM] = min(plant_limit, mine)
    return gains


def below_antiresonance(P, gains, most) -> None:
    """The rule's velocity bandwidth wv of a flexible drive lowered to ANTIRESONANCE_SHARE of
    its link's anti-resonance sqrt(K / J_link) (the motor held, the link rings on the gear;
    most: :func:`largest_inertia`):
    a motor-side loop faster than that pins the motor and leaves the link's mode undamped.
    Kp and Kv scale with wv, Kvi with wv^2 (controller_file.default_cascade_gains)."""
    motor_side = np.diag(P[pk.P_MR:pk.P_MR + 64].reshape(8, 8))[4:]
    link = most - motor_side
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        if P[o + pk.D_ON] == 0.0 or P[o + pk.D_FLEX] == 0.0:
            continue
        wv = gains[j, G_POS] / POSITION_PER_VELOCITY
        scale = min(1.0, ANTIRESONANCE_SHARE * math.sqrt(P[o + pk.D_STIFF] / link[j]) / wv)
        gains[j, G_POS] *= scale
        gains[j, G_VEL] *= scale
        gains[j, G_VELI] *= scale ** 2


def largest_inertia(P) -> np.ndarray:
    """(4,): each joint's largest inertia, rotors included: the arm stretched (q2 = 0), over
    theta4 (an offset payload turns with it)."""
    M, b = np.zeros((4, 4)), np.zeros(4)
    most = np.zeros(4)
    for q4 in np.linspace(0.0, 2.0 * math.pi, RULE_POSES, endpoint=False):
        rigid4.body_mass_bias(np.array([0.0, 0.0, 0.0, q4]), np.zeros(4),
                              P[pk.P_C:pk.P_C + rigid4.NC], M, b)
        most = np.maximum(most, np.diag(M))
    return most + np.diag(rigid_rotor_inertia(P))


def loop_config(robot, P) -> np.ndarray:
    """cfg of :func:`cascade_loop`."""
    s = robot.controller.servo
    cfg = np.zeros(NCFG)
    cfg[C_T] = 1.0 / s.current_sample_rate
    cfg[C_TSLOW] = 1.0 / s.sample_rate
    cfg[C_NFAST] = s.current_per_sample
    cfg[C_DELAY] = 1.0 if s.delay else 0.0
    cfg[C_ENC:C_ENC + 4] = encoder_steps(s, P)
    cfg[C_FF:C_FF + NFF] = feedforward_block(robot, P)
    cfg[C_GAIN:NCFG] = drive_gains(robot, P).ravel()
    return cfg


@jit
def read_encoders(t, x, P, cfg, breaks, coefs, rv, mem):
    """The references rv (3, 4) at t and each driven drive's encoder reading and speed into
    mem (quantized, the speed by backward difference over the slow period)."""
    kp, tau, hold = pk.ref_piece(t, breaks)
    for j in range(4):
        rv[0, j], rv[1, j], rv[2, j] = pk.ref_joint3(coefs, kp, tau, hold, j)
    for j in range(4):
        if P[pk.P_DRIVE + j * pk.P_STRIDE + pk.D_ON] == 0.0:
            continue
        y, yd = encoder(P, x, rv[:2, 3], j)
        step = cfg[C_ENC + j]
        if step != 0.0:
            y = quantize(y, step)
            yd = (y - mem[M_Y + j]) / cfg[C_TSLOW]
        mem[M_Y + j], mem[M_YD + j] = y, yd


@jit
def current_commands(t, x, P, cfg, breaks, coefs, mem, M, rv, i_ff):
    """Position P and velocity PI of every driven drive at a slow instant: the current
    commands (in effect and pending, with ``delay``) into mem."""
    read_encoders(t, x, P, cfg, breaks, coefs, rv, mem)
    feedforward_currents(P, cfg[C_FF:C_FF + NFF], rv, M, i_ff)
    f_thrust = pk.thrust_at(x, P)
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        if P[o + pk.D_ON] == 0.0:
            continue
        g = C_GAIN + j * G_STRIDE
        r, rd = drive_reference(P, rv, j)
        i_hold = cfg[C_FF + F_IHOLD + j]  # gravity / the known force, as the PD's
        if j == 2 and P[pk.P_FFT] != 0.0:
            i_hold -= P[o + pk.D_RFF] * f_thrust / P[o + pk.D_R]
        ic, mem[M_ZV + j] = cascade_current_command(
            cfg[g + G_POS], cfg[g + G_VEL], cfg[g + G_VELI], cfg[g + G_ILIM], cfg[C_TSLOW],
            r - mem[M_Y + j], rd, mem[M_YD + j], mem[M_ZV + j], i_ff[j], i_hold)
        mem[M_IC + j], mem[M_ICN + j] = delayed(ic, mem[M_ICN + j], cfg[C_DELAY],
                                                mem[M_STARTED])


@jit
def voltages(x, P, cfg, mem, u):
    """The current PI of every driven drive at a fast instant, its voltage into u (+-Vs)."""
    for j in range(4):
        o = pk.P_DRIVE + j * pk.P_STRIDE
        if P[o + pk.D_ON] == 0.0:
            u[j] = 0.0
            continue
        g = C_GAIN + j * G_STRIDE
        emf = P[o + pk.D_KE] * P[pk.P_G + 5 * j] * mem[M_YD + j]
        u[j], mem[M_ZI + j] = cascade_voltage(
            cfg[g + G_CUR], cfg[g + G_CURI], P[o + pk.D_VS], cfg[C_T],
            mem[M_IC + j] - x[pk.X_I + j], mem[M_ZI + j], emf)


@jit
def cascade_loop(x0, t_out, P, Pp, breaks, coefs, cfg, rtol, atol, h_max, max_steps,
                 state_bound, mem, Y, V, TAU, LIM, W):
    """Integrate the cascade's sampled loop over t_out (t_out[0]: the first instant), as
    plant_servo.sampled_loop does with the PD, the interval being the current loop's period;
    mem (NMEM,): the loops' memory, left as at the end.  Returns plant_servo's tuple."""
    T = cfg[C_T]
    n_fast = int(cfg[C_NFAST])
    tol, outs = (rtol, atol, h_max, max_steps, state_bound), (Y, V, TAU, LIM, W)
    u, held, i_ff, rv, M = np.zeros(4), np.zeros(4), np.zeros(4), np.zeros((3, 4)), \
        np.zeros((4, 4))
    x, n_samples, steps, scratch = loop_start(x0, t_out, P, cfg, breaks, coefs,
                                              mem[M_Y:M_Y + 4], Y)
    j_out, status, t_stop = 1, pk.OK, t_out[t_out.shape[0] - 1]
    for k in range(n_samples):
        tk, tk1 = instant(t_out, T, k, n_samples)
        if k % n_fast == 0:
            current_commands(tk, x, P, cfg, breaks, coefs, mem, M, rv, i_ff)
        voltages(x, P, cfg, mem, u)
        mem[M_STARTED] = 1.0
        status, t_stop, j_out = interval(x, u, held, k, tk, tk1, cfg[C_DELAY], t_out, j_out,
                                         Pp, breaks, coefs, tol, steps, outs, scratch)
        if status != pk.OK:
            break
    return status, t_stop, x, steps[0], steps[1]


def integrate_cascade(robot, x0, P, run, breaks, coefs, state_bound, mem=None):
    """Run :func:`cascade_loop` for plant_run (plant_servo.integrate_sampled's tuple); mem
    (NMEM,), when given, receives the loops' memory at the end."""
    from .plant_servo import output_arrays, plant_parameters

    Y, outs = output_arrays(len(run.t))
    mem = np.zeros(NMEM) if mem is None else mem
    status, t_stop, x_stop, n_acc, n_rej = cascade_loop(
        x0, run.t, P, plant_parameters(P), breaks, coefs, loop_config(robot, P), run.rtol,
        run.atol, run.h_max, run.max_steps, state_bound, mem, Y, *outs)
    return Y, outs, status, t_stop, x_stop, n_acc, n_rej
