"""Time-optimal references: ruckig's jerk-limited moves and toppra's path parameterization."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ruckig")
pytest.importorskip("toppra")

from scarasim import load_robot  # noqa: E402
from scarasim.common.errors import InputError  # noqa: E402
from scarasim.motion.cartesian import line_path, plan  # noqa: E402
from scarasim.motion.optimal import (JERK_RAMP_S, jerk_limited, jerk_limited_through,  # noqa
                                     time_optimal_path)
from scarasim.motion.trajectory import point_to_point, rate_limits  # noqa: E402

Q0 = [0.0, 0.0, 0.0, 0.0]
Q1 = [1.0, 0.5, 0.05, 0.3]


@pytest.fixture(scope="module")
def paper():
    return load_robot("paper")


def _rates(ref, n=20001):
    t = np.linspace(ref.breaks[0], ref.breaks[-1], n)
    q, qd, qdd = ref.evaluate(t)
    return t, q, qd, qdd


def test_jerk_limited_reference_is_ruckigs_trajectory(paper):
    import ruckig

    ref = jerk_limited(paper, Q0, Q1)
    inp = ruckig.InputParameter(4)
    v, a = rate_limits(paper)
    inp.current_position, inp.target_position = Q0, Q1
    inp.max_velocity, inp.max_acceleration = v.tolist(), a.tolist()
    inp.max_jerk = (a / JERK_RAMP_S).tolist()
    traj = ruckig.Trajectory(4)
    ruckig.Ruckig(4).calculate(inp, traj)
    assert ref.breaks[-1] == pytest.approx(traj.duration, rel=1e-12)
    for t in np.linspace(0.0, traj.duration, 97):
        p, pd, pdd = traj.at_time(float(t))
        q, qd, qdd = ref.evaluate(t)
        assert np.allclose(q, p, atol=1e-12)
        assert np.allclose(qd, pd, atol=1e-10)
        assert np.allclose(qdd, pdd, atol=1e-7)


def test_jerk_limited_respects_every_limit_and_one_joint_reaches_each(paper):
    ref = jerk_limited(paper, Q0, Q1)
    t, q, qd, qdd = _rates(ref)
    v, a = rate_limits(paper)
    j = a / JERK_RAMP_S
    jerk = np.abs(np.diff(qdd, axis=0) / np.diff(t)[:, None])
    assert np.all(np.abs(qd).max(0) <= v * (1 + 1e-9))
    assert np.all(np.abs(qdd).max(0) <= a * (1 + 1e-9))
    assert np.all(jerk.max(0) <= j * (1 + 1e-6))
    assert np.max(np.abs(qd).max(0) / v) == pytest.approx(1.0, abs=1e-6)  # time-optimal: a
    # limit is reached (the velocity of joint 1 here)
    assert np.allclose(q[0], Q0) and np.allclose(q[-1], Q1, atol=1e-12)
    assert np.allclose(qd[[0, -1]], 0.0, atol=1e-12)


def test_jerk_limit_costs_time_against_the_trapezoid_and_less_with_more_jerk(paper):
    trap = point_to_point(paper, Q0, Q1).breaks[-1]
    slow = jerk_limited(paper, Q0, Q1).breaks[-1]
    v, a = rate_limits(paper)
    fast = jerk_limited(paper, Q0, Q1, jerk=1e4 * a).breaks[-1]
    assert trap < fast < slow
    assert fast == pytest.approx(trap, rel=1e-3)  # infinite jerk = the trapezoid


def test_via_points_stop_at_each(paper):
    pts = [Q0, [0.5, 0.2, 0.02, 0.0], Q1]
    ref = jerk_limited_through(paper, pts)
    a = jerk_limited(paper, pts[0], pts[1]).breaks[-1]
    q, qd, _ = ref.evaluate(a)
    assert np.allclose(q, pts[1], atol=1e-12) and np.allclose(qd, 0.0, atol=1e-12)


def test_time_optimal_path_beats_the_quintic_scaling_within_the_same_limits(paper):
    path = line_path([0.30, 0.0, -0.01], [0.25, 0.15, -0.01])
    opt = time_optimal_path(paper, path, gridpoints=400)
    quintic = plan(paper, path).duration
    assert opt.duration < 0.85 * quintic
    t, q, qd, qdd = _rates(opt.reference)
    v, a = rate_limits(paper)
    assert np.all(np.abs(qd).max(0) <= v * (1 + 1e-4))  # collocation: limits at the grid points
    assert np.all(np.abs(qdd).max(0) <= a * (1 + 1e-4))
    # on the path: the tool point of every sample lies on the line (exact IK at the knots)
    p = paper.fk(q)[..., :3, 3]
    start, end = np.array([0.30, 0.0, -0.01]), np.array([0.25, 0.15, -0.01])
    u = end - start
    off = (p - start) - np.outer((p - start) @ u / (u @ u), u)
    assert np.max(np.linalg.norm(off, axis=1)) < 1e-6


def test_force_limits_slow_the_path_down_when_they_bind(paper):
    path = line_path([0.30, 0.0, -0.01], [0.25, 0.15, -0.01])
    free = time_optimal_path(paper, path, force_limits=None, gridpoints=200).duration
    tight = time_optimal_path(paper, path, force_limits=[0.5, 0.5, 50.0], gridpoints=200)
    assert tight.duration > 1.2 * free
    t, q, qd, qdd = _rates(tight.reference, 4001)
    damping = np.array([d.B * d.k ** 2 for d in paper.drives])
    force = paper.inverse_dynamics(q, qd, qdd) + damping * qd[:, :3]
    assert np.max(np.abs(force[:, :2])) <= 0.5 * (1 + 2e-2)  # between grid points: within 2 %


@pytest.mark.parametrize("call, match", [
    (lambda r: jerk_limited(r, Q0, Q0), "same"),
    (lambda r: jerk_limited(r, Q0, Q1, jerk=[1, 1, 0, 1]), "jerk must be four positive"),
    (lambda r: time_optimal_path(r, line_path([0.3, 0, -0.01], [0.25, 0.15, -0.01]),
                                 gridpoints=3), "gridpoints"),
    (lambda r: time_optimal_path(r, line_path([0.3, 0, -0.01], [0.25, 0.15, -0.01]),
                                 force_limits=[1, -1, 1]), "force_limits"),
    (lambda r: jerk_limited_through(r, [Q0]), "at least two"),
])
def test_bad_input(paper, call, match):
    with pytest.raises(InputError, match=match):
        call(paper)


def test_explicit_rates_serve_a_robot_file_without_rate_limits(paper):
    """velocity and acceleration given here stand in for absent [limits] values (the jerk
    follows from the given acceleration)."""
    from scarasim import robot_from_dict

    data = paper.to_dict()
    del data["limits"]["velocity"], data["limits"]["acceleration"]
    bare = robot_from_dict(data)
    v, a = rate_limits(paper)
    ref = jerk_limited(bare, Q0, Q1, velocity=v, acceleration=a)
    assert ref.breaks[-1] == pytest.approx(jerk_limited(paper, Q0, Q1).breaks[-1], rel=1e-12)
