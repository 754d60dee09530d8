"""scarasim.dynamics (rotor_coupling=False) against Pinocchio and MuJoCo.

Both engines model a rotor only as "armature" (Jr k^2 added to the joint's diagonal inertia),
which is exactly scarasim's ``rotor_coupling=False``.  The models are built here, body by body,
from the raw robot file (docs/model.md's body table):

* joint 1 (revolute z, at the origin): main arm (m1, com (r1, 0, 0), Izz = J1) and the
  motor-2 stator (point mass mm2 at (L1, 0, 0));
* joint 2 (revolute z, at (L1, 0, 0) of joint 1): fore arm (m2, com (r2, 0, 0), Izz = J2) and
  the motor-3 stator (point mass mm3 at (L2, 0, 0));
* joint 3 (prismatic along -z: d3 grows downward, at (L2, 0, 0) of joint 2): quill (m3, Izz = J3).

All axes are vertical, so Ixx and Iyy never enter; they are set to physical values (a rod along
x: small Ixx, Iyy = Izz; the triangle inequality holds).
"""

from __future__ import annotations


import numpy as np
import pytest

from scarasim import load_robot

TOL = 1e-9


import _lagrange as lag  # noqa: E402  (tests/ is on sys.path: conftest.py)

ROBOTS = ["paper", "asym"]


@pytest.fixture(scope="module")
def robots():
    paper = load_robot("paper")
    return {"paper": paper, "asym": paper.with_values(lag.ASYM_VALUES)}


def _rod_inertia(J):
    """Diagonal (Ixx, Iyy, Izz) of a slender rod along x with Izz = J."""
    return np.array([0.1 * J, J, J])


def _armature(p):
    return np.array([p["Jr1"] * p["k1"] ** 2, p["Jr2"] * p["k2"] ** 2, p["Jr3"] * p["k3"] ** 2])


def _states(seed, n=40):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-2.6, 2.6), rng.uniform(0, 0.075)])
        qd = np.array([rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-0.3, 0.3)])
        qdd = np.array([rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-2, 2)])
        yield q, qd, qdd


def _assert_rel(actual, expected, tol=TOL):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape
    scale = float(np.max(np.abs(expected)))
    err = float(np.max(np.abs(actual - expected)))
    assert err <= tol * scale, f"max error {err:.3e} > {tol:g} * {scale:.3e}"


# ------------------------------------------------------------------------------- Pinocchio


def _pinocchio_model(robot):
    pin = pytest.importorskip("pinocchio")
    p = lag.robot_params(robot)
    model = pin.Model()
    I3, zero = np.eye(3), np.zeros(3)

    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "theta1")
    model.appendBodyToJoint(
        j1, pin.Inertia(p["m1"], np.array([p["r1"], 0, 0]), np.diag(_rod_inertia(p["J1"]))),
        pin.SE3.Identity())
    model.appendBodyToJoint(  # motor-2 stator, a point mass at the elbow
        j1, pin.Inertia(p["mm2"], np.array([p["L1"], 0, 0]), np.zeros((3, 3))),
        pin.SE3.Identity())

    j2 = model.addJoint(j1, pin.JointModelRZ(), pin.SE3(I3, np.array([p["L1"], 0, 0])), "theta2")
    model.appendBodyToJoint(
        j2, pin.Inertia(p["m2"], np.array([p["r2"], 0, 0]), np.diag(_rod_inertia(p["J2"]))),
        pin.SE3.Identity())
    model.appendBodyToJoint(  # motor-3 stator, at the fore-arm end, does not move with d3
        j2, pin.Inertia(p["mm3"], np.array([p["L2"], 0, 0]), np.zeros((3, 3))),
        pin.SE3.Identity())

    # d3 grows downward: a prismatic joint along -z
    j3 = model.addJoint(j2, pin.JointModelPrismaticUnaligned(np.array([0.0, 0.0, -1.0])),
                        pin.SE3(I3, np.array([p["L2"], 0, 0])), "d3")
    model.appendBodyToJoint(
        j3, pin.Inertia(p["m3"], zero, np.diag([p["J3"], p["J3"], p["J3"]])), pin.SE3.Identity())

    model.armature = _armature(p)
    model.gravity.linear = np.array([0.0, 0.0, -p["g"]])
    return pin, model, model.createData()


@pytest.mark.parametrize("name", ROBOTS)
def test_inverse_dynamics_vs_pinocchio_rnea(robots, name):
    robot = robots[name]
    pin, model, data = _pinocchio_model(robot)
    for q, qd, qdd in _states(11):
        _assert_rel(robot.inverse_dynamics(q, qd, qdd, rotor_coupling=False),
                    pin.rnea(model, data, q, qd, qdd))


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_dynamics_vs_pinocchio_aba(robots, name):
    robot = robots[name]
    pin, model, data = _pinocchio_model(robot)
    rng = np.random.default_rng(12)
    for q, qd, _ in _states(13):
        tau = np.array([rng.uniform(-5, 5), rng.uniform(-2, 2), rng.uniform(-10, 10)])
        _assert_rel(robot.forward_dynamics(q, qd, tau, rotor_coupling=False),
                    pin.aba(model, data, q, qd, tau))


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_vs_pinocchio_crba(robots, name):
    robot = robots[name]
    pin, model, data = _pinocchio_model(robot)
    for q, _, _ in _states(14, 20):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        _assert_rel(robot.mass_matrix(q, rotor_coupling=False), M)


