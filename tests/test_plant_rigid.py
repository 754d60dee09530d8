"""The 4-DOF rigid body of a real plant (model/rigid4.py, docs/model.md 12.2) against an
independent sympy Lagrange derivation; payload, driven theta4 and spline included.

The derivation reads the raw robot file (``robot.to_dict()``) and writes the bodies' positions
and the rotors' absolute speeds directly; nothing comes from scarasim's dynamics code.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import sympy as sp

from scarasim.model import rigid4

DRIVE4 = {"Vs": 24.0, "R": 3.5, "L": 1.3e-3, "Ke": 0.047, "KT": 0.047, "Jm": 2.1e-6,
          "B": 1e-6, "gear_ratio": 37.0, "efficiency": 0.8, "Jg": 0.6e-6, "stator_mass": 0.27,
          "kp": 40.0, "kd": 0.5}
PAYLOAD = {"mass": 1.3, "offset": [0.031, -0.017], "dz": 0.02, "inertia": 2.3e-3}


def plant_robot(paper, *, payload=PAYLOAD, spline=None, drive4=True):
    from scarasim.model.robot import robot_from_dict

    d = paper.to_dict()
    if drive4:
        d["drives"]["4"] = dict(DRIVE4)
    if payload is not None:
        d["payload"] = dict(payload)
    if spline is not None:
        d["spline"] = {"lead": spline}
        d3 = d["drives"]["3"]
        del d3["worm_wheel_diameter"]
        d3["gear_ratio"] = 2.5
    return robot_from_dict(d, source="<plant test>")


NAMES = ("L1 L2 m1 r1 J1 m2 r2 J2 m3 J3 mm2 mm3 mm4 mp dx dy Jp Jr1 Jr2 Jr3 Jr4 "
         "k1 k2 n3 g3 n4 g").split()


def raw_params(robot) -> dict:
    """Physical parameters from the raw file; g3 = screw-nut turn per metre (2 pi / lead) or,
    for the worm wheel, 2 / D with n3 = 1."""
    d = robot.to_dict()
    g, lk, dr = d["geometry"], d["links"], d["drives"]
    pay = d.get("payload", {"mass": 0.0, "offset": [0.0, 0.0], "inertia": 0.0})
    d4 = dr.get("4", {"Jm": 0.0, "Jg": 0.0, "stator_mass": 0.0, "gear_ratio": 0.0})
    if "spline" in d:
        n3, g3 = dr["3"]["gear_ratio"], 2 * math.pi / d["spline"]["lead"]
    else:
        n3, g3 = 1.0, 2.0 / dr["3"]["worm_wheel_diameter"]
    return dict(L1=g["L1"], L2=g["L2"], m1=lk["main_arm"]["mass"], r1=lk["main_arm"]["com"],
                J1=lk["main_arm"]["inertia"], m2=lk["fore_arm"]["mass"],
                r2=lk["fore_arm"]["com"], J2=lk["fore_arm"]["inertia"],
                m3=lk["quill"]["mass"], J3=lk["quill"]["inertia"],
                mm2=dr["2"].get("stator_mass", 0.0), mm3=dr["3"].get("stator_mass", 0.0),
                mm4=d4.get("stator_mass", 0.0), mp=pay["mass"], dx=pay["offset"][0],
                dy=pay["offset"][1], Jp=pay.get("inertia", 0.0),
                **{f"Jr{j}": dr[str(j)]["Jm"] + dr[str(j)].get("Jg", 0.0) for j in (1, 2, 3)},
                Jr4=d4["Jm"] + d4.get("Jg", 0.0), k1=dr["1"]["gear_ratio"],
                k2=dr["2"]["gear_ratio"], n3=n3, g3=g3, n4=d4["gear_ratio"],
                g=d.get("gravity", 9.81), spline=1.0 if "spline" in d else 0.0)


@functools.lru_cache(maxsize=None)
def derivation():
    q = sp.symbols("q1:5", real=True)
    qd = sp.symbols("qd1:5", real=True)
    P = sp.symbols(NAMES, real=True)
    spl = sp.Symbol("spline", real=True)
    (L1, L2, m1, r1, J1, m2, r2, J2, m3, J3, mm2, mm3, mm4, mp, dx, dy, Jp, Jr1, Jr2, Jr3, Jr4,
     k1, k2, n3, g3, n4, g) = P
    th1, th2, d3, th4 = q
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)

    def planar(r, a):
        return sp.Matrix([r * sp.cos(a), r * sp.sin(a), 0])

    def v2(p):
        v = p.jacobian(qv) * qdv
        return (v.T * v)[0, 0]

    phi = th1 + th2 + th4
    elbow = planar(L1, th1)
    end = elbow + planar(L2, th1 + th2)
    rot = sp.Matrix([[sp.cos(phi), -sp.sin(phi), 0], [sp.sin(phi), sp.cos(phi), 0], [0, 0, 1]])
    payload = end + rot * sp.Matrix([dx, dy, 0]) + sp.Matrix([0, 0, -d3])
    w1, wf, wp = qd[0], qd[0] + qd[1], qd[0] + qd[1] + qd[3]
    h = sp.Rational(1, 2)
    T = (h * m1 * v2(planar(r1, th1)) + h * J1 * w1 ** 2 + h * mm2 * v2(elbow)
         + h * m2 * v2(elbow + planar(r2, th1 + th2)) + h * J2 * wf ** 2
         + h * (mm3 + mm4) * v2(end) + h * m3 * v2(end + sp.Matrix([0, 0, -d3]))
         + h * J3 * wp ** 2 + h * mp * v2(payload) + h * Jp * wp ** 2)
    # rotors: carrier speed + motor speed relative to the stator
    screw = n3 * (g3 * qd[2] + spl * qd[3])  # spline: the screw nut follows the shaft's turn
    T += (h * Jr1 * (k1 * qd[0]) ** 2 + h * Jr2 * (qd[0] + k2 * qd[1]) ** 2
          + h * Jr3 * (wf + screw) ** 2 + h * Jr4 * (wf + n4 * qd[3]) ** 2)
    V = -(m3 + mp) * g * d3
    Lag = T - V
    M = sp.Matrix(4, 4, lambda i, j: sp.diff(T, qd[i], qd[j]))
    bias = []
    for i in range(4):
        p_i = sp.diff(Lag, qd[i])
        bias.append(sum(sp.diff(p_i, q[j]) * qd[j] for j in range(4)) - sp.diff(Lag, q[i]))
    args = (q, qd, tuple(P) + (spl,))
    return (sp.lambdify(args, M, "numpy"), sp.lambdify(args, sp.Matrix(bias), "numpy"))


def sympy_m_b(robot, q, qd):
    p = raw_params(robot)
    pv = tuple(float(p[k]) for k in NAMES) + (p["spline"],)
    fM, fb = derivation()
    return (np.asarray(fM(tuple(q), tuple(qd), pv), float),
            np.asarray(fb(tuple(q), tuple(qd), pv), float).reshape(4))


STATES = [((0.3, -1.1, 0.02, 0.7), (0.9, -1.7, 0.05, 2.3)),
          ((-2.0, 2.4, 0.06, -3.0), (-1.2, 0.4, -0.3, -4.1)),
          ((1.0, 0.0, 0.0, 0.0), (0.0, 2.0, 0.0, 0.0))]


@pytest.mark.parametrize("spline", [None, 0.02])
@pytest.mark.parametrize("q, qd", STATES)
def test_mass_matrix_and_bias_match_the_sympy_lagrangian(paper, q, qd, spline):
    robot = plant_robot(paper, spline=spline)
    M_ref, b_ref = sympy_m_b(robot, q, qd)
    np.testing.assert_allclose(rigid4.mass_matrix(robot, q), M_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(rigid4.bias(robot, q, qd), b_ref, rtol=1e-11, atol=1e-13)


def test_offset_payload_makes_m_depend_on_theta4(paper):
    robot = plant_robot(paper)
    a = rigid4.mass_matrix(robot, [0.3, 0.5, 0.0, 0.0])
    b = rigid4.mass_matrix(robot, [0.3, 0.5, 0.0, 1.0])
    assert abs(a[0, 0] - b[0, 0]) > 1e-3


def test_zero_offset_payload_equals_mass_and_inertia_added_to_the_quill(paper):
    pay = {"mass": 1.7, "offset": [0.0, 0.0], "inertia": 4.1e-3}
    with_payload = plant_robot(paper, payload=pay)
    heavier = plant_robot(paper, payload=None).with_values({
        "links.quill.mass": paper.links.quill.mass + 1.7,
        "links.quill.inertia": paper.links.quill.inertia + 4.1e-3})
    for q, qd in STATES:
        np.testing.assert_allclose(rigid4.mass_matrix(with_payload, q),
                                   rigid4.mass_matrix(heavier, q), rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(rigid4.bias(with_payload, q, qd),
                                   rigid4.bias(heavier, q, qd), rtol=1e-14, atol=1e-15)


def test_without_theta4_motion_the_paper_block_is_the_3dof_model(paper):
    """theta4' = 0 and no payload: the (theta1, theta2, d3) block is dynamics.mass_matrix."""
    from scarasim.model import dynamics

    robot = plant_robot(paper, payload=None, drive4=False)
    q, qd = (0.4, -0.9, 0.03, 1.2), (1.1, -0.6, 0.2, 0.0)
    np.testing.assert_allclose(rigid4.mass_matrix(robot, q)[:3, :3],
                               dynamics.mass_matrix(paper, q), rtol=1e-13)
    np.testing.assert_allclose(rigid4.bias(robot, q, qd)[:3], dynamics.bias(paper, q, qd),
                               rtol=1e-13, atol=1e-15)


def test_spline_couples_the_screw_rotor_to_theta4(paper):
    robot = plant_robot(paper, spline=0.02)
    G = rigid4.transmission(robot)
    assert G[2, 2] == pytest.approx(2.5 * 2 * math.pi / 0.02)
    assert G[2, 3] == 2.5 and G[3, 3] == 37.0
