"""Rigid-body dynamics of the three driven joints (docs/model.md "Rigid-body dynamics", eq. 42-44).

``tau = M(q) qdd + bias(q, qd)`` over (theta1, theta2, d3); theta4 carries no dynamics.  The
bodies: main arm (m1, r1, J1), motor-2 stator at the elbow (mm2), fore arm (m2, r2, J2), quill +
tool at the fore-arm end (m3, J3; moves with d3), motor-3 stator there (mm3; does not move with
d3), and three rotors (Jr = Jm + Jg) whose absolute speeds are k1 theta1', theta1' + k2 theta2',
theta1' + theta2' + k3 d3'.

``rotor_coupling=False`` keeps only ``Jr_i k_i^2`` on the diagonal ("armature" in Pinocchio and
MuJoCo) and drops the off-diagonal rotor terms.  q and qd may have length 4 (theta4 ignored) or 3.
The constant coefficients are :func:`inertia_coefficients`' alone; sim/kernel.py packs them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..common.errors import InputError


def _q3(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] not in (3, 4):
        raise InputError(f"{name} must have shape (..., 4) or (..., 3); got {x.shape}")
    return x[..., :3]


class InertiaCoefficients(NamedTuple):
    """The constant coefficients of eq. 42-44, the single source of M(q), the bias and the
    closed loop's parameter vector (sim/kernel.py); s2, c2 = sin, cos of theta2::

        M11 = m11_0 + m11_c2 c2    M12 = m12_0 + h c2    M22 = m22    M13 = M23 = m13    M33 = m33
        bias = (-2 h s2 th1' th2' - h s2 th2'^2,  h s2 th1'^2,  -gravity)
    """

    m11_0: float  # kg m^2
    m11_c2: float  # 2 h, kg m^2
    m12_0: float  # kg m^2
    h: float  # L1 (m2 r2 + me L2), kg m^2
    m22: float  # kg m^2
    m13: float  # Jr3 k3 with rotor coupling, else 0, kg m
    m33: float  # m3 + Jr3 k3^2, kg
    gravity: float  # m3 g, N


def rotor_armature(drive) -> float:
    """A rotor's inertia seen at its joint, Jr k^2 (kg m^2, kg for the quill)."""
    return drive.Jr * drive.k ** 2


def inertia_coefficients(robot, *, rotor_coupling: bool = True) -> InertiaCoefficients:
    """The :class:`InertiaCoefficients` of a robot (``rotor_coupling``: see the module doc).

    >>> from scarasim import load_robot
    >>> round(inertia_coefficients(load_robot("paper")).h, 6)  # 0.25 (1.2 0.075 + 0.75 0.15)
    0.050625
    """
    robot.require_dynamics()
    lk, (d1, d2, d3), g = robot.links, robot.drives, robot.geometry
    m2, r2, J2, J3 = lk.fore_arm.mass, lk.fore_arm.com, lk.fore_arm.inertia, lk.quill.inertia
    me = lk.quill.mass + d3.stator_mass
    cpl = 1.0 if rotor_coupling else 0.0
    h = g.L1 * (m2 * r2 + me * g.L2)
    fore = J2 + m2 * r2 ** 2 + me * g.L2 ** 2 + J3  # the bodies beyond the elbow, about it
    return InertiaCoefficients(
        m11_0=(lk.main_arm.inertia + lk.main_arm.mass * lk.main_arm.com ** 2
               + d2.stator_mass * g.L1 ** 2 + J2 + m2 * (g.L1 ** 2 + r2 ** 2)
               + me * (g.L1 ** 2 + g.L2 ** 2) + J3 + rotor_armature(d1) + cpl * (d2.Jr + d3.Jr)),
        m11_c2=2.0 * h,
        m12_0=fore + cpl * (d2.Jr * d2.k + d3.Jr),
        h=h,
        m22=fore + rotor_armature(d2) + cpl * d3.Jr,
        m13=cpl * d3.Jr * d3.k,
        m33=lk.quill.mass + rotor_armature(d3),
        gravity=lk.quill.mass * robot.gravity,
    )


def mass_matrix(robot, q, *, rotor_coupling: bool = True) -> np.ndarray:
    """Joint-space inertia matrix M(q), shape (..., 3, 3), over (theta1, theta2, d3).

    Units: kg m^2 in the rotary block, kg for M33, kg m for M13/M23.

    >>> from scarasim import load_robot
    >>> M = mass_matrix(load_robot("paper"), [0, 0, 0, 0])
    >>> round(float(M[2, 2]), 6)  # m3 + Jr3 k3^2 = 0.4 + 3.3e-6 * (2 / 0.03)^2
    0.414667
    """
    c = inertia_coefficients(robot, rotor_coupling=rotor_coupling)
    q = _q3(q, "q")
    c2 = np.cos(q[..., 1])
    M = np.zeros(q.shape[:-1] + (3, 3))
    M[..., 0, 0] = c.m11_0 + c.m11_c2 * c2
    M[..., 0, 1] = M[..., 1, 0] = c.m12_0 + c.h * c2
    M[..., 1, 1] = c.m22
    M[..., 0, 2] = M[..., 2, 0] = c.m13
    M[..., 1, 2] = M[..., 2, 1] = c.m13
    M[..., 2, 2] = c.m33
    return M