@pytest.mark.parametrize("name", ROBOTS)
def test_pinocchio_quill_moves_down(robots, name):
    """Set-up check: d3 > 0 lowers the quill frame (docs/model.md: d3 grows downward)."""
    robot = robots[name]
    pin, model, data = _pinocchio_model(robot)
    pin.forwardKinematics(model, data, np.array([0.0, 0.0, 0.05]))
    assert data.oMi[3].translation[2] == pytest.approx(-0.05, abs=1e-15)


# ------------------------------------------------------------------------------- MuJoCo


def _mjcf(robot) -> str:
    p = lag.robot_params(robot)
    a = _armature(p)

    def f(x):
        return repr(float(x))

    def vec(v):
        return " ".join(f(x) for x in v)

    return f"""
<mujoco model="scarasim-{robot.name}">
  <compiler inertiafromgeom="false" angle="radian"/>
  <option gravity="0 0 {f(-p['g'])}" timestep="0.001">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="main_arm" pos="0 0 0">
      <joint name="theta1" type="hinge" axis="0 0 1" damping="0" armature="{f(a[0])}"/>
      <inertial pos="{f(p['r1'])} 0 0" mass="{f(p['m1'])}"
                diaginertia="{vec(_rod_inertia(p['J1']))}"/>
      <body name="stator2" pos="{f(p['L1'])} 0 0">
        <inertial pos="0 0 0" mass="{f(p['mm2'])}" diaginertia="0 0 0"/>
      </body>
      <body name="fore_arm" pos="{f(p['L1'])} 0 0">
        <joint name="theta2" type="hinge" axis="0 0 1" damping="0" armature="{f(a[1])}"/>
        <inertial pos="{f(p['r2'])} 0 0" mass="{f(p['m2'])}"
                  diaginertia="{vec(_rod_inertia(p['J2']))}"/>
        <body name="stator3" pos="{f(p['L2'])} 0 0">
          <inertial pos="0 0 0" mass="{f(p['mm3'])}" diaginertia="0 0 0"/>
        </body>
        <body name="quill" pos="{f(p['L2'])} 0 0">
          <joint name="d3" type="slide" axis="0 0 -1" damping="0" armature="{f(a[2])}"/>
          <inertial pos="0 0 0" mass="{f(p['m3'])}" diaginertia="{vec([p['J3']] * 3)}"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _mujoco_model(robot):
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(_mjcf(robot))
    assert model.nq == model.nv == 3
    return mujoco, model, mujoco.MjData(model)


@pytest.mark.parametrize("name", ROBOTS)
def test_inverse_dynamics_vs_mujoco(robots, name):
    robot = robots[name]
    mujoco, model, data = _mujoco_model(robot)
    for q, qd, qdd in _states(21):
        data.qpos[:], data.qvel[:], data.qacc[:] = q, qd, qdd
        mujoco.mj_inverse(model, data)
        _assert_rel(robot.inverse_dynamics(q, qd, qdd, rotor_coupling=False),
                    data.qfrc_inverse.copy())


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_dynamics_vs_mujoco(robots, name):
    robot = robots[name]
    mujoco, model, data = _mujoco_model(robot)
    rng = np.random.default_rng(22)
    for q, qd, _ in _states(23):
        tau = np.array([rng.uniform(-5, 5), rng.uniform(-2, 2), rng.uniform(-10, 10)])
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, qd, tau
        mujoco.mj_forward(model, data)
        _assert_rel(robot.forward_dynamics(q, qd, tau, rotor_coupling=False), data.qacc.copy())


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_vs_mujoco(robots, name):
    robot = robots[name]
    mujoco, model, data = _mujoco_model(robot)
    for q, _, _ in _states(24, 20):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        M = np.zeros((3, 3))
        try:  # MuJoCo >= 3.3: mj_fullM(m, d, dst); older: mj_fullM(m, dst, qM)
            mujoco.mj_fullM(model, data, M)
        except TypeError:
            mujoco.mj_fullM(model, M, data.qM)
        _assert_rel(robot.mass_matrix(q, rotor_coupling=False), M)


@pytest.mark.parametrize("name", ROBOTS)
def test_mujoco_quill_moves_down(robots, name):
    robot = robots[name]
    mujoco, model, data = _mujoco_model(robot)
    data.qpos[:] = [0.0, 0.0, 0.05]
    mujoco.mj_kinematics(model, data)
    assert data.body("quill").xpos[2] == pytest.approx(-0.05, abs=1e-15)
