"""Structural properties of scarasim.dynamics (hypothesis).

* M(q) symmetric positive definite;
* the Coriolis part of ``bias`` is the Christoffel form of M (finite differences of the
  library's own M), and Mdot - 2 C is skew-symmetric (C from the sympy derivation in
  tests/_lagrange.py, Mdot by finite differences of the library's M);
* a free motion (no gravity, no drives, no friction) keeps its kinetic energy;
* vectorization, length-3 / length-4 q, forward(inverse(qdd)) = qdd;
* the paper's b-coefficients (eq. 42-44) rebuild tau;
* a robot without inertial data (cobra600) raises MissingDataError naming [links].
"""

from __future__ import annotations


import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

import scarasim
from scarasim.model import dynamics as dyn
from scarasim import load_robot


import _lagrange as lag  # noqa: E402  (tests/ is on sys.path: conftest.py)

_PAPER = load_robot("paper")
ROBOTS = {"paper": _PAPER, "asym": _PAPER.with_values(lag.ASYM_VALUES)}
NAMES = list(ROBOTS)
COUPLING = [True, False]


@pytest.fixture(scope="module")
def derivations():
    return {True: lag.derived(True), False: lag.derived(False)}


def _f(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


q_st = st.tuples(_f(-np.pi, np.pi), _f(-2.6, 2.6), _f(0.0, 0.075), _f(-6.0, 6.0)).map(np.array)
qd_st = st.tuples(_f(-4, 4), _f(-4, 4), _f(-0.3, 0.3), _f(-5, 5)).map(np.array)
qdd_st = st.tuples(_f(-20, 20), _f(-20, 20), _f(-2, 2), _f(-5, 5)).map(np.array)

FAST = settings(max_examples=40, deadline=None)


def _rel_err(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b))) / max(float(np.max(np.abs(b))), 1e-300)


# ------------------------------------------------------------------------------- M(q)


@pytest.mark.parametrize("coupling", COUPLING)
@pytest.mark.parametrize("name", NAMES)
@FAST
@given(q=q_st)
def test_mass_matrix_symmetric_positive_definite(name, coupling, q):
    M = ROBOTS[name].mass_matrix(q, rotor_coupling=coupling)
    assert M.shape == (3, 3)
    np.testing.assert_array_equal(M, M.T)
    eig = np.linalg.eigvalsh(M)
    assert eig.min() > 0
    np.linalg.cholesky(M)  # raises if not positive definite


def _dM_dq(robot, q, coupling, eps=1e-5):
    """dM/dq_k by central differences of the library's M: array [k, i, j]."""
    out = np.empty((3, 3, 3))
    for k in range(3):
        dq = np.zeros(4)
        dq[k] = eps
        out[k] = (robot.mass_matrix(q + dq, rotor_coupling=coupling)
                  - robot.mass_matrix(q - dq, rotor_coupling=coupling)) / (2 * eps)
    return out


@pytest.mark.parametrize("name", NAMES)
@FAST
@given(q=q_st, qd=qd_st)
def test_coriolis_is_christoffel_form_of_M(name, q, qd):
    """bias(q, qd) - bias(q, 0) = sum_jk Gamma_ijk qd_j qd_k with
    Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2 from finite differences of the
    library's own mass matrix: bias and M describe the same Lagrangian."""
    robot = ROBOTS[name]
    dM = _dM_dq(robot, q, True)  # [k, i, j] = dM_ij / dq_k
    gamma = 0.5 * (np.einsum("kij->ijk", dM) + np.einsum("jik->ijk", dM)
                   - np.einsum("ijk->ijk", dM))
    v = qd[:3]
    cor = np.einsum("ijk,j,k->i", gamma, v, v)
    lib = robot.bias(q, qd) - robot.bias(q, np.zeros(4))
    # the finite-difference error of dM is ~1e-16 |M| / eps: scale by |M| |qd|^2
    scale = float(np.max(np.abs(robot.mass_matrix(q)))) * float(np.max(np.abs(v))) ** 2
    assert np.max(np.abs(lib - cor)) <= 1e-9 * scale


