"""scarasim.dynamics against an independent Lagrange derivation (tests/_lagrange.py).

The equations of motion are derived with sympy from the bodies' energies (docs/model.md "Rigid-body
dynamics"), never from dynamics.py's formulas, and compared at random states with
``robot.inverse_dynamics``, ``robot.mass_matrix``, ``robot.bias``, ``forward_dynamics`` and
``kinetic_energy``, with the rotor coupling on and off, for the paper robot and for a robot
whose parameters are all different from each other.
"""

from __future__ import annotations


import numpy as np
import pytest

from scarasim import load_robot
from scarasim.model import dynamics as dyn

RTOL = 1e-10
N_STATES = 60


import _lagrange as lag  # noqa: E402  (tests/ is on sys.path: conftest.py)


@pytest.fixture(scope="module")
def derivations():
    """Lambdified equations of motion, once per module: {coupling: Derived}."""
    return {True: lag.derived(True), False: lag.derived(False)}


@pytest.fixture(scope="module")
def robots():
    paper = load_robot("paper")
    return {"paper": paper, "asym": paper.with_values(lag.ASYM_VALUES)}


def _states(seed, n=N_STATES):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-2.6, 2.6),
                      rng.uniform(0.0, 0.075), rng.uniform(-6.0, 6.0)])
        qd = np.concatenate([rng.uniform(-4.0, 4.0, 2), rng.uniform(-0.3, 0.3, 1),
                             rng.uniform(-5.0, 5.0, 1)])
        qdd = np.concatenate([rng.uniform(-20.0, 20.0, 2), rng.uniform(-2.0, 2.0, 1),
                              rng.uniform(-5.0, 5.0, 1)])
        yield q, qd, qdd


def _assert_rel(actual, expected, rtol=RTOL):
    """|actual - expected| <= rtol * max|expected| (relative to the size of the quantity)."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape
    scale = float(np.max(np.abs(expected)))
    assert scale > 0
    err = float(np.max(np.abs(actual - expected)))
    assert err <= rtol * scale, f"max error {err:.3e} > {rtol:g} * {scale:.3e}"


ROBOTS = ["paper", "asym"]
COUPLING = [True, False]


def test_asymmetric_robot_is_asymmetric(robots):
    """The second robot really has pairwise different parameters (else symmetric mistakes,
    e.g. r1 for r2 or k1 for k2, could go unnoticed)."""
    p = lag.robot_params(robots["asym"])
    vals = [v for k, v in p.items()]
    assert len(set(vals)) == len(vals)
    assert p["k3"] == pytest.approx(2 / 0.023)
    assert p["Jr1"] == pytest.approx(4.1e-6 + 1.9e-6)


@pytest.mark.parametrize("coupling", COUPLING)
@pytest.mark.parametrize("name", ROBOTS)
def test_inverse_dynamics_matches_lagrange(robots, derivations, name, coupling):
    robot, der = robots[name], derivations[coupling]
    p = lag.robot_params(robot)
    for q, qd, qdd in _states(1):
        _assert_rel(robot.inverse_dynamics(q, qd, qdd, rotor_coupling=coupling),
                    der.tau(p, q, qd, qdd))


@pytest.mark.parametrize("coupling", COUPLING)
@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_matches_lagrange(robots, derivations, name, coupling):
    robot, der = robots[name], derivations[coupling]
    p = lag.robot_params(robot)
    for q, _, _ in _states(2):
        _assert_rel(robot.mass_matrix(q, rotor_coupling=coupling), der.M(p, q))


@pytest.mark.parametrize("name", ROBOTS)
def test_bias_matches_lagrange(robots, derivations, name):
    """The rotors' kinetic energy does not depend on q: the bias is the same either way."""
    robot = robots[name]
    p = lag.robot_params(robot)
    for q, qd, _ in _states(3):
        for coupling in COUPLING:
            _assert_rel(robot.bias(q, qd), derivations[coupling].bias(p, q, qd))


