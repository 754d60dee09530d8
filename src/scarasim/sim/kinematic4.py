"""What the drives of a real plant need along a prescribed motion (``kinematic_run`` of a robot
with plant options, docs/model.md section 12), gears taken rigid.

The joints follow the reference q(t) (all four: theta4 is the reference's with or without
``[drives.4]``).  The motors turn relative to their stators by ``phi_m = G q`` (rigid4's
transmission G; with a ball-screw spline motor 3 turns the screw nut, n3 (2 pi / lead d3 +
theta4), motor 4 the spline nut, n4 theta4: so a theta4 turn at constant d3 needs the screw
motor to turn with it, the mapping ``compensate`` applies to the references).  Per sample::

    Q     = M(q) q'' + b(q, q')                 (rigid4: bodies, payload, rotors, gravity)
    tau_m = G^-T Q                              (Q = G^T tau_m: the motors' shaft torques)
    i     = (tau_m + B w + f_c(w)) / (eta KT),  w = G q'   (f_c: the regularized Coulomb and
                                                            Stribeck friction of model/plant.py)
    V     = R i + L di/dt + Ke w                (di/dt by second-order differences)

Without ``[drives.4]`` theta4's row of Q is what the kinematic theta4 takes, and only drives
1-3 are solved for (G is diagonal there).  Unclamped: a voltage above Vs or a current above the
limit shows that the reference is beyond the drives.
"""

from __future__ import annotations

import numpy as np

from ..model import rigid4


def motor_angles(robot, q) -> np.ndarray:
    """Motor angles relative to their stators (..., 4), rad: G q (drive 4's column 0 without
    [drives.4])."""
    return np.asarray(q, dtype=float) @ rigid4.transmission(robot).T


def joint_forces(robot, q, qd, qdd) -> np.ndarray:
    """Q = M(q) q'' + b(q, q') (N, 4) by rigid4, rotors included (their coupling on)."""
    C = rigid4.body_coefficients(robot)
    rotors = rigid4.rotor_mass(robot, rigid=True)[:4, :4]
    M, b = np.zeros((4, 4)), np.zeros(4)
    out = np.empty((len(q), 4))
    for s in range(len(q)):
        rigid4.body_mass_bias(q[s], qd[s], C, M, b)
        out[s] = (M + rotors) @ qdd[s] + b
    return out


def _friction(extras, w: np.ndarray) -> np.ndarray:
    """Coulomb + Stribeck friction at the motor shaft (sim/plant_kernel.friction, vectorized)."""
    if extras.coulomb == 0.0 and extras.breakaway == 0.0:
        return np.zeros_like(w)
    level = extras.coulomb + (extras.breakaway - extras.coulomb) * np.exp(
        -(w / extras.stribeck_velocity) ** 2)
    return level * np.tanh(w / extras.friction_velocity)


def plant_demand(robot, t, q, qd, qdd) -> dict[str, np.ndarray]:
    """Columns i_j, v_j, tau_j (joint side) and w_j (motor speed, rad/s) of the driven joints
    (3, or 4 with [drives.4]) for the motion q, q', q'' (N, 4) at the times t (N,)."""
    G = rigid4.transmission(robot)
    drives = [d for d in rigid4.all_drives(robot) if d is not None]
    n = len(drives)
    Q = joint_forces(robot, q, qd, qdd)
    tau_m = np.linalg.solve(G[:n, :n].T, Q[:, :n].T).T
    w = qd[:, :n] @ G[:n, :n].T
    cols: dict[str, np.ndarray] = {}
    for j, d in enumerate(drives):
        fric = _friction(robot.plant.extras[j], w[:, j])
        i = (tau_m[:, j] + d.B * w[:, j] + fric) / (d.efficiency * d.KT)
        di = np.gradient(i, t, edge_order=2)
        cols[f"i{j + 1}"] = i
        cols[f"v{j + 1}"] = d.R * i + d.L * di + d.Ke * w[:, j]
        cols[f"tau{j + 1}"] = Q[:, j].copy()
    cols.update({f"w{j + 1}": w[:, j].copy() for j in range(n)})
    return cols


def motor_turns(robot, q_start, q_end) -> list[float]:
    """Each motor's angle change over the run, rad (G (q_end - q_start))."""
    change = motor_angles(robot, np.asarray(q_end, float) - np.asarray(q_start, float))
    n = sum(d is not None for d in rigid4.all_drives(robot))
    return [float(x) for x in change[:n]]


__all__ = ["motor_angles", "joint_forces", "plant_demand", "motor_turns"]
