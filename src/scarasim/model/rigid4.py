"""Rigid-body dynamics of all four joints, with payload and driven theta4 (docs/model.md
"Real plants", section 12.2).

Coordinates q = (theta1, theta2, d3, theta4).  The bodies' kinetic energy is written in the
absolute speeds w = S q' = (theta1', theta1' + theta2', theta1' + theta2' + theta4', d3') as
``T = 1/2 w^T W(q) w``; W depends on theta2 and, through an offset payload, on theta4.  The
rotors add a constant ``A^T diag(Jr) A`` (their absolute speeds, :func:`rotor_rows`).  The
scalar functions are compiled (sim/plant_kernel.py calls them); :func:`mass_matrix` and
:func:`bias` are their numpy face for tests and engines.
"""

from __future__ import annotations

import math

import numpy as np

from ..common.errors import InputError
from ..common.jit import jit_inline
from .fastkin import sincos

#: coefficient vector C of W(q): constants, cos amplitudes, payload angle, gravity load
(W11, W22, W33, W44, W12C, W13C, W23C, ALPHA, MG) = range(9)
NC = 9
#: S: absolute speeds from joint speeds (rows: w1, w12, w_phi, d3')
S = np.array([[1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0], [1.0, 1.0, 0.0, 1.0],
              [0.0, 0.0, 1.0, 0.0]])


def body_coefficients(robot) -> np.ndarray:
    """The coefficients C of W(q) (docs/model.md 12.2).

    >>> from scarasim import load_robot
    >>> round(float(body_coefficients(load_robot("paper"))[W12C]), 6)  # h of the paper robot
    0.050625
    """
    robot.require_dynamics()
    lk, g, opts = robot.links, robot.geometry, robot.plant
    d2, d3 = robot.drives[1], robot.drives[2]
    d4 = opts.drive4 if opts is not None else None
    pay = opts.payload if opts is not None else None
    mp = pay.mass if pay is not None else 0.0
    dx, dy = pay.offset if pay is not None else (0.0, 0.0)
    rho = math.hypot(dx, dy)
    m2, r2 = lk.fore_arm.mass, lk.fore_arm.com
    end = lk.quill.mass + d3.stator_mass + (d4.stator_mass if d4 is not None else 0.0) + mp
    C = np.zeros(NC)
    C[W11] = (lk.main_arm.inertia + lk.main_arm.mass * lk.main_arm.com ** 2
              + g.L1 ** 2 * (d2.stator_mass + m2 + end))
    C[W22] = lk.fore_arm.inertia + m2 * r2 ** 2 + end * g.L2 ** 2
    C[W33] = lk.quill.inertia + (pay.inertia if pay is not None else 0.0) + mp * rho ** 2
    C[W44] = lk.quill.mass + mp
    C[W12C] = g.L1 * (m2 * r2 + end * g.L2)
    C[W13C] = mp * g.L1 * rho
    C[W23C] = mp * g.L2 * rho
    C[ALPHA] = math.atan2(dy, dx)
    C[MG] = (lk.quill.mass + mp) * robot.gravity
    return C


def transmission(robot) -> np.ndarray:
    """G (4, 4): motor speeds relative to their stators from joint speeds, w_m = G q'.

    Diagonal k_j (gr, or 2/D for the worm wheel) except with a ball-screw spline: drive 3 turns
    the screw nut by n3 (2 pi/lead d3' + theta4'), drive 4 the spline nut by n4 theta4'."""
    G = np.zeros((4, 4))
    for j, d in enumerate(robot.drives):
        G[j, j] = d.k
    opts = robot.plant
    if opts is not None and opts.drive4 is not None:
        G[3, 3] = opts.drive4.k
    if opts is not None and opts.spline is not None:
        n3 = robot.drives[2].gear_ratio
        G[2, 2] = n3 * opts.spline.rad_per_m
        G[2, 3] = n3
    return G


def all_drives(robot) -> list:
    """Drives 1..4 (None for an absent drive 4)."""
    d4 = robot.plant.drive4 if robot.plant is not None else None
    return list(robot.drives) + [d4]


def flexible(robot) -> list[bool]:
    opts = robot.plant
    return [bool(opts is not None and e.flexible) for e in
            (opts.extras if opts is not None else [None] * 4)]


