"""Rigid-body dynamics of the three driven joints (MODEL.md "Rigid-body dynamics", eq. 42-44).

``tau = M(q) qdd + bias(q, qd)`` over (theta1, theta2, d3); theta4 carries no dynamics.  The
bodies: main arm (m1, r1, J1), motor-2 stator at the elbow (mm2), fore arm (m2, r2, J2), quill +
tool at the fore-arm end (m3, J3; moves with d3), motor-3 stator there (mm3; does not move with
d3), and three rotors (Jr = Jm + Jg) whose absolute speeds are k1 theta1', theta1' + k2 theta2',
theta1' + theta2' + k3 d3'.

``rotor_coupling=False`` keeps only ``Jr_i k_i^2`` on the diagonal ("armature" in Pinocchio and
MuJoCo) and drops the off-diagonal rotor terms.  q and qd may have length 4 (theta4 ignored) or 3.
"""

from __future__ import annotations

import numpy as np

from ..common.errors import InputError


def _q3(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] not in (3, 4):
        raise InputError(f"{name} must have shape (..., 4) or (..., 3); got {x.shape}")
    return x[..., :3]


def _params(robot):
    robot.require_dynamics()
    lk, (d1, d2, d3) = robot.links, robot.drives
    g = robot.geometry
    me = lk.quill.mass + d3.stator_mass
    return dict(
        L1=g.L1, L2=g.L2, m1=lk.main_arm.mass, r1=lk.main_arm.com, J1=lk.main_arm.inertia,
        m2=lk.fore_arm.mass, r2=lk.fore_arm.com, J2=lk.fore_arm.inertia,
        m3=lk.quill.mass, J3=lk.quill.inertia, mm2=d2.stator_mass, me=me,
        Jr1=d1.Jr, Jr2=d2.Jr, Jr3=d3.Jr, k1=d1.k, k2=d2.k, k3=d3.k, g=robot.gravity,
    )


def mass_matrix(robot, q, *, rotor_coupling: bool = True) -> np.ndarray:
    """Joint-space inertia matrix M(q), shape (..., 3, 3), over (theta1, theta2, d3).

    Units: kg m^2 in the rotary block, kg for M33, kg m for M13/M23.

    >>> from scarasim import load_robot
    >>> M = mass_matrix(load_robot("paper"), [0, 0, 0, 0])
    >>> round(float(M[2, 2]), 6)  # m3 + Jr3 k3^2 = 0.4 + 3.3e-6 * (2 / 0.03)^2
    0.414667
    """
    p = _params(robot)
    q = _q3(q, "q")
    c2 = np.cos(q[..., 1])
    L1, L2, r2, me, m2 = p["L1"], p["L2"], p["r2"], p["me"], p["m2"]
    cpl = 1.0 if rotor_coupling else 0.0
    M = np.zeros(q.shape[:-1] + (3, 3))
    M11 = (p["J1"] + p["m1"] * p["r1"] ** 2 + p["mm2"] * L1 ** 2 + p["J2"]
           + m2 * (L1 ** 2 + r2 ** 2 + 2 * L1 * r2 * c2)
           + me * (L1 ** 2 + L2 ** 2 + 2 * L1 * L2 * c2) + p["J3"]
           + p["Jr1"] * p["k1"] ** 2 + cpl * (p["Jr2"] + p["Jr3"]))
    M12 = (p["J2"] + m2 * (r2 ** 2 + L1 * r2 * c2) + me * (L2 ** 2 + L1 * L2 * c2) + p["J3"]
           + cpl * (p["Jr2"] * p["k2"] + p["Jr3"]))
    M22 = (p["J2"] + m2 * r2 ** 2 + me * L2 ** 2 + p["J3"] + p["Jr2"] * p["k2"] ** 2
           + cpl * p["Jr3"])
    M13 = cpl * p["Jr3"] * p["k3"]
    M[..., 0, 0] = M11
    M[..., 0, 1] = M[..., 1, 0] = M12
    M[..., 1, 1] = M22
    M[..., 0, 2] = M[..., 2, 0] = M13
    M[..., 1, 2] = M[..., 2, 1] = M13
    M[..., 2, 2] = p["m3"] + p["Jr3"] * p["k3"] ** 2
    return M


def bias(robot, q, qd) -> np.ndarray:
    """Coriolis, centrifugal and gravity forces, shape (..., 3): ``tau = M qdd + bias``.

    ``bias = (-2 h th1' th2' - h th2'^2, h th1'^2, -m3 g)``, ``h = L1 sin(th2) (m2 r2 + me L2)``.
    The rotors add nothing here: their inertia terms do not depend on q.
    Example: h = 0.25 sin(1) (1.2 * 0.075 + 0.75 * 0.15) = 0.04260, h * 2^2 = 0.1704.

    >>> from scarasim import load_robot
    >>> bias(load_robot("paper"), [0, 1, 0, 0], [2, 0, 0, 0]).round(4).tolist()
    [-0.0, 0.1704, -3.924]
    """
    p = _params(robot)
    q, qd = np.broadcast_arrays(_q3(q, "q"), _q3(qd, "qd"))
    h = p["L1"] * np.sin(q[..., 1]) * (p["m2"] * p["r2"] + p["me"] * p["L2"])
    w1, w2 = qd[..., 0], qd[..., 1]
    out = np.empty(q.shape)
    out[..., 0] = -2.0 * h * w1 * w2 - h * w2 * w2
    out[..., 1] = h * w1 * w1
    out[..., 2] = -p["m3"] * p["g"]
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
    b22 = M22, b23 = b32 = M23, b33 = M33, b14 = 2 h, b15 = b24 = h, b34 = m3 g.
    (The paper's sign on b13 is a choice of the direction rotor 3 turns: MODEL.md.)

    >>> from scarasim import load_robot
    >>> round(float(paper_coefficients(load_robot("paper"), [0, 0, 0, 0])["b34"]), 3)
    3.924
    """
    M = mass_matrix(robot, q)
    q = _q3(q, "q")
    p = _params(robot)
    h = p["L1"] * np.sin(q[..., 1]) * (p["m2"] * p["r2"] + p["me"] * p["L2"])
    return {
        "b11": M[..., 0, 0], "b12": M[..., 0, 1], "b13": M[..., 0, 2], "b14": 2.0 * h,
        "b15": h, "b21": M[..., 1, 0], "b22": M[..., 1, 1], "b23": M[..., 1, 2], "b24": h,
        "b31": M[..., 2, 0], "b32": M[..., 2, 1], "b33": M[..., 2, 2],
        "b34": np.full(q.shape[:-1], p["m3"] * p["g"]),
    }


def kinetic_energy(robot, q, qd, *, rotor_coupling: bool = True) -> np.ndarray:
    """0.5 qd^T M(q) qd, shape (...,)."""
    M = mass_matrix(robot, q, rotor_coupling=rotor_coupling)
    qd = _q3(qd, "qd")
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, M, qd)
