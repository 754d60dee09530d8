"""Independent Lagrange derivation of the SCARA dynamics (docs/model.md "Rigid-body dynamics").

Shared by the dynamics tests (not a test module itself).  Nothing here comes from
``scarasim.dynamics``: the equations of motion are derived with sympy from the kinetic and
potential energies of the bodies in docs/model.md's table, and the parameters are read from the raw
robot file (``robot.to_dict()``), not from the library's derived properties (``Drive.k``,
``Drive.Jr``).

Bodies (all joint axes vertical; q = (theta1, theta2, d3), d3 grows downward):

* main arm: mass m1, centre of mass at r1 from joint 1, J1 about its vertical axis, turns
  with theta1;
* motor-2 stator: point mass mm2 at the elbow (L1 from joint 1);
* fore arm: m2, centre of mass r2 from the elbow, J2, turns with theta1 + theta2;
* motor-3 stator: point mass mm3 at the fore-arm end (L2 from the elbow), does not move with d3;
* quill + tool: m3 at the fore-arm end, moves vertically with d3, J3 turns with theta1 + theta2;
* rotors (motor + gearbox input), inertia Jr_i = Jm_i + Jg_i, absolute speeds
  k1 theta1', theta1' + k2 theta2', theta1' + theta2' + k3 d3' (k1 = gr1, k2 = gr2, k3 = 2 / D).

Potential energy: -m3 g d3.  With ``coupling=False`` each rotor keeps only
``Jr_i k_i^2 q_i'^2 / 2`` (the "armature" model of Pinocchio and MuJoCo).
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

PARAM_NAMES = ("L1", "L2", "m1", "r1", "J1", "m2", "r2", "J2", "m3", "J3", "mm2", "mm3",
               "Jr1", "Jr2", "Jr3", "k1", "k2", "k3", "g")

# A robot with asymmetric parameters (no two alike), built from the paper preset with
# ``robot.with_values(ASYM_VALUES)``.  drives.1.stator_mass sits on the base and must not
# enter the dynamics.
ASYM_VALUES = {
    "gravity": 9.79,
    "geometry.L1": 0.31,
    "geometry.L2": 0.17,
    "links.main_arm.mass": 2.7,
    "links.main_arm.com": 0.137,
    "links.main_arm.inertia": 0.0193,
    "links.fore_arm.mass": 1.45,
    "links.fore_arm.com": 0.061,
    "links.fore_arm.inertia": 0.0047,
    "links.quill.mass": 0.53,
    "links.quill.inertia": 3.1e-5,
    "drives.1.gear_ratio": 73.0,
    "drives.1.Jm": 4.1e-6,
    "drives.1.Jg": 1.9e-6,
    "drives.1.stator_mass": 0.8,
    "drives.2.gear_ratio": 157.0,
    "drives.2.Jm": 2.6e-6,
    "drives.2.Jg": 0.7e-6,
    "drives.2.stator_mass": 0.41,
    "drives.3.worm_wheel_diameter": 0.023,
    "drives.3.Jm": 5.3e-6,
    "drives.3.Jg": 0.45e-6,
    "drives.3.stator_mass": 0.29,
}


def robot_params(robot) -> dict[str, float]:
    """The physical parameters, read from the raw robot file (SI units)."""
    d = robot.to_dict()
    g, lk, dr = d["geometry"], d["links"], d["drives"]

    def jr(j):
        return float(dr[j]["Jm"]) + float(dr[j].get("Jg", 0.0))

    return dict(
        L1=g["L1"], L2=g["L2"],
        m1=lk["main_arm"]["mass"], r1=lk["main_arm"]["com"], J1=lk["main_arm"]["inertia"],
        m2=lk["fore_arm"]["mass"], r2=lk["fore_arm"]["com"], J2=lk["fore_arm"]["inertia"],
        m3=lk["quill"]["mass"], J3=lk["quill"]["inertia"],
        mm2=dr["2"].get("stator_mass", 0.0), mm3=dr["3"].get("stator_mass", 0.0),
        Jr1=jr("1"), Jr2=jr("2"), Jr3=jr("3"),
        k1=dr["1"]["gear_ratio"], k2=dr["2"]["gear_ratio"],
        k3=2.0 / dr["3"]["worm_wheel_diameter"],  # eq. 51: w_m = 2 d3' / D
        g=d.get("gravity", 9.81),
    )


class Derived:
    """Lambdified equations of motion of one rotor setting; every method takes the parameter
    dict of :func:`robot_params` and length-3 vectors."""

    def __init__(self, coupling: bool):
        q = sp.symbols("q1:4", real=True)
        qd = sp.symbols("qd1:4", real=True)
        qdd = sp.symbols("qdd1:4", real=True)
        P = sp.symbols(PARAM_NAMES, real=True)
        (L1, L2, m1, r1, J1, m2, r2, J2, m3, J3, mm2, mm3,
         Jr1, Jr2, Jr3, k1, k2, k3, g) = P
        th1, th2, d3 = q
        qv = sp.Matrix(q)
        qdv = sp.Matrix(qd)

        def planar(r, a):
            return sp.Matrix([r * sp.cos(a), r * sp.sin(a), 0])

        # positions of the centres of mass (z up; d3 moves the quill down)
        p_c1 = planar(r1, th1)
        p_elbow = planar(L1, th1)
        p_c2 = p_elbow + planar(r2, th1 + th2)
        p_end = p_elbow + planar(L2, th1 + th2)
        p_quill = p_end + sp.Matrix([0, 0, -d3])

        def v2(p):  # |velocity|^2 by the chain rule
            v = p.jacobian(qv) * qdv
            return (v.T * v)[0, 0]

        w_main = qd[0]              # absolute angular speed of the main arm
        w_fore = qd[0] + qd[1]      # fore arm and quill
        half = sp.Rational(1, 2)
        T = (half * m1 * v2(p_c1) + half * J1 * w_main ** 2
             + half * mm2 * v2(p_elbow)
             + half * m2 * v2(p_c2) + half * J2 * w_fore ** 2
             + half * mm3 * v2(p_end)
             + half * m3 * v2(p_quill) + half * J3 * w_fore ** 2)
        if coupling:
            T += (half * Jr1 * (k1 * qd[0]) ** 2
                  + half * Jr2 * (qd[0] + k2 * qd[1]) ** 2
                  + half * Jr3 * (qd[0] + qd[1] + k3 * qd[2]) ** 2)
        else:
            T += half * (Jr1 * k1 ** 2 * qd[0] ** 2 + Jr2 * k2 ** 2 * qd[1] ** 2
                         + Jr3 * k3 ** 2 * qd[2] ** 2)
        V = -m3 * g * d3
        Lag = T - V

        # d/dt dL/dqd_i - dL/dq_i, with d/dt by the chain rule (L has no explicit t)
        tau = []
        for i in range(3):
            p_i = sp.diff(Lag, qd[i])
            dt = sum(sp.diff(p_i, q[j]) * qd[j] + sp.diff(p_i, qd[j]) * qdd[j]
                     for j in range(3))
            tau.append(sp.expand(dt - sp.diff(Lag, q[i])))
        tau = sp.Matrix(tau)
        M = sp.Matrix(3, 3, lambda i, j: sp.expand(sp.diff(T, qd[i], qd[j])))
        G = sp.Matrix([sp.diff(V, q[i]) for i in range(3)])
        bias = tau.subs({a: 0 for a in qdd})
        # Christoffel symbols of the first kind: C_ij = sum_k Gamma_ijk qd_k
        C = sp.Matrix(3, 3, lambda i, j: sp.expand(sum(
            half * (sp.diff(M[i, j], q[k]) + sp.diff(M[i, k], q[j]) - sp.diff(M[j, k], q[i]))
            * qd[k] for k in range(3))))
        Mdot = sp.Matrix(3, 3, lambda i, j: sum(sp.diff(M[i, j], q[k]) * qd[k]
                                                for k in range(3)))
        self.exprs = dict(T=T, V=V, tau=tau, M=M, G=G, bias=bias, C=C, Mdot=Mdot)

        args = (q, qd, qdd, P)
        self._f = {k: sp.lambdify(args, e, "numpy") for k, e in self.exprs.items()}

    def _call(self, name, p, q, qd=(0, 0, 0), qdd=(0, 0, 0)):
        pv = tuple(float(p[k]) for k in PARAM_NAMES)
        out = self._f[name](tuple(map(float, q[:3])), tuple(map(float, qd[:3])),
                            tuple(map(float, qdd[:3])), pv)
        return np.asarray(out, dtype=float)

    def tau(self, p, q, qd, qdd):
        return self._call("tau", p, q, qd, qdd).reshape(3)

    def M(self, p, q):
        return self._call("M", p, q).reshape(3, 3)

    def bias(self, p, q, qd):
        return self._call("bias", p, q, qd).reshape(3)

    def G(self, p, q):
        return self._call("G", p, q).reshape(3)

    def C(self, p, q, qd):
        return self._call("C", p, q, qd).reshape(3, 3)

    def Mdot(self, p, q, qd):
        return self._call("Mdot", p, q, qd).reshape(3, 3)

    def T(self, p, q, qd):
        return float(self._call("T", p, q, qd))


@functools.lru_cache(maxsize=None)
def derived(coupling: bool) -> Derived:
    return Derived(coupling)