def rotor_rows(robot, *, rotor_coupling: bool = True, rigid: bool = False) -> np.ndarray:
    """A (4, 8): each rotor's absolute speed from the speeds of (q1..q4, p1..p4), p_j the
    motor-side angle of a flexible drive j referred to its joint (``rigid``: p = q)."""
    G = transmission(robot)
    flex = [False] * 4 if rigid else flexible(robot)
    A = np.zeros((4, 8))
    carrier = ([], [0], [0, 1], [0, 1])  # the links carrying each stator
    for j in range(4):
        if rotor_coupling:
            A[j, carrier[j]] = 1.0
        if flex[j]:
            A[j, 4 + j] = G[j, j]
        else:
            A[j, :4] += G[j]
    return A


def rotor_inertias(robot) -> np.ndarray:
    return np.array([0.0 if d is None else d.Jr for d in all_drives(robot)])


def rotor_mass(robot, *, rotor_coupling: bool = True, rigid: bool = False) -> np.ndarray:
    """The rotors' constant inertia A^T diag(Jr) A, (8, 8)."""
    A = rotor_rows(robot, rotor_coupling=rotor_coupling, rigid=rigid)
    return A.T @ (rotor_inertias(robot)[:, None] * A)


@jit_inline
def body_mass_bias(q, qd, C, M, b):
    """The bodies' M (4, 4) = S^T W S and bias b (4,) (tau = M q'' + b, gravity included),
    written into M and b; no rotors."""
    b[0], b[1], b[2], b[3] = mass_bias_at(q[1], q[3], qd[0], qd[1], qd[3], C, 0, M)


@jit_inline
def mass_bias_at(theta2, theta4, qd1, qd2, qd4, C, o, M):
    """:func:`body_mass_bias` from scalars, the coefficients at C[o:o + NC]: M into M[:4, :4],
    returns the bias (b1, b2, b3, b4).  No branch, no slice (compiled callers stay cheap)."""
    s2, c2 = sincos(theta2)
    s24, c24 = sincos(theta2 + theta4 + C[o + ALPHA])
    s4, c4 = sincos(theta4 + C[o + ALPHA])
    w12, w13, w23 = C[o + W12C] * c2, C[o + W13C] * c24, C[o + W23C] * c4
    # M = S^T W S with S's rows (1 0 0 0), (1 1 0 0), (1 1 0 1), (0 0 1 0)
    m_phi = C[o + W33]
    m_12 = C[o + W22] + 2.0 * w23 + m_phi
    M[3, 3] = m_phi
    M[1, 1] = m_12
    M[1, 3] = M[3, 1] = w23 + m_phi
    M[0, 3] = M[3, 0] = w13 + w23 + m_phi
    M[0, 1] = M[1, 0] = w12 + w13 + m_12
    M[0, 0] = C[o + W11] + 2.0 * (w12 + w13) + m_12
    M[2, 2] = C[o + W44]
    M[2, 0] = M[0, 2] = M[2, 1] = M[1, 2] = M[2, 3] = M[3, 2] = 0.0
    # bias = S^T (dW/dt w) - 1/2 (w^T dW/dq_i w)_i - (0, 0, m g, 0)
    w1, wf, wp = qd1, qd1 + qd2, qd1 + qd2 + qd4
    d12 = -C[o + W12C] * s2 * qd2
    d13 = -C[o + W13C] * s24 * (qd2 + qd4)
    d23 = -C[o + W23C] * s4 * qd4
    e1 = d12 * wf + d13 * wp  # (dW/dt w) in the absolute speeds
    e2 = d12 * w1 + d23 * wp
    e3 = d13 * w1 + d23 * wf
    g2 = -C[o + W12C] * s2 * w1 * wf - C[o + W13C] * s24 * w1 * wp
    g4 = -C[o + W13C] * s24 * w1 * wp - C[o + W23C] * s4 * wf * wp
    return e1 + e2 + e3, e2 + e3 - g2, -C[o + MG], e3 - g4


def _q4(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape != (4,):
        raise InputError(f"{name} must have shape (4,); got {x.shape}")
    return x


def mass_matrix(robot, q, *, rotor_coupling: bool = True) -> np.ndarray:
    """M(q) (4, 4) over (theta1, theta2, d3, theta4), every gear rigid."""
    M, b = np.zeros((4, 4)), np.zeros(4)
    body_mass_bias(_q4(q, "q"), np.zeros(4), body_coefficients(robot), M, b)
    return M + rotor_mass(robot, rotor_coupling=rotor_coupling, rigid=True)[:4, :4]


def bias(robot, q, qd) -> np.ndarray:
    """Coriolis, centrifugal and gravity terms (4,): tau = M q'' + bias."""
    M, b = np.zeros((4, 4)), np.zeros(4)
    body_mass_bias(_q4(q, "q"), _q4(qd, "qd"), body_coefficients(robot), M, b)
    return b
