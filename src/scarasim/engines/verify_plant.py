"""Verification rows of a real plant's 4-DOF rigid body (model/rigid4.py, docs/model.md 12.2):
the mass matrix and the bias with payload, driven theta4 and spline against MuJoCo and
Pinocchio, each model built here body by body (not from the paper's URDF/MJCF export).

MuJoCo carries every rotor as armature and the spline's screw rotor as a fixed tendon
(length G33 d3 + G34 theta4, with the screw rotor's inertia as tendon armature), rotor coupling
off on both sides.  Pinocchio has joint armature only, so its rows compare the bodies alone
(rigid4's M without the rotors; the bias has no rotor terms either way).
"""

from __future__ import annotations

import math

import numpy as np

from .export import plant_mjcf
from .verify_base import Check, _status
from ..model import rigid4

# Algebraic rows, relative to the largest entry: both sides sum O(10) products of O(1) terms in
# double precision (measured ~1e-15); 1e-12 leaves room.
TOL_PLANT = 1e-12
N_PLANT = 50


def _mjcf_text(robot) -> str:
    """export.plant_mjcf (a hook: the tests replace it with a tampered model)."""
    return plant_mjcf(robot)


def _pinocchio_model(pin, robot):
    """Pinocchio's model of the same bodies (no rotors)."""
    lk, g, opts = robot.links, robot.geometry, robot.plant
    d2, d3, d4, pay = robot.drives[1], robot.drives[2], opts.drive4, opts.payload
    model = pin.Model()

    def body(parent, joint, xyz, parts):
        jid = model.addJoint(parent, joint, pin.SE3(np.eye(3), np.array(xyz, float)), "j")
        for mass, com, izz in parts:
            if mass > 0 or izz > 0:
                I = np.diag([0.0, 0.0, izz])
                model.appendBodyToJoint(jid, pin.Inertia(mass, np.array(com, float), I),
                                        pin.SE3.Identity())
        return jid

    j1 = body(0, pin.JointModelRZ(), (0, 0, 0),
              [(lk.main_arm.mass, (lk.main_arm.com, 0, 0), lk.main_arm.inertia),
               (d2.stator_mass, (g.L1, 0, 0), 0.0)])
    ends = d3.stator_mass + (d4.stator_mass if d4 is not None else 0.0)
    j2 = body(j1, pin.JointModelRZ(), (g.L1, 0, 0),
              [(lk.fore_arm.mass, (lk.fore_arm.com, 0, 0), lk.fore_arm.inertia),
               (ends, (g.L2, 0, 0), 0.0)])
    j3 = body(j2, pin.JointModelPZ(), (g.L2, 0, 0), [])
    mp = pay.mass if pay is not None else 0.0
    dx, dy = pay.offset if pay is not None else (0.0, 0.0)
    body(j3, pin.JointModelRZ(), (0, 0, 0),
         [(lk.quill.mass, (0, 0, 0), lk.quill.inertia),
          (mp, (dx, dy, 0), pay.inertia if pay is not None else 0.0)])
    model.gravity.linear = np.array([0.0, 0.0, -robot.gravity])
    return model


def _states(robot, rng):
    lo, hi = np.array(robot.limits.lower), np.array(robot.limits.upper)
    return rng.uniform(lo, hi, (N_PLANT, 4)), rng.uniform(-3.0, 3.0, (N_PLANT, 4))


def plant_rows(robot, rng, pin, mujoco) -> list[Check]:
    """MuJoCo (bodies + rotors + spline tendon) and Pinocchio (bodies) rows; [] for a robot
    without a driven theta4 (its rigid body is the paper's, checked by the other rows)."""
    if robot.plant is None or robot.plant.drive4 is None:
        return []
    q, qd = _states(robot, rng)
    mm = mujoco.MjModel.from_xml_string(_mjcf_text(robot))
    md = mujoco.MjData(mm)
    pm = _pinocchio_model(pin, robot)
    pd = pm.createData()
    rot = rigid4.rotor_mass(robot, rotor_coupling=False, rigid=True)[:4, :4]
    diffs = {"mj_M": 0.0, "mj_b": 0.0, "pin_M": 0.0, "pin_b": 0.0}
    for k in range(N_PLANT):
        qk = q[k] * np.array([1.0, 1.0, -1.0, 1.0])  # Pinocchio's PZ points up: -d3
        M = rigid4.mass_matrix(robot, q[k], rotor_coupling=False)
        b = rigid4.bias(robot, q[k], qd[k])
        Mj, bj = _mujoco_mass_bias(mujoco, mm, md, q[k], qd[k])
        diffs["mj_M"] = max(diffs["mj_M"], _rel(Mj, M))
        diffs["mj_b"] = max(diffs["mj_b"], _rel(bj, b))
        Mp = pin.crba(pm, pd, qk)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        S = np.diag([1.0, 1.0, -1.0, 1.0])
        diffs["pin_M"] = max(diffs["pin_M"], _rel(S @ Mp @ S, M - rot))
        bp = S @ pin.rnea(pm, pd, qk, S @ qd[k], np.zeros(4))
        diffs["pin_b"] = max(diffs["pin_b"], _rel(bp, b))
    note = (f"{N_PLANT} random states; payload, driven theta4"
            + (", spline as a tendon" if robot.plant.spline is not None else ""))
    return [Check("plant mass matrix (4-DOF)", "MuJoCo", diffs["mj_M"], TOL_PLANT, "rel",
                  _status(diffs["mj_M"], TOL_PLANT), note + "; rotors as armature"),
            Check("plant bias (4-DOF)", "MuJoCo", diffs["mj_b"], TOL_PLANT, "rel",
                  _status(diffs["mj_b"], TOL_PLANT), note),
            Check("plant mass matrix, bodies", "Pinocchio", diffs["pin_M"], TOL_PLANT, "rel",
                  _status(diffs["pin_M"], TOL_PLANT), note + "; CRBA, rotors excluded"),
            Check("plant bias (4-DOF)", "Pinocchio", diffs["pin_b"], TOL_PLANT, "rel",
                  _status(diffs["pin_b"], TOL_PLANT), note + "; RNEA at zero acceleration")]


def _mujoco_mass_bias(mujoco, mm, md, q, qd):
    """MuJoCo's M and qfrc_bias at (q, qd); its slide axis points down, as d3 does."""
    md.qpos[:], md.qvel[:] = q, qd
    mujoco.mj_forward(mm, md)
    M = np.zeros((mm.nv, mm.nv))
    if hasattr(md, "qM"):  # MuJoCo < 3.3: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(mm, M, md.qM)
    else:  # since 3.3: mj_fullM(m, d, dst)
        mujoco.mj_fullM(mm, md, M)
    return M, md.qfrc_bias.copy()


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(float(np.max(np.abs(b))), 1e-300)
    return float(np.max(np.abs(a - b))) / scale if math.isfinite(scale) else math.inf
