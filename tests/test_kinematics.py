"""Kinematics (issue 2): eq. 5 forward kinematics, eq. 10-27 inverse kinematics, the Jacobian,
eq. 28-41 velocity and acceleration inverse kinematics, batches and every error path.

Every expected value comes from a source independent of the code under test: arithmetic done by
hand (written out with literal numbers), geometry (law of cosines, angle subtraction), finite
differences, or the round trip through the other direction of the kinematics.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import scarasim
from scarasim.model import kinematics
from scarasim.model.kinematics import IKBatch, IKSolution

PRESETS = ("paper", "cobra600")
ROBOTS = {name: scarasim.load_robot(name) for name in PRESETS}
TWO_PI = 2.0 * math.pi
DEG = math.pi / 180.0

#: Modest hypothesis budget: the whole file must run in a few seconds.
PROPERTY = settings(max_examples=150, deadline=None)

#: Keep property tests out of the near-singular band (the brief: |sin theta2| < 1e-3).
SIN_BAND = 1e-3


def angle_diff(a, b):
    """|a - b| modulo 2 pi, in [0, pi]."""
    d = np.mod(np.asarray(a) - np.asarray(b), TWO_PI)
    return np.minimum(d, TWO_PI - d)


def q_in_limits(draw, robot, *, sin_band=SIN_BAND):
    """Draw one q inside every joint limit with |sin theta2| >= sin_band."""
    lo, hi = robot.limits.lower, robot.limits.upper
    t1 = draw(st.floats(lo[0], hi[0]))
    t2 = draw(st.floats(lo[1], hi[1]).filter(lambda t: abs(math.sin(t)) >= sin_band))
    d3 = draw(st.floats(lo[2], hi[2]))
    t4 = draw(st.floats(lo[3], hi[3]))
    return np.array([t1, t2, d3, t4])


def kinematic_robot(**geometry_and_limits):
    """A kinematics-only robot built from a dict (for d1, d4 != 0 and odd limits)."""
    geometry = {"L1": 0.3, "L2": 0.2, "d1": 0.4, "d4": 0.05}
    limits = {"theta1_deg": [-170.0, 170.0], "theta2_deg": [-145.0, 145.0],
              "d3": [0.0, 0.2], "theta4_deg": [-360.0, 360.0]}
    for k, v in geometry_and_limits.items():
        (limits if k.startswith(("theta", "d3")) else geometry)[k] = v
    return scarasim.robot_from_dict({"name": "custom", "geometry": geometry, "limits": limits})


# =========================================================================== forward kinematics
# ---------------------------------------------------------------- values by hand from eq. 5


def test_fk_by_hand_paper_30_45(paper):
    # theta1 = 30 deg, theta2 = 45 deg, d3 = 0.01 m, theta4 = -15 deg; L1 = 0.25, L2 = 0.15
    # x = 0.25 cos30 + 0.15 cos75 = 0.25 * 0.8660254038 + 0.15 * 0.2588190451
    #   = 0.2165063509 + 0.0388228568 = 0.2553292077
    # y = 0.25 sin30 + 0.15 sin75 = 0.25 * 0.5 + 0.15 * 0.9659258263
    #   = 0.125 + 0.1448888739 = 0.2698888739
    # z = d1 - d3 - d4 = 0 - 0.01 - 0 = -0.01
    # phi = 30 + 45 - 15 = 60 deg: c = 0.5, s = 0.8660254038
    T = paper.fk([30 * DEG, 45 * DEG, 0.01, -15 * DEG])
    expected = np.array([
        [0.5, 0.8660254038, 0.0, 0.2553292077],
        [0.8660254038, -0.5, 0.0, 0.2698888739],
        [0.0, 0.0, -1.0, -0.01],
        [0.0, 0.0, 0.0, 1.0],
    ])
    np.testing.assert_allclose(T, expected, atol=1e-10, rtol=0)


def test_fk_by_hand_paper_elbow_right_angle(paper):
    # theta1 = 90 deg, theta2 = -90 deg, d3 = 0.02, theta4 = 0
    # x = 0.25 cos90 + 0.15 cos0 = 0 + 0.15 = 0.15
    # y = 0.25 sin90 + 0.15 sin0 = 0.25 + 0 = 0.25
    # z = -0.02;  phi = 90 - 90 + 0 = 0: rotation diag(1, -1, -1) (tool z down)
    T = paper.fk([90 * DEG, -90 * DEG, 0.02, 0.0])
    expected = np.array([[1, 0, 0, 0.15], [0, -1, 0, 0.25], [0, 0, -1, -0.02], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(T, expected, atol=1e-12, rtol=0)


def test_fk_by_hand_paper_far_corner(paper):
    # theta1 = 120, theta2 = 150 deg (at its limit), d3 = 0.075 (end of stroke), theta4 = 45
    # x = 0.25 cos120 + 0.15 cos270 = 0.25 * (-0.5) + 0.15 * 0 = -0.125
    # y = 0.25 sin120 + 0.15 sin270 = 0.25 * 0.8660254038 + 0.15 * (-1) = 0.2165063509 - 0.15
    #   = 0.0665063509
    # z = -0.075;  phi = 120 + 150 + 45 = 315 deg: c = 0.7071067812, s = -0.7071067812
    T = paper.fk([120 * DEG, 150 * DEG, 0.075, 45 * DEG])
    expected = np.array([
        [0.7071067812, -0.7071067812, 0, -0.125],
        [-0.7071067812, -0.7071067812, 0, 0.0665063509],
        [0, 0, -1, -0.075],
        [0, 0, 0, 1.0],
    ])
    np.testing.assert_allclose(T, expected, atol=1e-10, rtol=0)


def test_fk_by_hand_cobra_with_d1(cobra):
    # cobra600: L1 = 0.325, L2 = 0.275, d1 = 0.387, d4 = 0
    # theta1 = 0, theta2 = 90 deg, d3 = 0.1, theta4 = -30 deg
    # x = 0.325 cos0 + 0.275 cos90 = 0.325;  y = 0.325 sin0 + 0.275 sin90 = 0.275
    # z = d1 - d3 - d4 = 0.387 - 0.1 - 0 = 0.287
    # phi = 0 + 90 - 30 = 60 deg: c = 0.5, s = 0.8660254038
    T = cobra.fk([0.0, 90 * DEG, 0.1, -30 * DEG])
    expected = np.array([
        [0.5, 0.8660254038, 0, 0.325],
        [0.8660254038, -0.5, 0, 0.275],
        [0, 0, -1, 0.287],
        [0, 0, 0, 1.0],
    ])
    np.testing.assert_allclose(T, expected, atol=1e-10, rtol=0)


def test_fk_zero_pose_both_presets(paper, cobra):
    # q = 0: the arm stretched along x: x = L1 + L2, y = 0, z = d1, rotation diag(1, -1, -1)
    np.testing.assert_allclose(paper.fk([0, 0, 0, 0]),
                               [[1, 0, 0, 0.4], [0, -1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]],
                               atol=1e-15)
    np.testing.assert_allclose(cobra.fk([0, 0, 0, 0]),
                               [[1, 0, 0, 0.6], [0, -1, 0, 0], [0, 0, -1, 0.387], [0, 0, 0, 1]],
                               atol=1e-15)


def test_z_is_d1_minus_d3_minus_d4():
    # custom robot: d1 = 0.4, d4 = 0.05; d3 = 0.12  ->  z = 0.4 - 0.12 - 0.05 = 0.23
    robot = kinematic_robot()
    assert robot.fk([0.3, 0.4, 0.12, 0.5])[2, 3] == pytest.approx(0.23, abs=1e-15)
    assert robot.tool_pose([0.3, 0.4, 0.12, 0.5])[2] == pytest.approx(0.23, abs=1e-15)
    # cobra600: d1 = 0.387, d4 = 0; d3 = 0.21 (end of stroke) -> z = 0.387 - 0.21 = 0.177
    assert ROBOTS["cobra600"].fk([0, 1, 0.21, 0])[2, 3] == pytest.approx(0.177, abs=1e-15)


# ---------------------------------------------------------------- fk is eq. 5, element by element


@pytest.mark.parametrize("name", PRESETS)
def test_fk_is_eq5_elementwise(name):
    robot = ROBOTS[name]
    g = robot.geometry
    rng = np.random.default_rng(5)
    for t1, t2, d3, t4 in rng.uniform([-4, -4, -0.3, -7], [4, 4, 0.3, 7], size=(50, 4)):
        T = robot.fk([t1, t2, d3, t4])
        phi = t1 + t2 + t4
        # eq. 5 written out with math (scalars), not numpy's batch code
        assert T[0, 0] == pytest.approx(math.cos(phi), abs=1e-14)
        assert T[0, 1] == pytest.approx(math.sin(phi), abs=1e-14)
        assert T[1, 0] == pytest.approx(math.sin(phi), abs=1e-14)
        assert T[1, 1] == pytest.approx(-math.cos(phi), abs=1e-14)
        assert T[0, 3] == pytest.approx(g.L1 * math.cos(t1) + g.L2 * math.cos(t1 + t2), abs=1e-14)
        assert T[1, 3] == pytest.approx(g.L1 * math.sin(t1) + g.L2 * math.sin(t1 + t2), abs=1e-14)
        assert T[2, 3] == pytest.approx(g.d1 - d3 - g.d4, abs=1e-15)
        # the constant entries are exact
        assert T[2, 2] == -1.0 and T[3, 3] == 1.0
        assert T[0, 2] == T[1, 2] == T[2, 0] == T[2, 1] == 0.0
        assert T[3, 0] == T[3, 1] == T[3, 2] == 0.0


@pytest.mark.parametrize("name", PRESETS)
def test_fk_rotation_is_rz_times_rx_pi(name):
    # docs/model.md: the rotation is Rz(phi) Rx(pi), proper (det +1), tool z axis pointing down
    robot = ROBOTS[name]
    q = np.random.default_rng(6).uniform(-4, 4, size=(200, 4))
    R = robot.fk(q)[..., :3, :3]
    phi = q[:, 0] + q[:, 1] + q[:, 3]
    c, s, o, one = np.cos(phi), np.sin(phi), np.zeros_like(phi), np.ones_like(phi)
    Rz = np.stack([np.stack([c, -s, o], -1), np.stack([s, c, o], -1),
                   np.stack([o, o, one], -1)], -2)
    Rx_pi = np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(R, Rz @ Rx_pi, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-13)
    np.testing.assert_allclose(R[:, :, 2], np.tile([0, 0, -1.0], (200, 1)), atol=0)


@pytest.mark.parametrize("name", PRESETS)
def test_fk_dh_equals_fk(name):
    robot = ROBOTS[name]
    q = np.random.default_rng(7).uniform([-4, -4, -0.3, -7], [4, 4, 0.3, 7], size=(1000, 4))
    np.testing.assert_allclose(kinematics.fk_dh(robot, q), robot.fk(q), atol=1e-14, rtol=0)
    # a single q as well
    np.testing.assert_allclose(kinematics.fk_dh(robot, q[3]), robot.fk(q[3]), atol=1e-14)


def test_fk_dh_equals_fk_with_d1_and_d4():
    # cobra and paper both have d4 = 0: the sign of d4 in the D-H table needs a robot with d4 != 0
    robot = kinematic_robot()
    q = np.random.default_rng(8).uniform(-3, 3, size=(500, 4))
    np.testing.assert_allclose(kinematics.fk_dh(robot, q), robot.fk(q), atol=1e-14, rtol=0)


@given(st.sampled_from(PRESETS), st.floats(-10, 10), st.floats(-10, 10), st.floats(-1, 1),
       st.floats(-20, 20))
@PROPERTY
def test_fk_dh_equals_fk_property(name, t1, t2, d3, t4):
    robot = ROBOTS[name]
    np.testing.assert_allclose(kinematics.fk_dh(robot, [t1, t2, d3, t4]),
                               robot.fk([t1, t2, d3, t4]), atol=1e-13, rtol=0)


@pytest.mark.parametrize("name", PRESETS)
def test_tool_pose_agrees_with_fk(name):
    robot = ROBOTS[name]
    q = np.random.default_rng(9).uniform(-4, 4, size=(300, 4))
    T, p = robot.fk(q), robot.tool_pose(q)
    np.testing.assert_allclose(p[:, :3], T[:, :3, 3], atol=1e-15)
    # phi is the plain sum (not wrapped) ...
    np.testing.assert_allclose(p[:, 3], q[:, 0] + q[:, 1] + q[:, 3], atol=0)
    # ... and it is the angle of the tool x axis n = T[:, 0]: phi = atan2(n_y, n_x) mod 2 pi
    assert np.all(angle_diff(p[:, 3], np.arctan2(T[:, 1, 0], T[:, 0, 0])) < 1e-12)


# ---------------------------------------------------------------- batch shapes


def test_fk_batch_shape_and_values(paper):
    q = np.random.default_rng(10).uniform(-3, 3, size=(5, 3, 4))
    T = paper.fk(q)
    assert T.shape == (5, 3, 4, 4)
    for i in range(5):
        for j in range(3):
            np.testing.assert_array_equal(T[i, j], paper.fk(q[i, j]))
    assert paper.tool_pose(q).shape == (5, 3, 4)
    assert paper.jacobian(q).shape == (5, 3, 4, 4)
    assert paper.within_limits(q).shape == (5, 3)
    assert paper.fk([0.1, 0.2, 0.0, 0.3]).shape == (4, 4)
    assert kinematics.fk_dh(paper, q).shape == (5, 3, 4, 4)


def test_within_limits_mask(paper):
    q = np.array([
        [0.0, 0.5, 0.03, 0.0],              # inside
        [176 * DEG, 0.5, 0.03, 0.0],        # theta1 > 175 deg
        [0.0, -151 * DEG, 0.03, 0.0],       # theta2 < -150 deg
        [0.0, 0.5, 0.076, 0.0],             # d3 > 0.075
        [0.0, 0.5, -0.001, 0.0],            # d3 < 0
        [0.0, 0.5, 0.03, 361 * DEG],        # theta4 > 360 deg
        [175 * DEG, 150 * DEG, 0.075, -360 * DEG],  # every joint exactly at a limit
    ])
    assert paper.within_limits(q).tolist() == [True, False, False, False, False, False, True]


# =========================================================================== inverse kinematics
# ---------------------------------------------------------------- values by hand


def test_ik_by_hand_right_angle(paper):
    # target (0.25, 0.15, -0.01, 0): the arm with theta1 = 0, theta2 = +90 deg reaches
    # x = 0.25 + 0.15 cos90 = 0.25, y = 0.15 sin90 = 0.15.  theta4 = 0 - 0 - 90 deg.
    # The other elbow: theta2 = -90 deg, theta1 = 2 atan(0.15 / 0.25) = 2 * 0.5404195003
    # = 1.0808390005 (mirror about the line to the target), theta4 = 0 - 1.0808390005 + 1.5707963268
    # = 0.4899573263.  d3 = d1 - z - d4 = 0 + 0.01 - 0 = 0.01.
    pos, neg = paper.ik([0.25, 0.15, -0.01, 0.0])
    assert isinstance(pos, IKSolution) and (pos.elbow, neg.elbow) == ("pos", "neg")
    np.testing.assert_allclose(pos.q, [0.0, 1.5707963268, 0.01, -1.5707963268], atol=1e-10)
    np.testing.assert_allclose(neg.q, [1.0808390005, -1.5707963268, 0.01, 0.4899573263],
                               atol=1e-10)
    assert pos.within_limits and neg.within_limits
    assert pos.violations == () and neg.violations == ()


def test_ik_by_hand_law_of_cosines(paper):
    # target (0.3, 0.2): r^2 = 0.09 + 0.04 = 0.13
    # law of cosines: cos theta2 = (0.13 - 0.0625 - 0.0225) / (2 * 0.25 * 0.15) = 0.045 / 0.075 = 0.6
    # so sin theta2 = +-0.8 and |theta2| = acos(0.6) = 0.9272952180
    # angle subtraction: theta1 = atan2(0.2, 0.3) -+ atan2(0.15 * 0.8, 0.25 + 0.15 * 0.6)
    #   = 0.5880026035 -+ atan2(0.12, 0.34) = 0.5880026035 -+ 0.3392926145
    #   pos: 0.2487099891, neg: 0.9272952180
    # phi = 1.0: theta4 = 1 - theta1 - theta2: pos 1 - 0.2487099891 - 0.9272952180 = -0.1760052071
    #   neg: 1 - 0.9272952180 + 0.9272952180 = 1.0
    pos, neg = paper.ik([0.3, 0.2, -0.05, 1.0])
    np.testing.assert_allclose(pos.q, [0.2487099891, 0.9272952180, 0.05, -0.1760052071], atol=1e-10)
    np.testing.assert_allclose(neg.q, [0.9272952180, -0.9272952180, 0.05, 1.0], atol=1e-10)


def test_ik_by_hand_cobra_d3_from_d1(cobra):
    # cobra600, target z = 0.287: d3 = d1 - z - d4 = 0.387 - 0.287 - 0 = 0.1
    # target (0.325, 0.275): theta1 = 0, theta2 = 90 deg on the pos branch (see the fk test)
    (pos,) = cobra.ik([0.325, 0.275, 0.287, 60 * DEG], elbow="pos")
    np.testing.assert_allclose(pos.q, [0.0, 90 * DEG, 0.1, -30 * DEG], atol=1e-10)


def test_ik_elbow_selects_branch(paper):
    target = [0.3, 0.2, -0.05, 1.0]
    both = paper.ik(target)
    (pos,) = paper.ik(target, elbow="pos")
    (neg,) = paper.ik(target, elbow="neg")
    assert len(both) == 2 and pos.elbow == "pos" and neg.elbow == "neg"
    assert pos.q[1] > 0 > neg.q[1]
    np.testing.assert_array_equal(pos.q, both[0].q)
    np.testing.assert_array_equal(neg.q, both[1].q)


# ---------------------------------------------------------------- properties


@pytest.mark.parametrize("name", PRESETS)
@given(data=st.data())
@PROPERTY
def test_fk_of_ik_is_identity_from_joint_space(name, data):
    """Targets from random joint values within limits: FK(IK(p)) = p on both branches."""
    robot = ROBOTS[name]
    q = q_in_limits(data.draw, robot)
    T = robot.fk(q)
    p = robot.tool_pose(q)
    # every target of a q inside the limits has at least that branch inside: no raise
    sols = robot.ik(p)
    assert [s.elbow for s in sols] == ["pos", "neg"]
    for s in sols:
        np.testing.assert_allclose(robot.fk(s.q), T, atol=1e-12, rtol=0)
    # the 4x4 pose as target gives the same solutions
    for s, s4 in zip(sols, robot.ik(T)):
        np.testing.assert_allclose(s4.q[:3], s.q[:3], atol=1e-12)
        assert angle_diff(s4.q[3], s.q[3]) < 1e-12


@pytest.mark.parametrize("name", PRESETS)
@given(data=st.data())
@PROPERTY
def test_ik_of_fk_gives_back_q_on_its_branch(name, data):
    robot = ROBOTS[name]
    q = q_in_limits(data.draw, robot)
    branch = "pos" if q[1] > 0 else "neg"
    (sol,) = robot.ik(robot.fk(q), elbow=branch)
    assert sol.elbow == branch
    assert sol.within_limits, sol.violations
    # theta1, theta2, d3 exactly (within rounding; near the band the condition is ~1/|sin theta2|)
    np.testing.assert_allclose(sol.q[:3], q[:3], atol=1e-9, rtol=0)
    # theta4 modulo 2 pi (the paper robot's theta4 spans +-360 deg: q is one of two turns)
    assert angle_diff(sol.q[3], q[3]) < 1e-9
    # the returned theta4 is inside its limits
    lo4, hi4 = robot.limits.theta4
    assert lo4 - 1e-9 <= sol.q[3] <= hi4 + 1e-9


@pytest.mark.parametrize("name", PRESETS)
@given(data=st.data())
@PROPERTY
def test_fk_of_ik_is_identity_from_annulus(name, data):
    """Random (x, y) in the annulus |L1 - L2| <= r <= L1 + L2 (limits disregarded: batch API)."""
    robot = ROBOTS[name]
    g = robot.geometry
    r = data.draw(st.floats(abs(g.L1 - g.L2), g.L1 + g.L2))
    c2 = (r * r - g.L1 ** 2 - g.L2 ** 2) / (2 * g.L1 * g.L2)  # to stay out of the band only
    assume(1.0 - c2 * c2 >= SIN_BAND ** 2)
    alpha = data.draw(st.floats(-math.pi, math.pi))
    z = data.draw(st.floats(-1.0, 1.0))
    phi = data.draw(st.floats(-10.0, 10.0))
    p = np.array([r * math.cos(alpha), r * math.sin(alpha), z, phi])
    batch = robot.ik(p[None, :])
    assert batch.q.shape == (1, 2, 4)
    assert batch.reachable.tolist() == [[True, True]]
    for k in range(2):
        q = batch.q[0, k]
        assert (q[1] > 0) == (k == 0)  # [pos, neg]
        got = robot.tool_pose(q)
        np.testing.assert_allclose(got[:3], p[:3], atol=1e-12, rtol=0)
        assert angle_diff(got[3], phi) < 1e-12


# ---------------------------------------------------------------- batch IK


def test_ik_batch_nan_rows_and_masks(paper):
    targets = np.array([
        [0.3, 0.2, -0.05, 1.0],     # reachable, inside the limits
        [0.3, 0.4, 0.0, 0.0],       # r = 0.5 > 0.4: unreachable
        [0.03, 0.04, 0.0, 0.0],     # r = 0.05 < 0.1: unreachable
        [0.3, 0.2, 0.01, 1.0],      # reachable, but d3 = -0.01 < 0 on both branches
        [np.nan, 0.2, 0.0, 0.0],    # not a number: unreachable, no raise
    ])
    b = paper.ik(targets, elbow="pos")
    assert isinstance(b, IKBatch)
    assert b.q.shape == (5, 4) and b.reachable.shape == b.within_limits.shape == b.ok.shape == (5,)
    assert b.reachable.tolist() == [True, False, False, True, False]
    assert b.within_limits.tolist() == [True, False, False, False, False]
    assert b.ok.tolist() == [True, False, False, False, False]
    assert b.ok.dtype == bool
    assert np.all(np.isnan(b.q[[1, 2, 4]]))
    assert np.all(np.isfinite(b.q[[0, 3]]))
    np.testing.assert_allclose(b.q[0], [0.2487099891, 0.9272952180, 0.05, -0.1760052071], atol=1e-10)
    np.testing.assert_allclose(b.q[3, 2], -0.01, atol=1e-15)

    both = paper.ik(targets)  # default elbow="both"
    assert both.q.shape == (5, 2, 4) and both.reachable.shape == (5, 2) and both.ok.shape == (5, 2)
    np.testing.assert_array_equal(both.q[:, 0], b.q)
    np.testing.assert_array_equal(both.q[:, 1], paper.ik(targets, elbow="neg").q)
    assert both.reachable.tolist() == [[True, True], [False, False], [False, False],
                                       [True, True], [False, False]]


def test_ik_batch_all_unreachable_does_not_raise(paper):
    b = paper.ik(np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]), elbow="neg")
    assert not b.reachable.any() and not b.ok.any()
    assert np.all(np.isnan(b.q))


def test_ik_batch_one_branch_within_limits():
    # custom robot with theta2 in [-10, 145] deg: a target with |theta2| = 60 deg is inside on the
    # pos branch and outside (-60 < -10) on the neg branch
    robot = kinematic_robot(theta2_deg=[-10.0, 145.0])
    p = robot.tool_pose([0.2, 60 * DEG, 0.05, 0.0])
    b = robot.ik(np.stack([p, p]))
    assert b.reachable.tolist() == [[True, True]] * 2
    assert b.within_limits.tolist() == [[True, False]] * 2


def test_ik_batch_shapes_nd(cobra):
    q = np.random.default_rng(11).uniform(
        [-1.5, 0.2, 0.0, -3.0], [1.5, 2.5, 0.2, 3.0], size=(5, 3, 4))
    b = cobra.ik(cobra.tool_pose(q))
    assert b.q.shape == (5, 3, 2, 4)
    assert b.reachable.shape == b.within_limits.shape == b.ok.shape == (5, 3, 2)
    assert b.reachable.all()
    np.testing.assert_allclose(b.q[:, :, 0, :3], q[..., :3], atol=1e-10)  # theta2 > 0: pos
    b1 = cobra.ik(cobra.tool_pose(q), elbow="pos")
    assert b1.q.shape == (5, 3, 4) and b1.ok.shape == (5, 3)


def test_ik_pose_input_single_and_batch(paper):
    q = np.random.default_rng(12).uniform([-2, 0.3, 0, -5], [2, 2.4, 0.075, 5], size=(6, 4))
    T = paper.fk(q)
    p = paper.tool_pose(q)
    # batch of 4x4 poses works like the batch of (x, y, z, phi)
    bT, bp = paper.ik(T), paper.ik(p)
    assert bT.q.shape == bp.q.shape == (6, 2, 4)
    np.testing.assert_allclose(bT.q[..., :3], bp.q[..., :3], atol=1e-12)
    assert np.all(angle_diff(bT.q[..., 3], bp.q[..., 3]) < 1e-12)
    np.testing.assert_array_equal(bT.ok, bp.ok)
    # a single 4x4 pose works like a single (x, y, z, phi)
    sols = paper.ik(T[0])
    assert isinstance(sols, list) and len(sols) == 2
    np.testing.assert_allclose(sols[0].q[:3], paper.ik(p[0])[0].q[:3], atol=1e-12)


def test_ik_pose_phi_is_atan2_of_first_column(paper):
    # a hand-built pose: n = (cos 2.5, sin 2.5, 0) = (-0.8011436155, 0.5984721441, 0)
    # phi = atan2(n_y, n_x) = 2.5; the solution must have theta1 + theta2 + theta4 = 2.5 mod 2 pi
    T = np.array([
        [-0.8011436155, 0.5984721441, 0.0, 0.3],
        [0.5984721441, 0.8011436155, 0.0, 0.2],
        [0.0, 0.0, -1.0, -0.05],
        [0.0, 0.0, 0.0, 1.0],
    ])
    for s in paper.ik(T):
        assert angle_diff(s.q[0] + s.q[1] + s.q[3], 2.5) < 1e-9
        np.testing.assert_allclose(s.q[2], 0.05, atol=1e-15)
    # only the direction of n matters: a scaled first column gives the same phi
    T2 = T.copy()
    T2[:2, 0] *= 3.0
    for s, s2 in zip(paper.ik(T), paper.ik(T2)):
        np.testing.assert_allclose(s2.q, s.q, atol=1e-12)


# ---------------------------------------------------------------- IK error paths


def _number_before(pattern: str, text: str) -> float:
    m = re.search(r"(-?[0-9.]+(?:e-?[0-9]+)?) m " + pattern, text)
    assert m, f"no number before {pattern!r} in: {text}"
    return float(m.group(1))


def test_unreachable_beyond_outer_radius(paper):
    # (0.3, 0.4): r = sqrt(0.09 + 0.16) = 0.5; outer radius L1 + L2 = 0.25 + 0.15 = 0.4
    # -> 0.5 - 0.4 = 0.1 m beyond
    with pytest.raises(scarasim.UnreachableError) as ei:
        paper.ik([0.3, 0.4, 0.0, 0.0])
    msg = str(ei.value)
    assert _number_before("beyond the outer radius", msg) == pytest.approx(0.1, abs=1e-4)
    assert "r = 0.5 m" in msg
    assert "0.4" in msg and "outer radius" in msg


def test_unreachable_inside_inner_radius(paper):
    # (0.03, 0.04): r = sqrt(0.0009 + 0.0016) = 0.05; inner radius |L1 - L2| = 0.1
    # -> 0.1 - 0.05 = 0.05 m inside
    with pytest.raises(scarasim.UnreachableError) as ei:
        paper.ik([0.03, 0.04, 0.0, 0.0], elbow="neg")
    msg = str(ei.value)
    assert _number_before("inside the inner radius", msg) == pytest.approx(0.05, abs=1e-4)
    assert "r = 0.05 m" in msg


def test_unreachable_cobra_numbers(cobra):
    # cobra600: outer 0.325 + 0.275 = 0.6, inner 0.325 - 0.275 = 0.05
    # (0.42, 0.56, 0.3, 0): r = sqrt(0.1764 + 0.3136) = 0.7 -> 0.1 m beyond
    with pytest.raises(scarasim.UnreachableError) as ei:
        cobra.ik([0.42, 0.56, 0.3, 0.0])
    assert _number_before("beyond the outer radius", str(ei.value)) == pytest.approx(0.1, abs=1e-4)
    # (0.018, 0.024): r = sqrt(0.000324 + 0.000576) = 0.03 -> 0.05 - 0.03 = 0.02 m inside
    with pytest.raises(scarasim.UnreachableError) as ei:
        cobra.ik([0.018, 0.024, 0.3, 0.0])
    assert _number_before("inside the inner radius", str(ei.value)) == pytest.approx(0.02, abs=1e-4)


def test_unreachable_pose_input(paper):
    T = np.eye(4)
    T[:3, 3] = [0.3, 0.4, 0.0]  # r = 0.5
    with pytest.raises(scarasim.UnreachableError, match="beyond the outer radius"):
        paper.ik(T)


def test_unreachable_is_a_value_error_and_scarasim_error(paper):
    with pytest.raises(ValueError):
        paper.ik([1.0, 0.0, 0.0, 0.0])
    with pytest.raises(scarasim.ScarasimError):
        paper.ik([1.0, 0.0, 0.0, 0.0])


def test_joint_limit_error_names_d3_above(paper):
    # z = +0.01: d3 = d1 - z - d4 = 0 - 0.01 - 0 = -0.01 < 0 on both branches
    with pytest.raises(scarasim.JointLimitError) as ei:
        paper.ik([0.3, 0.2, 0.01, 0.0])
    msg = str(ei.value)
    assert "d3 = -0.01 m outside [0, 0.075] m" in msg
    assert "elbow pos" in msg and "elbow neg" in msg


def test_joint_limit_error_names_d3_below(paper):
    # z = -0.1: d3 = 0.1 > 0.075
    with pytest.raises(scarasim.JointLimitError, match=r"d3 = 0\.1 m outside \[0, 0\.075\] m"):
        paper.ik([0.3, 0.2, -0.1, 0.0], elbow="pos")


def test_joint_limit_error_names_theta2(paper):
    # r = 0.12 lies in the annulus (0.1 <= r <= 0.4) but inside the limited workspace:
    # cos theta2 = (0.0144 - 0.085) / 0.075 = -0.9413333, |theta2| = 160.3 deg > 150 deg
    with pytest.raises(scarasim.JointLimitError) as ei:
        paper.ik([0.12, 0.0, -0.01, 0.0])
    msg = str(ei.value)
    assert "theta2 = 160.3 deg outside [-150, 150] deg" in msg
    assert "theta2 = -160.3 deg outside [-150, 150] deg" in msg


def test_one_branch_outside_is_returned_with_violation(paper):
    # the pos solution of q = (178 deg, 60 deg, ...) has theta1 = 178 deg > 175 deg; the neg
    # solution of the same target turns theta1 the other way round and is inside
    p = paper.tool_pose([178 * DEG, 60 * DEG, 0.03, 10 * DEG])
    pos, neg = paper.ik(p)
    assert not pos.within_limits and neg.within_limits
    assert pos.violations == ("theta1 = 178 deg outside [-175, 175] deg",)
    assert neg.violations == ()
    np.testing.assert_allclose(pos.q[:3], [178 * DEG, 60 * DEG, 0.03], atol=1e-10)
    # asked for the pos branch alone, it is the only solution and breaks a limit: an error
    with pytest.raises(scarasim.JointLimitError, match="theta1 = 178 deg"):
        paper.ik(p, elbow="pos")
    (only,) = paper.ik(p, elbow="neg")
    assert only.within_limits


def test_one_branch_outside_theta2_custom_robot():
    robot = kinematic_robot(theta2_deg=[-10.0, 145.0])
    p = robot.tool_pose([0.2, 60 * DEG, 0.05, 0.0])
    pos, neg = robot.ik(p)
    assert pos.within_limits and not neg.within_limits
    assert neg.violations == ("theta2 = -60 deg outside [-10, 145] deg",)


@pytest.mark.parametrize("bad", [
    [0.3, 0.2, 0.0],                 # three numbers
    [0.3, 0.2, 0.0, 0.0, 0.0],       # five numbers
    0.3,                             # a scalar
    np.zeros((2, 3, 3)),             # neither (..., 4) nor (..., 4, 4)
    np.zeros((3, 5)),
])
def test_ik_bad_shape_input_error(paper, bad):
    with pytest.raises(scarasim.InputError, match="shape"):
        paper.ik(bad)


def test_ik_non_finite_single_target(paper):
    with pytest.raises(scarasim.InputError, match="finite"):
        paper.ik([np.nan, 0.2, 0.0, 0.0])
    with pytest.raises(scarasim.InputError, match="finite"):
        paper.ik([0.3, 0.2, 0.0, np.inf])


def test_ik_bogus_elbow(paper):
    with pytest.raises(scarasim.InputError, match="bogus"):
        paper.ik([0.3, 0.2, -0.01, 0.0], elbow="bogus")
    with pytest.raises(scarasim.InputError, match="bogus"):
        paper.ik(np.array([[0.3, 0.2, -0.01, 0.0]]), elbow="bogus")


@pytest.mark.parametrize("bad", [[0.1, 0.2, 0.0], [0.1] * 5, 0.5, np.zeros((2, 3)), []])
def test_fk_bad_shape_input_error(paper, bad):
    with pytest.raises(scarasim.InputError):
        paper.fk(bad)


@pytest.mark.parametrize("func", ["tool_pose", "jacobian", "within_limits"])
@pytest.mark.parametrize("bad", [[0.1, 0.2], [0.1] * 5, 0.5])
def test_other_q_functions_bad_shape(paper, func, bad):
    with pytest.raises(scarasim.InputError):
        getattr(paper, func)(bad)


# =========================================================================== Jacobian


def central_jacobian(robot, q, h=1e-6):
    J = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        J[:, j] = (robot.tool_pose(q + e) - robot.tool_pose(q - e)) / (2 * h)
    return J


def test_jacobian_by_hand(paper):
    # q = (0, 90 deg): x = L1 c1 + L2 c12, y = L1 s1 + L2 s12 with c12 = cos90 = 0, s12 = 1
    # dx/dt1 = -L1 s1 - L2 s12 = -0 - 0.15 = -0.15; dx/dt2 = -L2 s12 = -0.15
    # dy/dt1 = L1 c1 + L2 c12 = 0.25 + 0 = 0.25;    dy/dt2 = L2 c12 = 0
    # dz/dd3 = -1; dphi/d(t1, t2, t4) = 1
    J = paper.jacobian([0.0, 90 * DEG, 0.03, 0.7])
    expected = np.array([[-0.15, -0.15, 0, 0], [0.25, 0, 0, 0], [0, 0, -1, 0], [1, 1, 0, 1.0]])
    np.testing.assert_allclose(J, expected, atol=1e-15)
    # det of the planar block = L1 L2 sin theta2 = 0.25 * 0.15 * 1 = 0.0375
    assert np.linalg.det(J[:2, :2]) == pytest.approx(0.0375, abs=1e-15)


@pytest.mark.parametrize("name", PRESETS)
@given(st.lists(st.floats(-7, 7), min_size=4, max_size=4))
@PROPERTY
def test_jacobian_against_central_differences(name, q):
    robot = ROBOTS[name]
    q = np.array(q)
    np.testing.assert_allclose(robot.jacobian(q), central_jacobian(robot, q), atol=1e-8, rtol=0)


def test_jacobian_batch_matches_single(cobra):
    q = np.random.default_rng(13).uniform(-3, 3, size=(7, 4))
    J = cobra.jacobian(q)
    for i in range(7):
        np.testing.assert_allclose(J[i], central_jacobian(cobra, q[i]), atol=1e-8)


# =========================================================================== velocity, acceleration

FIVE_POINT_D1 = np.array([1.0, -8.0, 0.0, 8.0, -1.0]) / 12.0        # f'  ~ sum(w f(t + k h)) / h
FIVE_POINT_D2 = np.array([-1.0, 16.0, -30.0, 16.0, -1.0]) / 12.0    # f'' ~ sum(w f(t + k h)) / h^2


def smooth_path(a, b, c, w):
    """q(t) = a + b sin(w t) + c t^2 and its first two derivatives, analytically."""
    q = lambda t: a + b * np.sin(w * t) + c * t * t                         # noqa: E731
    qd = lambda t: b * w * np.cos(w * t) + 2 * c * t                        # noqa: E731
    qdd = lambda t: -b * w * w * np.sin(w * t) + 2 * c                      # noqa: E731
    return q, qd, qdd


def tool_derivatives(robot, q_of_t, t, *, order, h):
    """x'(t) (order 1) or x''(t) (order 2) of the tool pose along q(t), by 5-point central
    differences: truncation error O(h^4)."""
    X = np.stack([robot.tool_pose(q_of_t(t + k * h)) for k in (-2, -1, 0, 1, 2)])
    return FIVE_POINT_D1 @ X / h if order == 1 else FIVE_POINT_D2 @ X / (h * h)


path_params = st.tuples(
    st.lists(st.floats(-3, 3), min_size=4, max_size=4),        # a
    st.lists(st.floats(-1, 1), min_size=4, max_size=4),        # b
    st.lists(st.floats(-1, 1), min_size=4, max_size=4),        # c
    st.floats(0.2, 3.0),                                       # omega
    st.floats(-1.0, 1.0),                                      # t
)


def fd_tolerance(robot, b, c, w, s2, *, power, const, h, order):
    """Bound on the finite-difference error, mapped to joint space.

    The k-th time derivative of the tool pose grows like S^k with the path's rate scale
    S = 1 + max|b| max(w, 1) + 2 max|c|; the 5-point rules leave errors ~ h^4 S^5 (velocity) and
    h^4 S^6 (acceleration); J^-1 multiplies them by up to 1 / (L1 L2 |sin theta2|).  The constants
    were calibrated on 30 000 random paths with a margin of 10 or more; a wrong formula errs by O(1).
    Rounding adds ~ 20 eps (L1 + L2) / h^order (the stencil's weights times the pose's size).
    """
    g = robot.geometry
    S = 1.0 + np.abs(b).max() * max(float(w), 1.0) + 2.0 * np.abs(c).max()
    rounding = 20 * np.finfo(float).eps * (g.L1 + g.L2) * S / h ** order
    return (const * S ** power + rounding) / (g.L1 * g.L2 * s2)


@pytest.mark.parametrize("name", PRESETS)
@given(path_params)
@PROPERTY
def test_ik_velocity_along_smooth_path(name, params):
    robot = ROBOTS[name]
    a, b, c, w, t = (np.asarray(v, dtype=float) for v in params)
    q, qd, _ = smooth_path(a, b, c, w)
    s2 = abs(math.sin(q(t)[1]))
    assume(s2 >= SIN_BAND)
    xd = tool_derivatives(robot, q, t, order=1, h=5e-4)
    got = robot.ik_velocity(q(t), xd)
    tol = fd_tolerance(robot, b, c, w, s2, power=5, const=1e-12, h=5e-4, order=1)
    np.testing.assert_allclose(got, qd(t), atol=tol, rtol=0)


@pytest.mark.parametrize("name", PRESETS)
@given(path_params)
@PROPERTY
def test_ik_acceleration_along_smooth_path(name, params):
    robot = ROBOTS[name]
    a, b, c, w, t = (np.asarray(v, dtype=float) for v in params)
    q, qd, qdd = smooth_path(a, b, c, w)
    s2 = abs(math.sin(q(t)[1]))
    assume(s2 >= SIN_BAND)
    xdd = tool_derivatives(robot, q, t, order=2, h=2e-3)
    got = robot.ik_acceleration(q(t), qd(t), xdd)  # qd(t): the analytic joint velocity
    tol = fd_tolerance(robot, b, c, w, s2, power=6, const=5e-11, h=2e-3, order=2)
    np.testing.assert_allclose(got, qdd(t), atol=tol, rtol=0)


def test_ik_velocity_by_hand(paper):
    # q = (0, 90 deg): J = [[-0.15, -0.15], [0.25, 0]] (see test_jacobian_by_hand)
    # xd = (0, 0.25, -0.1, 0): 0.25 t1' = 0.25 -> t1' = 1; -0.15 * 1 - 0.15 t2' = 0 -> t2' = -1
    # d3' = -z' = 0.1; t4' = phi' - t1' - t2' = 0 - 1 + 1 = 0
    np.testing.assert_allclose(paper.ik_velocity([0, 90 * DEG, 0, 0], [0, 0.25, -0.1, 0]),
                               [1.0, -1.0, 0.1, 0.0], atol=1e-14)


def test_ik_acceleration_by_hand_centripetal(paper):
    # q = (0, 90 deg), turning the whole arm rigidly at t1' = 2 rad/s, t2' = 0: the tool point at
    # (0.25, 0.15) (r^2 = 0.085) has centripetal acceleration -w^2 p = -4 (0.25, 0.15)
    # = (-1.0, -0.6).  Asking for exactly that acceleration needs no joint acceleration.
    got = paper.ik_acceleration([0, 90 * DEG, 0, 0], [2.0, 0.0, 0.0, 0.0], [-1.0, -0.6, 0.0, 0.0])
    np.testing.assert_allclose(got, [0.0, 0.0, 0.0, 0.0], atol=1e-13)
    # and with zero tool acceleration, J t'' = +(1.0, 0.6): 0.25 t1'' = 0.6 -> t1'' = 2.4;
    # -0.15 * 2.4 - 0.15 t2'' = 1.0 -> t2'' = (-1.0 - 0.36) / 0.15 = -9.0666667
    # phi'' = 0 -> t4'' = -2.4 + 9.0666667 = 6.6666667; d3'' = -z'' = 0
    got = paper.ik_acceleration([0, 90 * DEG, 0, 0], [2.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(got, [2.4, -9.0666666667, 0.0, 6.6666666667], atol=1e-9)


def test_ik_velocity_batch_matches_single(paper):
    rng = np.random.default_rng(14)
    q = rng.uniform([-2, 0.3, 0, -3], [2, 2.5, 0.07, 3], size=(4, 3, 4))
    xd = rng.normal(size=(4, 3, 4))
    qd = rng.normal(size=(4, 3, 4))
    v = paper.ik_velocity(q, xd)
    acc = paper.ik_acceleration(q, qd, xd)
    assert v.shape == acc.shape == (4, 3, 4)
    for i in range(4):
        for j in range(3):
            np.testing.assert_allclose(v[i, j], paper.ik_velocity(q[i, j], xd[i, j]), atol=1e-12)
            np.testing.assert_allclose(acc[i, j],
                                       paper.ik_acceleration(q[i, j], qd[i, j], xd[i, j]),
                                       atol=1e-12)
            # J qd_ik = xd: back through the Jacobian (an independent product)
            np.testing.assert_allclose(paper.jacobian(q[i, j]) @ v[i, j], xd[i, j], atol=1e-10)


@pytest.mark.parametrize("theta2", [0.0, math.pi, -math.pi, 1e-8, math.pi - 1e-8])
def test_singular_single_raises(paper, theta2):
    q = [0.3, theta2, 0.0, 0.0]
    with pytest.raises(scarasim.SingularityError, match="singular"):
        paper.ik_velocity(q, [0.01, 0.0, 0.0, 0.0])
    with pytest.raises(scarasim.SingularityError, match="singular"):
        paper.ik_acceleration(q, [0.0, 0.0, 0.0, 0.0], [0.01, 0.0, 0.0, 0.0])


def test_singular_batch_gives_nan_rows(paper):
    q = np.array([[0.3, 0.0, 0.0, 0.0], [0.0, 90 * DEG, 0.0, 0.0], [0.3, math.pi, 0.0, 0.0]])
    xd = np.array([0.0, 0.25, -0.1, 0.0])
    v = paper.ik_velocity(q, xd)
    assert v.shape == (3, 4)
    assert np.all(np.isnan(v[0])) and np.all(np.isnan(v[2]))
    np.testing.assert_allclose(v[1], [1.0, -1.0, 0.1, 0.0], atol=1e-14)  # by hand, see above
    acc = paper.ik_acceleration(q, np.zeros((3, 4)), xd)
    assert np.all(np.isnan(acc[[0, 2]])) and np.all(np.isfinite(acc[1]))


def test_velocity_bad_shapes(paper):
    with pytest.raises(scarasim.InputError):
        paper.ik_velocity([0, 1, 0, 0], [0, 0, 0])                    # xd of 3
    with pytest.raises(scarasim.InputError):
        paper.ik_velocity([0, 1, 0, 0, 0], [0, 0, 0, 0])              # q of 5
    with pytest.raises(scarasim.InputError):
        paper.ik_acceleration([0, 1, 0, 0], [0, 0, 0, 0], [0, 0])    # xdd of 2
    with pytest.raises(scarasim.InputError):
        paper.ik_acceleration([0, 1, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0])  # qd of 5


@pytest.mark.parametrize("call", [
    lambda r: r.ik_velocity(np.zeros((2, 4)) + [0, 1, 0, 0], np.zeros((3, 4))),
    lambda r: r.ik_velocity([0, 1, 0], [0, 0, 0, 0]),
    lambda r: r.ik_acceleration([0, 1, 0, 0], [0, 0, 0], [0, 0, 0, 0]),
    lambda r: r.ik_acceleration(np.zeros((2, 4)) + [0, 1, 0, 0], np.zeros((3, 4)), np.zeros(4)),
], ids=["velocity-batch-mismatch", "velocity-q3", "acceleration-qd3", "acceleration-mismatch"])
def test_velocity_mismatched_shapes_input_error(paper, call):
    with pytest.raises(scarasim.InputError):
        call(paper)


# =========================================================================== workspace


def test_workspace_ranges_by_hand(paper, cobra):
    # paper: theta2 limited to +-150 deg, so the arm folds no further than 150 deg:
    # r_min = sqrt(L1^2 + L2^2 + 2 L1 L2 cos150) = sqrt(0.0625 + 0.0225 - 0.075 * 0.8660254038)
    #       = sqrt(0.085 - 0.0649519053) = sqrt(0.0200480947) = 0.1415912946
    # r_max = L1 + L2 = 0.4; z in [0 - 0.075, 0 - 0] = [-0.075, 0]
    w = kinematics.workspace(paper)
    assert w.r_min == pytest.approx(0.1415912946, abs=1e-9)
    assert w.r_max == pytest.approx(0.4, abs=1e-12)
    assert (w.z_min, w.z_max) == (pytest.approx(-0.075), pytest.approx(0.0))
    # cobra: cos157.5 = -0.9238795325; r_min^2 = 0.105625 + 0.075625 - 2 * 0.089375 * 0.9238795325
    #   = 0.18125 - 0.1651434665 = 0.0161065335 -> r_min = 0.1269115186
    # z in [0.387 - 0.21, 0.387 - 0] = [0.177, 0.387]
    w = kinematics.workspace(cobra)
    assert w.r_min == pytest.approx(0.1269115186, abs=1e-9)
    assert w.r_max == pytest.approx(0.6, abs=1e-12)
    assert (w.z_min, w.z_max) == (pytest.approx(0.177), pytest.approx(0.387))


def test_reachable_xy(paper):
    # on the x axis: 0.3 reachable; 0.12 only with |theta2| = 160 deg (beyond 150): no;
    # 0.45 beyond 0.4: no
    assert kinematics.reachable_xy(paper, [0.3, 0.12, 0.45], [0.0, 0.0, 0.0]).tolist() == \
        [True, False, False]


# =========================================================================== warnings


@pytest.mark.parametrize("which", ["velocity", "acceleration"])
@pytest.mark.parametrize("single", [False, True], ids=["batch", "single"])
def test_singular_emits_no_warning(paper, which, single):
    q = np.array([[0.3, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    xd = np.array([0.1, 0.0, 0.0, 0.0])

    def call(qq):
        if which == "velocity":
            return paper.ik_velocity(qq, xd)
        return paper.ik_acceleration(qq, np.zeros(4), xd)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        if single:
            with pytest.raises(scarasim.SingularityError):
                call(q[0])
        else:
            assert np.all(np.isnan(call(q)[0]))


def test_non_finite_target_raises_input_error_without_warning(paper):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(scarasim.InputError):
            paper.ik([0.3, 0.2, 0.0, np.inf])


def test_batch_ik_with_nan_emits_no_warning(paper):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = paper.ik(np.array([[np.nan, 0.2, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.3, 0.2, -0.01, 0]]))
    assert b.reachable.tolist() == [[False, False], [False, False], [True, True]]
