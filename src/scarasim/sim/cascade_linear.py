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
closed.  Sampling enters only as the delay that loop_analysis puts on that outer loop: the
inner loops are treated as continuous, good while their bandwidths stay well below the rates.
"""

from __future__ import annotations

import numpy as np

from ..model.controller_file import cascade_gains
from ..model.dynamics import mass_matrix
from . import kernel as K


def cascade_matrices(robot, q0):
    """(A, B, Bd) of the closed cascade at rest pose q0 (3 joints): x' = A x + B r + Bd r'."""
    g = cascade_gains(robot)
    P = K.pack(robot)
    col = lambda idx: np.array([P[K.P_DRIVE + j * K.P_STRIDE + idx] for j in range(3)])  # noqa
    c, damp, R, L = col(K.D_KETAKT), col(K.D_BK2), col(K.D_R), col(K.D_L)
    kp, kv, kvi = (np.asarray(x, dtype=float) for x in (g.position, g.velocity,
                                                         g.velocity_integral))
    kc, kci = np.asarray(g.current, dtype=float), np.asarray(g.current_integral, dtype=float)
    Minv = np.linalg.inv(mass_matrix(robot, np.r_[np.asarray(q0, dtype=float)[:3], 0.0]))
    A = np.zeros((15, 15))
    B = np.zeros((15, 3))
    Bd = np.zeros((15, 3))
    q, w, i, zv, zi = (slice(3 * k, 3 * k + 3) for k in range(5))
    D = np.diag
    A[q, w] = np.eye(3)
    A[w, w] = -Minv * damp
    A[w, i] = Minv * c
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