@pytest.mark.parametrize("coupling", COUPLING)
@pytest.mark.parametrize("name", NAMES)
@FAST
@given(q=q_st, qd=qd_st)
def test_Mdot_minus_2C_skew_symmetric(derivations, name, coupling, q, qd):
    """Mdot (finite differences of the library's M) - 2 C (Christoffel C of the sympy
    derivation) is skew-symmetric, and C qd + G is the library's bias."""
    robot = ROBOTS[name]
    p = lag.robot_params(robot)
    dM = _dM_dq(robot, q, coupling)
    Mdot = np.einsum("kij,k->ij", dM, qd[:3])
    C = derivations[coupling].C(p, q, qd)
    S = Mdot - 2 * C
    # the finite-difference error of dM is ~1e-16 |M| / eps: scale by |M| |qd|
    scale = (float(np.max(np.abs(robot.mass_matrix(q, rotor_coupling=coupling))))
             * float(np.max(np.abs(qd[:3]))))
    assert np.max(np.abs(S + S.T)) <= 1e-9 * scale
    # the analytic Mdot of the derivation agrees with the finite differences
    assert np.max(np.abs(derivations[coupling].Mdot(p, q, qd) - Mdot)) <= 1e-9 * scale
    tau_c = C @ qd[:3] + derivations[coupling].G(p, q)
    assert _rel_err(robot.bias(q, qd), tau_c) < 1e-10


# ------------------------------------------------------------------------------- energy


