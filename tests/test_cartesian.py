"""Cartesian paths: the tool point of the planned joint reference stays on the line or arc to
1e-9 m (forward kinematics at the knots and between them), the joints stay within their rate
limits (sampled), and paths that cannot be followed are refused with the first offending point
located by hand geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scarasim.motion import cartesian
from scarasim.model import kinematics
from scarasim.common.errors import InputError, MissingDataError

L1, L2 = 0.25, 0.15
V = np.array([3.0, 1.5, 0.5, 6.0])
A = np.array([20.0, 20.0, 5.0, 50.0])
ON_PATH = 1e-9  # m


def _times(plan, n=20001):
    """Uniform samples, the knots, and points between the knots (quarter, half, ...)."""
    b = plan.reference.breaks
    between = (b[:-1, None] + np.linspace(0, 1, 9)[1:-1] * np.diff(b)[:, None]).ravel()
    return np.unique(np.concatenate([np.linspace(0, b[-1], n), b, between]))


def _tool(robot, plan, t):
    q = plan.reference.evaluate(t)[0]
    return kinematics.tool_pose(robot, q), q


def _distance_to_segment(p, a, b):
    ab = b - a
    u = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + u[:, None] * ab), axis=1), u


@pytest.mark.parametrize("scaling", cartesian.SCALINGS)
@pytest.mark.parametrize("start,end,elbow", [
    ([0.30, 0.0, -0.01, 0.0], [0.25, 0.15, -0.01, 0.0], "pos"),
    ([0.30, -0.10, -0.01, 0.0], [0.10, 0.30, -0.05, 1.0], "pos"),
    ([0.20, 0.25, -0.02, 0.3], [0.32, -0.05, -0.06, -0.5], "neg"),
])
def test_line_stays_on_the_line(paper, start, end, elbow, scaling):
    plan = cartesian.line(paper, start, end, elbow=elbow, scaling=scaling)
    t = _times(plan)
    pose, q = _tool(paper, plan, t)
    a, b = np.array(start[:3]), np.array(end[:3])
    dist, u = _distance_to_segment(pose[:, :3], a, b)
    assert dist.max() < ON_PATH, dist.max()
    # and where it should be when: the time scaling's s(t)
    want = plan.path.pose(cartesian.path_parameter(scaling, t, plan.duration))
    assert np.max(np.linalg.norm(pose[:, :3] - want[:, :3], axis=1)) < ON_PATH
    # phi turns linearly with the path parameter
    np.testing.assert_allclose(pose[:, 3], want[:, 3], atol=1e-8)
    # it travels from start to end, monotonically, and the branch is kept
    assert u[0] == 0.0 and u[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(u) >= -1e-12)
    assert np.all(np.sign(q[:, 1]) == (1 if elbow == "pos" else -1))
    assert plan.max_deviation_m < 1e-10


@pytest.mark.parametrize("scaling", cartesian.SCALINGS)
def test_arc_stays_on_the_circle(paper, scaling):
    center = np.array([0.25, 0.05])
    start = [0.30, 0.0, -0.02, 0.0]
    plan = cartesian.arc(paper, start, center, 1.5 * math.pi, end_z=-0.03, scaling=scaling)
    t = _times(plan)
    pose, _ = _tool(paper, plan, t)
    radius = math.hypot(0.05, 0.05)
    assert plan.path.radius == pytest.approx(radius)
    assert np.max(np.abs(np.hypot(*(pose[:, :2] - center).T) - radius)) < ON_PATH
    # z follows the polar angle linearly: a helix from -0.02 to -0.03 over 270 deg
    ang = np.unwrap(np.arctan2(pose[:, 1] - center[1], pose[:, 0] - center[0]))
    frac = (ang - ang[0]) / (1.5 * math.pi)
    assert np.max(np.abs(pose[:, 2] - (-0.02 - 0.01 * frac))) < ON_PATH
    assert frac[-1] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("make", [
    lambda r: cartesian.line(r, [0.30, 0.0, -0.01], [0.25, 0.15, -0.01]),
    lambda r: cartesian.line(r, [0.30, 0.0, -0.01], [0.30, 0.0, -0.07], scaling="trapezoidal"),
    lambda r: cartesian.arc(r, [0.30, 0.0, -0.02], [0.25, 0.05], 1.5 * math.pi),
])
def test_time_scaling_respects_the_joint_limits(paper, make):
    plan = make(paper)
    t = _times(plan, 40001)
    _, qd, qdd = plan.reference.evaluate(t)
    vr, ar = np.abs(qd).max(axis=0) / V, np.abs(qdd).max(axis=0) / A
    assert np.all(vr <= 1.0) and np.all(ar <= 1.0)
    # the fastest within them: the tightest joint is within the planner's margin of its limit
    assert max(vr.max(), ar.max()) > 1.0 - 3 * cartesian.RATE_MARGIN
    # at rest at both ends
    q, qd, _ = plan.reference.evaluate(np.array([0.0, plan.duration]))
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    np.testing.assert_allclose(kinematics.tool_pose(paper, q)[:, :3],
                               plan.path.pose(np.array([0.0, 1.0]))[:, :3], atol=1e-12)
    # q_start is the IK of the start on the chosen branch
    sol = paper.ik(plan.path.pose(0.0), elbow=plan.elbow)[0]
    np.testing.assert_allclose(plan.reference.q_start[:3], sol.q[:3], atol=1e-12)


def test_given_duration_and_missing_limits(paper, cobra):
    plan = cartesian.line(paper, [0.30, 0.0, -0.01], [0.25, 0.15, -0.01])
    slow = cartesian.line(paper, [0.30, 0.0, -0.01], [0.25, 0.15, -0.01],
                          duration=2 * plan.duration, t_final=3.0)
    assert slow.duration == pytest.approx(2 * plan.duration)
    assert slow.reference.t_final == 3.0
    with pytest.raises(InputError, match="too short .*theta"):
        cartesian.line(paper, [0.30, 0.0, -0.01], [0.25, 0.15, -0.01],
                       duration=0.5 * plan.duration)
    with pytest.raises(MissingDataError, match=r"\[limits\] velocity"):
        cartesian.line(cobra, [0.40, 0.0, 0.2], [0.35, 0.2, 0.2])
    timed = cartesian.line(cobra, [0.40, 0.0, 0.2], [0.35, 0.2, 0.2], duration=1.0)
    pose, _ = _tool(cobra, timed, _times(timed, 2001))
    dist, _ = _distance_to_segment(pose[:, :3], np.array([0.40, 0.0, 0.2]),
                                   np.array([0.35, 0.2, 0.2]))
    assert dist.max() < ON_PATH


# --------------------------------------------------------------------------- refusals


def test_refuses_a_line_that_leaves_the_workspace(paper):
    with pytest.raises(cartesian.PathOutsideWorkspace) as err:
        cartesian.line(paper, [0.35, 0.0, -0.01], [0.35, 0.30, -0.01])
    p = err.value.point
    # hand: r = 0.4 at y = sqrt(0.4^2 - 0.35^2)
    y_out = math.sqrt(0.4 ** 2 - 0.35 ** 2)
    assert p.s == pytest.approx(y_out / 0.30, abs=1e-8)
    assert p.position[1] == pytest.approx(y_out, abs=1e-8)
    assert p.distance == pytest.approx(y_out, abs=1e-8)
    assert p.reason == "outside the workspace"
    assert "leaves the workspace at s = 0.6454972" in str(err.value)


def test_refuses_a_line_into_the_stretched_singularity(paper):
    with pytest.raises(cartesian.PathSingular) as err:
        cartesian.line(paper, [0.30, 0.0, -0.01], [0.40, 0.0, -0.01])
    p = err.value.point
    # hand: |sin theta2| = 1e-3 at r^2 = L1^2 + L2^2 + 2 L1 L2 cos(asin 1e-3)
    r = math.sqrt(L1 ** 2 + L2 ** 2 + 2 * L1 * L2 * math.cos(math.asin(1e-3)))
    assert p.s == pytest.approx((r - 0.30) / 0.10, abs=1e-8)
    assert p.reason == "singular"
    assert "crosses a singularity" in str(err.value)
    # an arc on the outer circle is singular from its first point
    with pytest.raises(cartesian.PathSingular) as err:
        cartesian.arc(paper, [0.40, 0.0, -0.01], [0.0, 0.0], 0.5)
    assert err.value.point.s == 0.0


def test_refuses_a_line_below_the_quill_stroke(paper):
    with pytest.raises(cartesian.PathJointLimit) as err:
        cartesian.line(paper, [0.30, 0.0, -0.01], [0.30, 0.0, -0.09])
    p = err.value.point
    # d3 = 75 mm, give or take the joint-limit rounding tolerance (1e-9 m, 1.25e-8 in s)
    assert p.s == pytest.approx((0.075 - 0.01) / 0.08, abs=2e-8)
    assert p.position[2] == pytest.approx(-0.075, abs=2e-9)
    assert "d3" in p.detail


def test_refuses_an_arc_past_the_theta1_limit(paper):
    with pytest.raises(cartesian.PathJointLimit) as err:
        cartesian.arc(paper, [0.30, 0.0, -0.01], [0.0, 0.0], math.radians(400))
    p = err.value.point
    # hand: on the circle r = 0.3, theta1 = polar angle - beta (elbow pos); theta1 = 175 deg
    c2 = (0.09 - L1 ** 2 - L2 ** 2) / (2 * L1 * L2)
    beta = math.atan2(L2 * math.sqrt(1 - c2 * c2), L1 + L2 * c2)
    assert p.s == pytest.approx((math.radians(175) + beta) / math.radians(400), abs=1e-8)
    assert "theta1" in p.detail
    # the other branch turns theta1 the other way round the circle: it meets the limit later
    with pytest.raises(cartesian.PathJointLimit) as err2:
        cartesian.arc(paper, [0.30, 0.0, -0.01], [0.0, 0.0], math.radians(400), elbow="neg")
    assert err2.value.point.s == pytest.approx((math.radians(175) - beta) / math.radians(400),
                                               abs=1e-8)


def test_check_path_is_quiet_on_a_good_path(paper):
    assert cartesian.check_path(paper, cartesian.line_path([0.3, 0, -0.01], [0.25, 0.15, -0.01])) \
        is None


def test_bad_path_inputs(paper):
    with pytest.raises(InputError, match="same pose"):
        cartesian.line_path([0.3, 0, 0], [0.3, 0, 0])
    with pytest.raises(InputError, match=r"\(x, y, z\)"):
        cartesian.line_path([0.3, 0], [0.3, 0.1, 0])
    with pytest.raises(InputError, match="sweep"):
        cartesian.arc_path([0.3, 0, 0], [0, 0], 0.0)
    with pytest.raises(InputError, match="radius is zero"):
        cartesian.arc_path([0.3, 0, 0], [0.3, 0], 1.0)
    with pytest.raises(InputError, match="center"):
        cartesian.arc_path([0.3, 0, 0], [0.3, 0, 0], 1.0)
    with pytest.raises(InputError, match="elbow"):
        cartesian.line(paper, [0.3, 0, -0.01], [0.25, 0.15, -0.01], elbow="both")
    with pytest.raises(InputError, match="scaling"):
        cartesian.line(paper, [0.3, 0, -0.01], [0.25, 0.15, -0.01], scaling="cubic")
    with pytest.raises(InputError, match="tolerance"):
        cartesian.line(paper, [0.3, 0, -0.01], [0.25, 0.15, -0.01], tolerance=0.0)


def test_cartesian_reference_drives_the_closed_loop(paper):
    from dataclasses import replace

    from scarasim.sim.simulation import simulate

    devs = []
    for factor in (1.0, 2.0):
        plan = cartesian.line(paper, [0.30, 0.0, -0.01], [0.25, 0.15, -0.01])
        if factor != 1.0:
            plan = cartesian.line(paper, [0.30, 0.0, -0.01], [0.25, 0.15, -0.01],
                                  duration=factor * plan.duration)
        ref = replace(plan.reference, t_final=plan.duration + 0.5)
        res = simulate(paper, ref)
        assert res.success
        xy = np.column_stack([res["x"], res["y"]])
        dist, _ = _distance_to_segment(xy, np.array([0.30, 0.0]), np.array([0.25, 0.15]))
        # the simulation's own path metric measures the same thing (its ideal path is the line)
        assert res.summary["max_path_deviation_mm"] == pytest.approx(1e3 * dist.max(), rel=1e-3)
        assert res.summary["final_tool_error_mm"] < 0.01
        devs.append(dist.max())
    # at full speed about a millimetre off the line; twice as slow, far less
    assert 0.5e-3 < devs[0] < 2e-3
    assert devs[1] < 0.3 * devs[0]
