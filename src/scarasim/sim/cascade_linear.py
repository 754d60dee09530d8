"""The cascade (sim/servo.py) linearized at a rest pose, its loops taken in continuous time.

Per drive j, the laws of :func:`servo.cascade_current_command` and :func:`servo.cascade_voltage`
without their clamps and feed-forwards of the reference's acceleration (which do not act on the
loop), with c, d, e as in :mod:`.linearize`::

    e_w  = Kp (r - q) + r' - q'              (position P, velocity feed-forward)
    i_c  = Kv e_w + Kvi z_v,   z_v' = e_w      (velocity PI)
    L i' = Kc (i_c - i) + Kci z_i - R i,   z_i' = i_c - i
                                             (current PI; its back-EMF feed-forward e q'
                                              cancels the motor's back EMF)

State ``[q | q' | i | z_v | z_i]`` (15).  The open loop of joint j's position loop is
``Kp_j G(s)`` with G from a velocity command added to e_w of joint j to q_j, every other loop
closed.  In this continuous model sampling can enter only as a delay on that outer loop.

:func:`sampled_matrices` is the cascade as sim/servo.py samples it, exact at the sample
instants (saturation inactive): the plant held at each current-loop instant (zero-order hold,
``c2d`` of x' = A x + B v over T_c), the current PI every T_c with the back-EMF feed-forward of
the speed measured at the last position-loop instant, the position P and velocity PI every
T_s = n T_c, the integrals summed by the rectangle rule (the integral before its update acts),
each loop's output one of its own samples late with ``delay``, and the speed by backward
difference of the positions with an encoder (its quantization left out: it is not linear).
Composing one position-loop sample and n current-loop samples gives a linear time-invariant
system at T_s (the multi-rate loop "lifted"): X_{k+1} = Phi X_k + G_r r_k + G_u u_k, y = q.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.controller_file import cascade_gains
from ..model.dynamics import mass_matrix
from . import kernel as K


def _drive_columns(robot):
    """Per drive (3,): force per amp c, viscous d, back-EMF e, R, L (kernel.pack's numbers)."""
    P = K.pack(robot)
    col = lambda idx: np.array([P[K.P_DRIVE + j * K.P_STRIDE + idx] for j in range(3)])  # noqa
    return (col(K.D_KETAKT), col(K.D_BK2), col(K.D_KEK), col(K.D_R), col(K.D_L))


def _gain_columns(robot):
    """The cascade's gains per drive (3,): position, velocity PI, current PI."""
    g = cascade_gains(robot)
    return tuple(np.asarray(x, dtype=float) for x in (
        g.position, g.velocity, g.velocity_integral, g.current, g.current_integral))


def _rigid_rows(A, robot, q0, c, damp) -> None:
    """q' = q'; q'' = M(q0)^-1 (c i - d q') into rows 0..5 of A (state q, q', i first)."""
    Minv = np.linalg.inv(mass_matrix(robot, np.r_[np.asarray(q0, dtype=float)[:3], 0.0]))
    A[0:3, 3:6] = np.eye(3)
    A[3:6, 3:6] = -Minv * damp  # column j scaled by d_j
    A[3:6, 6:9] = Minv * c


def cascade_matrices(robot, q0):
    """(A, B, Bd) of the closed cascade at rest pose q0 (3 joints): x' = A x + B r + Bd r'."""
    c, damp, _, R, L = _drive_columns(robot)
    kp, kv, kvi, kc, kci = _gain_columns(robot)
    A = np.zeros((15, 15))
    B = np.zeros((15, 3))
    Bd = np.zeros((15, 3))
    q, w, i, zv, zi = (slice(3 * k, 3 * k + 3) for k in range(5))
    D = np.diag
    _rigid_rows(A, robot, q0, c, damp)
    # e_w = kp (r - q) + (r' - q'): its three places (the current, z_v and z_i rows)
    for rows, gain in ((i, kc * kv / L), (zv, np.ones(3)), (zi, kv)):
        A[rows, q] = D(-gain * kp)
        A[rows, w] = D(-gain)
        B[rows, :] = D(gain * kp)
        Bd[rows, :] = D(gain)
    A[i, i] = D(-(kc + R) / L)
    A[i, zv] = D(kc * kvi / L)
    A[i, zi] = D(kci / L)
    A[zi, i] = -np.eye(3)
    A[zi, zv] = D(kvi)
    return A, B, Bd


STATE_NAMES = tuple(f"{n}{j}" for n in ("q", "qd", "i", "zv", "zi") for j in (1, 2, 3))


def velocity_plant(robot, q0, j: int):
    """(A, b, c) of joint j's position loop opened: velocity command -> q_j (j from 0)."""
    A, _, Bd = cascade_matrices(robot, q0)
    A = A.copy()
    for block in (6, 9, 12):  # remove joint j's position term kp_j q_j from its e_w
        A[block + j, j] = 0.0
    c = np.zeros((1, 15))
    c[0, j] = 1.0
    return A, Bd[:, [j]], c


def position_gain(robot, j: int) -> float:
    return float(cascade_gains(robot).position[j])


# ------------------------------------------------------------------ the sampled cascade
# The extended vector one sample step maps linearly: the plant [q, q', i], the integrals, the
# values the loops hold between their instants, and the inputs (reference r, command u).
_X, _ZI, _ZV, _ICH, _QDH, _ICN, _VH, _QP, _R, _U = (slice(a, b) for a, b in (
    (0, 9), (9, 12), (12, 15), (15, 18), (18, 21), (21, 24), (24, 27), (27, 30), (30, 33),
    (33, 36)))
_NE = 36
_STATE_SLICES = {"q": slice(0, 3), "qd": slice(3, 6), "i": slice(6, 9), "zi": _ZI, "zv": _ZV,
                 "icn": _ICN, "vh": _VH, "qp": _QP}


@dataclass(frozen=True)
class SampledCascade:
    """X_{k+1} = Phi X_k + Gr r_k + Gu u_k, q_k = C X_k at the position-loop instants (T_s).
    u: a velocity command added to each joint's velocity error (the position loop's input)."""

    Phi: np.ndarray
    Gr: np.ndarray
    Gu: np.ndarray
    C: np.ndarray
    T: float
    state_names: tuple[str, ...]


def plant_matrices(robot, q0):
    """(A, B) of the plant alone at rest pose q0: x = [q, q', i], input the three voltages."""
    c, damp, emf, R, L = _drive_columns(robot)
    A = np.zeros((9, 9))
    _rigid_rows(A, robot, q0, c, damp)
    A[6:9, 3:6] = np.diag(-emf / L)
    A[6:9, 6:9] = np.diag(-R / L)
    return A, np.vstack([np.zeros((6, 3)), np.diag(1.0 / L)])


def zoh(A, B, T: float):
    """(Ad, Bd) of x' = A x + B u with u held over T: the exponential of [[A, B], [0, 0]] T."""
    from scipy.linalg import expm

    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * T, B * T
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def _position_step(kp, kv, kvi, Ts: float, delay: bool, encoder: bool) -> np.ndarray:
    """The position-loop instant: speed measured, e_w, i_c, z_v updated, values held."""
    S = np.eye(_NE)
    I3 = np.eye(3)
    qd_meas = np.zeros((3, _NE))  # the measured speed as a function of the vector
    if encoder:  # backward difference of the positions read at the last two instants
        qd_meas[:, 0:3] = I3 / Ts
        qd_meas[:, _QP] = -I3 / Ts
    else:
        qd_meas[:, 3:6] = I3
    ew = -qd_meas
    ew[:, 0:3] -= np.diag(kp)
    ew[:, _R] += np.diag(kp)
    ew[:, _U] += I3
    ic = np.diag(kv) @ ew
    ic[:, _ZV] += np.diag(kvi)
    new = [(_ZV, S[_ZV] + Ts * ew), (_QDH, qd_meas)]
    new += [(_ICH, S[_ICN].copy()), (_ICN, ic)] if delay else [(_ICH, ic)]
    if encoder:
        new.append((_QP, S[0:3].copy()))
    out = S.copy()
    for rows, value in new:  # every new value from the old vector
        out[rows] = value
    return out


def _current_step(Ad, Bd, emf, kc, kci, Tc: float, delay: bool) -> np.ndarray:
    """One current-loop sample: the current PI's voltage, z_i updated, the plant held over Tc."""
    F = np.eye(_NE)
    ei = -F[6:9].copy()
    ei[:, _ICH] += np.eye(3)
    v = np.diag(kc) @ ei
    v[:, _ZI] += np.diag(kci)
    v[:, _QDH] += np.diag(emf)
    applied = F[_VH].copy() if delay else v
    out = F.copy()
    out[_X] = Ad @ F[_X] + Bd @ applied
    out[_ZI] = F[_ZI] + Tc * ei
    if delay:
        out[_VH] = v
    return out


def sampled_matrices(robot, q0, *, open_joint: int | None = None) -> SampledCascade:
    """:class:`SampledCascade` of the robot's sampled cascade at rest pose q0; ``open_joint``
    (0..2): that joint's position gain removed (its loop opened at u)."""
    servo = robot.controller.servo
    n = servo.current_per_sample
    Ts = 1.0 / servo.sample_rate
    Tc = Ts / n
    _, _, emf, _, _ = _drive_columns(robot)
    kp, kv, kvi, kc, kci = _gain_columns(robot)
    if open_joint is not None:
        kp = kp.copy()
        kp[open_joint] = 0.0
    encoder = servo.encoder_counts is not None
    Ad, Bd = zoh(*plant_matrices(robot, q0), Tc)
    F = _current_step(Ad, Bd, emf, kc, kci, Tc, servo.delay)
    M = np.linalg.matrix_power(F, n) @ _position_step(kp, kv, kvi, Ts, servo.delay, encoder)
    names = ["q", "qd", "i", "zi", "zv"] + (["icn", "vh"] if servo.delay else []) + (
        ["qp"] if encoder else [])
    keep = np.concatenate([np.arange(_STATE_SLICES[k].start, _STATE_SLICES[k].stop)
                           for k in names])
    Phi = M[np.ix_(keep, keep)]
    C = np.zeros((3, keep.size))
    C[:, 0:3] = np.eye(3)
    return SampledCascade(Phi, M[keep, _R], M[keep, _U], C, Ts,
                          tuple(f"{k}{j}" for k in names for j in (1, 2, 3)))