@pytest.mark.parametrize("coupling", COUPLING)
# no shrinking: each example integrates for 5 s, shrinking a failure would take minutes
@settings(max_examples=5, deadline=None,
          phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(q0=q_st, qd0=qd_st.filter(lambda v: np.linalg.norm(v[:3]) > 0.5))
def test_free_motion_keeps_kinetic_energy(coupling, q0, qd0):
    """No gravity, no drives (tau = 0), no friction: T = qd' M qd / 2 is a constant of the
    motion.  DOP853, rtol = atol = 1e-12, 5 s."""
    from scipy.integrate import solve_ivp

    robot = ROBOTS["asym"].with_values({"gravity": 0.0})
    assert robot.gravity == 0.0
    np.testing.assert_array_equal(robot.bias([0.1, 0.2, 0.03, 0], np.zeros(4)), np.zeros(3))
    zero = np.zeros(3)

    def rhs(_t, y):
        return np.concatenate([y[3:], robot.forward_dynamics(y[:3], y[3:], zero,
                                                             rotor_coupling=coupling)])

    y0 = np.concatenate([q0[:3], qd0[:3]])
    sol = solve_ivp(rhs, (0.0, 5.0), y0, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=np.linspace(0.0, 5.0, 51))
    assert sol.success
    T = dyn.kinetic_energy(robot, sol.y[:3].T, sol.y[3:].T, rotor_coupling=coupling)
    assert T.shape == (51,)
    assert T[0] > 0
    assert np.max(np.abs(T - T[0])) / T[0] < 1e-9
    # the motion is not trivial: the arm turns (|theta'| > 0.4 rad/s at the start)
    assert np.max(np.ptp(sol.y[:2], axis=1)) > 0.1


# ------------------------------------------------------------------------------- shapes


@pytest.mark.parametrize("coupling", COUPLING)
def test_batches_match_per_element_calls(coupling):
    robot = ROBOTS["asym"]
    rng = np.random.default_rng(7)
    shape = (4, 5)
    q = rng.uniform(-2, 2, shape + (4,))
    qd = rng.uniform(-3, 3, shape + (4,))
    qdd = rng.uniform(-10, 10, shape + (4,))
    M = robot.mass_matrix(q, rotor_coupling=coupling)
    b = robot.bias(q, qd)
    tau = robot.inverse_dynamics(q, qd, qdd, rotor_coupling=coupling)
    acc = robot.forward_dynamics(q, qd, tau, rotor_coupling=coupling)
    T = dyn.kinetic_energy(robot, q, qd, rotor_coupling=coupling)
    assert M.shape == shape + (3, 3)
    assert b.shape == tau.shape == acc.shape == shape + (3,)
    assert T.shape == shape
    for idx in np.ndindex(*shape):
        np.testing.assert_allclose(M[idx], robot.mass_matrix(q[idx], rotor_coupling=coupling),
                                   rtol=1e-14, atol=0)
        np.testing.assert_allclose(b[idx], robot.bias(q[idx], qd[idx]), rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(
            tau[idx], robot.inverse_dynamics(q[idx], qd[idx], qdd[idx], rotor_coupling=coupling),
            rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(
            acc[idx], robot.forward_dynamics(q[idx], qd[idx], tau[idx], rotor_coupling=coupling),
            rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            T[idx], dyn.kinetic_energy(robot, q[idx], qd[idx], rotor_coupling=coupling),
            rtol=1e-14)
        np.testing.assert_allclose(acc[idx], qdd[idx][:3], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", NAMES)
@FAST
@given(q=q_st, qd=qd_st, qdd=qdd_st)
def test_length_4_and_length_3_agree(name, q, qd, qdd):
    """theta4 carries no dynamics: its value, rate and acceleration change nothing."""
    robot = ROBOTS[name]
    q4, qd4, qdd4 = q.copy(), qd.copy(), qdd.copy()
    q4[3], qd4[3], qdd4[3] = 123.0, -45.0, 6.0
    np.testing.assert_array_equal(robot.mass_matrix(q4), robot.mass_matrix(q[:3]))
    np.testing.assert_array_equal(robot.bias(q4, qd4), robot.bias(q[:3], qd[:3]))
    np.testing.assert_array_equal(robot.inverse_dynamics(q4, qd4, qdd4),
                                  robot.inverse_dynamics(q[:3], qd[:3], qdd[:3]))
    tau = robot.inverse_dynamics(q, qd, qdd)
    np.testing.assert_array_equal(robot.forward_dynamics(q4, qd4, tau),
                                  robot.forward_dynamics(q[:3], qd[:3], tau))
    np.testing.assert_array_equal(dyn.kinetic_energy(robot, q4, qd4),
                                  dyn.kinetic_energy(robot, q[:3], qd[:3]))


@pytest.mark.parametrize("coupling", COUPLING)
@pytest.mark.parametrize("name", NAMES)
@FAST
@given(q=q_st, qd=qd_st, qdd=qdd_st)
def test_forward_inverts_inverse(name, coupling, q, qd, qdd):
    robot = ROBOTS[name]
    tau = robot.inverse_dynamics(q, qd, qdd, rotor_coupling=coupling)
    acc = robot.forward_dynamics(q, qd, tau, rotor_coupling=coupling)
    # absolute floor: tau - bias cancels the gravity and velocity terms (~1 N) in double
    np.testing.assert_allclose(acc, qdd[:3], rtol=1e-9,
                               atol=1e-9 * np.max(np.abs(qdd[:3])) + 1e-12)


@pytest.mark.parametrize("bad", [[0.1, 0.2], [0.1, 0.2, 0.3, 0.4, 0.5], 0.3])
def test_wrong_length_raises_input_error(bad):
    robot = ROBOTS["paper"]
    with pytest.raises(scarasim.InputError):
        robot.mass_matrix(bad)
    with pytest.raises(scarasim.InputError):
        robot.bias(bad, bad)
    with pytest.raises(scarasim.InputError):
        robot.inverse_dynamics(bad, bad, bad)


# ------------------------------------------------------------------------------- paper's b's


@pytest.mark.parametrize("name", NAMES)
@FAST
@given(q=q_st, qd=qd_st, qdd=qdd_st)
def test_paper_coefficients_rebuild_tau(derivations, name, q, qd, qdd):
    """eq. 42-44: tau1 = b11 th1'' + b12 th2'' + b13 d3'' - b14 th1' th2' - b15 th2'^2,
    tau2 = b21 th1'' + b22 th2'' + b23 d3'' + b24 th1'^2, tau3 = b31 th1'' + b32 th2''
    + b33 d3'' - b34."""
    robot = ROBOTS[name]
    b = robot.paper_coefficients(q)
    assert b["b14"] == pytest.approx(2 * b["b15"], rel=1e-15, abs=0)
    assert b["b15"] == b["b24"]
    assert b["b12"] == b["b21"] and b["b13"] == b["b31"] and b["b23"] == b["b32"]
    a1, a2, a3 = qdd[:3]
    w1, w2 = qd[:2]
    tau = np.array([
        b["b11"] * a1 + b["b12"] * a2 + b["b13"] * a3 - b["b14"] * w1 * w2 - b["b15"] * w2 ** 2,
        b["b21"] * a1 + b["b22"] * a2 + b["b23"] * a3 + b["b24"] * w1 ** 2,
        b["b31"] * a1 + b["b32"] * a2 + b["b33"] * a3 - b["b34"],
    ])
    lib = robot.inverse_dynamics(q, qd, qdd)
    assert _rel_err(tau, lib) < 1e-12
    # and against the sympy derivation (coupling on: the paper's full model)
    p = lag.robot_params(robot)
    assert _rel_err(tau, derivations[True].tau(p, q, qd, qdd)) < 1e-10
    # b15 = h is the centrifugal coefficient: tau2 = h th1'^2 at qdd = 0, th2' = d3' = 0
    h = derivations[True].bias(p, q, [1.0, 0.0, 0.0])[1]
    assert float(b["b15"]) == pytest.approx(h, rel=1e-10, abs=1e-14)
    assert float(b["b34"]) == pytest.approx(p["m3"] * p["g"], rel=1e-14)


def test_paper_coefficients_hand_values_and_batch():
    """Paper robot, theta2 = pi/2: h = L1 (m2 r2 + (m3 + mm3) L2) = 0.25 (1.2*0.075 + 0.75*0.15)
    = 0.050625 (the centripetal pull of the fore-arm masses, levered about the elbow);
    b34 = m3 g = 0.4 * 9.81 = 3.924."""
    robot = ROBOTS["paper"]
    b = robot.paper_coefficients([0.0, np.pi / 2, 0.0, 0.0])
    assert float(b["b15"]) == pytest.approx(0.050625, rel=1e-12)
    assert float(b["b14"]) == pytest.approx(0.10125, rel=1e-12)
    assert float(b["b34"]) == pytest.approx(3.924, rel=1e-14)
    qs = np.random.default_rng(3).uniform(-2, 2, (6, 2, 4))
    bb = robot.paper_coefficients(qs)
    for key, val in bb.items():
        assert val.shape == (6, 2), key
    for idx in np.ndindex(6, 2):
        one = robot.paper_coefficients(qs[idx])
        for key in bb:
            assert bb[key][idx] == pytest.approx(float(one[key]), rel=1e-14, abs=1e-300)


# ------------------------------------------------------------------------------- missing data


@pytest.mark.parametrize("call", [
    lambda r: r.mass_matrix([0, 0, 0, 0]),
    lambda r: r.inverse_dynamics([0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]),
    lambda r: r.forward_dynamics([0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0]),
    lambda r: r.bias([0, 0, 0, 0], [0, 0, 0, 0]),
    lambda r: r.paper_coefficients([0, 0, 0, 0]),
    lambda r: dyn.kinetic_energy(r, [0, 0, 0, 0], [0, 0, 0, 0]),
], ids=["mass_matrix", "inverse_dynamics", "forward_dynamics", "bias", "paper_coefficients",
        "kinetic_energy"])
def test_cobra600_has_no_inertial_data(call):
    robot = load_robot("cobra600")
    with pytest.raises(scarasim.MissingDataError) as info:
        call(robot)
    msg = str(info.value)
    assert "[links]" in msg
    assert "[drives]" in msg
    assert "cobra600" in msg