def bias(robot, q, qd) -> np.ndarray:
    """Coriolis, centrifugal and gravity forces, shape (..., 3): ``tau = M qdd + bias``.

    ``bias = (-2 h s2 th1' th2' - h s2 th2'^2, h s2 th1'^2, -m3 g)``, ``h = L1 (m2 r2 + me L2)``.
    The rotors add nothing here: their inertia terms do not depend on q.
    Example: h s2 = 0.25 sin(1) (1.2 * 0.075 + 0.75 * 0.15) = 0.04260, h s2 * 2^2 = 0.1704.

    >>> from scarasim import load_robot
    >>> bias(load_robot("paper"), [0, 1, 0, 0], [2, 0, 0, 0]).round(4).tolist()
    [-0.0, 0.1704, -3.924]
    """
    c = inertia_coefficients(robot)
    q, qd = np.broadcast_arrays(_q3(q, "q"), _q3(qd, "qd"))
    hs = c.h * np.sin(q[..., 1])
    w1, w2 = qd[..., 0], qd[..., 1]
    out = np.empty(q.shape)
    out[..., 0] = -2.0 * hs * w1 * w2 - hs * w2 * w2
    out[..., 1] = hs * w1 * w1
    out[..., 2] = -c.gravity
    return out


def inverse_dynamics(robot, q, qd, qdd, *, rotor_coupling: bool = True) -> np.ndarray:
    """Joint forces ``tau = M(q) qdd + bias(q, qd)`` (N m, N m, N), shape (..., 3) (eq. 42-44).

    >>> from scarasim import load_robot
    >>> inverse_dynamics(load_robot("paper"), [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0]).round(4).tolist()
    [0.0002, 0.0002, -3.5093]
    """
    M = mass_matrix(robot, q, rotor_coupling=rotor_coupling)
    qdd = _q3(qdd, "qdd")
    return np.einsum("...ij,...j->...i", M, qdd) + bias(robot, q, qd)


def forward_dynamics(robot, q, qd, tau, *, rotor_coupling: bool = True) -> np.ndarray:
    """Joint accelerations ``qdd = M(q)^-1 (tau - bias(q, qd))``, shape (..., 3).

    >>> from scarasim import load_robot
    >>> robot = load_robot("paper")
    >>> forward_dynamics(robot, [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, -3.924]).round(12).tolist()
    [-0.0, -0.0, 0.0]
    """
    M = mass_matrix(robot, q, rotor_coupling=rotor_coupling)
    rhs = _q3(tau, "tau") - bias(robot, q, qd)
    M, rhs = np.broadcast_arrays(M, rhs[..., None])
    return np.linalg.solve(M, rhs)[..., 0]


def paper_coefficients(robot, q) -> dict[str, np.ndarray]:
    """The paper's coefficients of eq. 42-44 as named values.

    The paper writes
    ``tau1 = b11 th1'' + b12 th2'' + b13 d3'' - b14 th1' th2' - b15 th2'^2``,
    ``tau2 = b21 th1'' + b22 th2'' + b23 d3'' + b24 th1'^2``,
    ``tau3 = b31 th1'' + b32 th2'' + b33 d3'' - b34``.
    Mapping to ``tau = M qdd + bias``: b11 = M11, b12 = b21 = M12, b13 = b31 = M13,
    b22 = M22, b23 = b32 = M23, b33 = M33, b14 = 2 h s2, b15 = b24 = h s2, b34 = m3 g.
    (The paper's sign on b13 is a choice of the direction rotor 3 turns: docs/model.md.)

    >>> from scarasim import load_robot
    >>> round(float(paper_coefficients(load_robot("paper"), [0, 0, 0, 0])["b34"]), 3)
    3.924
    """
    M = mass_matrix(robot, q)
    q = _q3(q, "q")
    c = inertia_coefficients(robot)
    hs = c.h * np.sin(q[..., 1])
    return {
        "b11": M[..., 0, 0], "b12": M[..., 0, 1], "b13": M[..., 0, 2], "b14": 2.0 * hs,
        "b15": hs, "b21": M[..., 1, 0], "b22": M[..., 1, 1], "b23": M[..., 1, 2], "b24": hs,
        "b31": M[..., 2, 0], "b32": M[..., 2, 1], "b33": M[..., 2, 2],
        "b34": np.full(q.shape[:-1], c.gravity),
    }


def kinetic_energy(robot, q, qd, *, rotor_coupling: bool = True) -> np.ndarray:
    """0.5 qd^T M(q) qd, shape (...,)."""
    M = mass_matrix(robot, q, rotor_coupling=rotor_coupling)
    qd = _q3(qd, "qd")
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, M, qd)