@pytest.mark.parametrize("name", ROBOTS)
def test_gravity_term(robots, derivations, name):
    """At rest the joints carry only the quill's weight: tau = (0, 0, -m3 g)."""
    robot = robots[name]
    p = lag.robot_params(robot)
    q = np.array([0.4, -1.1, 0.03, 0.0])
    expected = {"paper": -0.4 * 9.81, "asym": -0.53 * 9.79}[name]
    np.testing.assert_allclose(robot.bias(q, np.zeros(4)), [0.0, 0.0, expected], atol=1e-14)
    np.testing.assert_allclose(derivations[True].G(p, q), [0.0, 0.0, expected], atol=1e-14)


@pytest.mark.parametrize("coupling", COUPLING)
@pytest.mark.parametrize("name", ROBOTS)
def test_forward_dynamics_matches_lagrange(robots, derivations, name, coupling):
    robot, der = robots[name], derivations[coupling]
    p = lag.robot_params(robot)
    for q, qd, qdd in _states(4, 30):
        tau = der.tau(p, q, qd, qdd)
        _assert_rel(robot.forward_dynamics(q, qd, tau, rotor_coupling=coupling), qdd[:3],
                    rtol=1e-9)


@pytest.mark.parametrize("coupling", COUPLING)
@pytest.mark.parametrize("name", ROBOTS)
def test_kinetic_energy_matches_lagrange(robots, derivations, name, coupling):
    robot, der = robots[name], derivations[coupling]
    p = lag.robot_params(robot)
    for q, qd, _ in _states(5, 30):
        _assert_rel(dyn.kinetic_energy(robot, q, qd, rotor_coupling=coupling), der.T(p, q, qd))


@pytest.mark.parametrize("name", ROBOTS)
def test_coupling_switch_is_seen_at_this_tolerance(robots, derivations, name):
    """The rotor cross terms are small (Jr ~ 4e-6 kg m^2) but far above the 1e-10 tolerance,
    so the comparisons above do tell the two settings apart."""
    robot = robots[name]
    q = np.array([0.3, 0.8, 0.01, 0.0])
    on, off = robot.mass_matrix(q), robot.mass_matrix(q, rotor_coupling=False)
    assert np.max(np.abs(on - off)) > 1e3 * RTOL * np.max(np.abs(on))
    p = lag.robot_params(robot)
    # the library's coupled matrix is not the derivation's uncoupled one
    assert np.max(np.abs(on - derivations[False].M(p, q))) > 1e3 * RTOL * np.max(np.abs(on))


def test_paper_robot_hand_values(robots):
    """A few entries of the paper robot by hand (docs/model.md's parameter table).

    At theta2 = pi/2 (c2 = 0), rotor coupling on, Jr = Jm + Jg:
    M22 = J2 + m2 r2^2 + (m3 + mm3) L2^2 + J3 + Jr2 k2^2 + Jr3
        = 0.00225 + 1.2*0.075^2 + 0.75*0.15^2 + 2e-5 + 4.3e-6*220^2 + 3.3e-6
    M33 = m3 + Jr3 k3^2 = 0.4 + 3.3e-6 * (2/0.03)^2;  M13 = M23 = Jr3 k3 = 3.3e-6 * (2/0.03)
    """
    M = robots["paper"].mass_matrix([0.0, np.pi / 2, 0.0, 0.0])
    M22 = 0.00225 + 1.2 * 0.075 ** 2 + 0.75 * 0.15 ** 2 + 2e-5 + 4.3e-6 * 220 ** 2 + 3.3e-6
    assert M[1, 1] == pytest.approx(M22, rel=1e-12)
    assert M[2, 2] == pytest.approx(0.4 + 3.3e-6 * (2 / 0.03) ** 2, rel=1e-12)
    assert M[0, 2] == pytest.approx(3.3e-6 * (2 / 0.03), rel=1e-12)
    assert M[1, 2] == pytest.approx(3.3e-6 * (2 / 0.03), rel=1e-12)
