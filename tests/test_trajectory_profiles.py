"""Joint-space profiles: synchronized trapezoidal and quintic moves within the velocity and
acceleration limits, via points (quintic through them, linear segments with parabolic blends
near them), joining.  Limits are checked by dense sampling of the references, independent of
the planners' closed forms; durations against hand arithmetic."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scarasim.motion import trajectory
from scarasim.common.errors import InputError, JointLimitError, MissingDataError

V = np.array([3.0, 1.5, 0.5, 6.0])  # the paper preset's [limits] velocity
A = np.array([20.0, 20.0, 5.0, 50.0])  # and acceleration
SLACK = 1e-9  # relative, rounding


def _sampled(ref, n=20001):
    t = np.linspace(ref.breaks[0], ref.breaks[-1], n)
    # the breakpoints too, both sides: piece ends are where trapezoid peaks sit
    t = np.unique(np.concatenate([t, ref.breaks, np.nextafter(ref.breaks, -np.inf)[1:]]))
    q, qd, qdd = ref.evaluate(t)
    return t, q, qd, qdd


def _assert_within_limits(ref, v=V, a=A):
    _, _, qd, qdd = _sampled(ref)
    assert np.all(np.abs(qd) <= v * (1 + SLACK)), np.abs(qd).max(axis=0)
    assert np.all(np.abs(qdd) <= a * (1 + SLACK)), np.abs(qdd).max(axis=0)
    return np.abs(qd).max(axis=0), np.abs(qdd).max(axis=0)


def test_limits_come_from_the_robot_file(paper):
    v, a = trajectory.rate_limits(paper)
    np.testing.assert_array_equal(v, V)
    np.testing.assert_array_equal(a, A)


def test_trapezoid_hand_values(paper):
    # theta1 by 1 rad: cruise at 3 rad/s reached (v^2/a = 0.45 < 1): T = D/v + v/a
    ref = trajectory.point_to_point(paper, [0, 1, 0, 0], [1, 1, 0, 0])
    assert ref.breaks[-1] == pytest.approx(1 / 3 + 3 / 20, abs=1e-15)
    np.testing.assert_allclose(ref.breaks, [0.0, 0.15, 1 / 3, 1 / 3 + 0.15], atol=1e-15)
    # theta1 by 0.1 rad: triangular, T = 2 sqrt(D / a)
    ref = trajectory.point_to_point(paper, [0, 1, 0, 0], [0.1, 1, 0, 0])
    assert ref.breaks[-1] == pytest.approx(2 * math.sqrt(0.1 / 20), abs=1e-15)
    # d3 by 60 mm (more than v^2/a = 50 mm): 0.06/0.5 + 0.5/5 = 0.22 s; by 40 mm triangular
    ref = trajectory.point_to_point(paper, [0, 1, 0.01, 0], [0, 1, 0.07, 0])
    assert ref.breaks[-1] == pytest.approx(0.22, abs=1e-15)
    ref = trajectory.point_to_point(paper, [0, 1, 0.01, 0], [0, 1, 0.05, 0])
    assert ref.breaks[-1] == pytest.approx(2 * math.sqrt(0.04 / 5), abs=1e-15)


def test_quintic_hand_values(paper):
    # theta2 by 2 rad: velocity-bound, 15/8 * 2 / 1.5 = 2.5 s
    ref = trajectory.point_to_point(paper, [0, -1, 0, 0], [0, 1, 0, 0], profile="quintic")
    assert ref.breaks[-1] == pytest.approx(2.5, abs=1e-14)
    # theta1 by 0.05 rad: acceleration-bound, sqrt(10/sqrt(3) * 0.05 / 20)
    ref = trajectory.point_to_point(paper, [0, 1, 0, 0], [0.05, 1, 0, 0], profile="quintic")
    assert ref.breaks[-1] == pytest.approx(math.sqrt(10 / math.sqrt(3) * 0.05 / 20), abs=1e-14)


_joint = st.tuples(st.floats(-3.0, 3.0), st.floats(-2.5, 2.5), st.floats(0.0, 0.075),
                   st.floats(-6.0, 6.0))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(q0=_joint, q1=_joint, profile=st.sampled_from(trajectory.PROFILES))
def test_fastest_move_respects_limits_and_is_synchronized(paper, q0, q1, profile):
    q0, q1 = np.array(q0), np.array(q1)
    if np.max(np.abs(q1 - q0)) < 1e-6:
        return
    ref = trajectory.point_to_point(paper, q0, q1, profile=profile)
    T = ref.breaks[-1]
    # boundary conditions exact: position, and rest at both ends
    q, qd, qdd = ref.evaluate(np.array([0.0, T]))
    np.testing.assert_allclose(q[0], q0, atol=1e-15)
    np.testing.assert_allclose(q[1], q1, atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    if profile == "quintic":
        np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    vmax, amax = _assert_within_limits(ref)
    # the fastest: one joint sits at a limit
    assert max(np.max(vmax / V), np.max(amax / A)) == pytest.approx(1.0, abs=1e-6)
    # synchronized: every joint on the straight line q0 + s(t) (q1 - q0), same s for all,
    # s rising monotonically from 0 to 1 and reached only at T
    t, q, _, _ = _sampled(ref, 2001)
    d = q1 - q0
    j = int(np.argmax(np.abs(d)))
    s = (q[:, j] - q0[j]) / d[j]
    np.testing.assert_allclose(q, q0 + s[:, None] * d, atol=1e-12)
    assert np.all(np.diff(s) >= -1e-13)
    assert np.all(s[t < T * (1 - 1e-6)] < 1 - 1e-15)


@pytest.mark.parametrize("profile", trajectory.PROFILES)
def test_given_duration_is_kept_and_too_short_is_refused(paper, profile):
    q0, q1 = [0, 1, 0, 0], [1, 0.5, 0.03, 1]
    fast = trajectory.point_to_point(paper, q0, q1, profile=profile)
    slow = trajectory.point_to_point(paper, q0, q1, profile=profile,
                                     t_move=2 * fast.breaks[-1], t_final=5.0)
    assert slow.breaks[-1] == pytest.approx(2 * fast.breaks[-1], rel=1e-12)
    assert slow.t_final == 5.0
    _assert_within_limits(slow)
    np.testing.assert_allclose(slow.q_end, q1, atol=1e-12)
    with pytest.raises(InputError, match="too short.*theta"):
        trajectory.point_to_point(paper, q0, q1, profile=profile, t_move=0.9 * fast.breaks[-1])


def test_missing_limits_name_the_key(cobra):
    with pytest.raises(MissingDataError, match=r"\[limits\] velocity"):
        trajectory.point_to_point(cobra, [0, 1, 0, 0], [1, 1, 0, 0])
    with pytest.raises(MissingDataError, match=r"\[limits\] velocity"):
        trajectory.via_points(cobra, [[0, 1, 0, 0], [0.5, 1, 0, 0], [1, 1, 0, 0]])
    # with a duration, no limits are needed
    ref = trajectory.point_to_point(cobra, [0, 1, 0, 0], [1, 1, 0, 0], t_move=2.0)
    assert ref.breaks[-1] == 2.0
    np.testing.assert_allclose(ref.q_end, [1, 1, 0, 0], atol=1e-12)
    # explicit limits serve a robot without any
    ref = trajectory.point_to_point(cobra, [0, 1, 0, 0], [1, 1, 0, 0], velocity=V, acceleration=A)
    assert ref.breaks[-1] == pytest.approx(1 / 3 + 3 / 20)


def test_point_to_point_bad_inputs(paper):
    with pytest.raises(InputError, match="same"):
        trajectory.point_to_point(paper, [0, 1, 0, 0], [0, 1, 0, 0])
    assert trajectory.point_to_point(paper, [0, 1, 0, 0], [0, 1, 0, 0], t_move=0.5).kind == "hold"
    with pytest.raises(InputError, match="profile"):
        trajectory.point_to_point(paper, [0, 1, 0, 0], [1, 1, 0, 0], profile="cubic")
    with pytest.raises(JointLimitError, match="d3"):
        trajectory.point_to_point(paper, [0, 1, 0, 0], [0, 1, 0.2, 0])
    with pytest.raises(InputError, match="four positive"):
        trajectory.point_to_point(paper, [0, 1, 0, 0], [1, 1, 0, 0], velocity=[1, 1, -1, 1])
    with pytest.raises(InputError, match="positive number of seconds"):
        trajectory.point_to_point(paper, [0, 1, 0, 0], [1, 1, 0, 0], t_move=-1.0)


VIAS = np.array([[0.0, 1.0, 0.00, 0.0], [0.5, 1.5, 0.02, 0.0], [1.0, 1.2, 0.04, 0.5],
                 [0.2, 0.3, 0.0, 0.0]])


def test_quintic_via_points_pass_through_every_point(paper):
    ref = trajectory.via_points(paper, VIAS, profile="quintic")
    assert len(ref.breaks) == len(VIAS)
    q, qd, qdd = ref.evaluate(ref.breaks)
    np.testing.assert_allclose(q, VIAS, atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    # C2 at the interior points: both pieces agree on q, q', q''
    for k in (1, 2):
        left = ref.evaluate(np.nextafter(ref.breaks[k], -np.inf))
        right = ref.evaluate(ref.breaks[k])
        for a, b in zip(left, right):
            np.testing.assert_allclose(a, b, atol=1e-7)
    # it does not stop at the point where theta1 keeps going: v = mean of the two slopes
    assert qd[1, 0] > 0.1
    # where theta2 turns back (1 -> 1.5 -> 1.2) the via velocity is zero
    assert qd[1, 1] == pytest.approx(0.0, abs=1e-12)
    vmax, amax = _assert_within_limits(ref)
    assert max(np.max(vmax / V), np.max(amax / A)) == pytest.approx(1.0, abs=1e-6)
    # faster than stopping at each point with the fastest quintic per segment
    stops = sum(trajectory.point_to_point(paper, a, b, profile="quintic").breaks[-1]
                for a, b in zip(VIAS[:-1], VIAS[1:]))
    assert ref.breaks[-1] < stops


def test_blended_via_points_lspb(paper):
    ref = trajectory.via_points(paper, VIAS, profile="trapezoidal")
    T = ref.breaks[-1]
    q, qd, _ = ref.evaluate(np.array([0.0, T]))
    np.testing.assert_allclose(q, VIAS[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    _, qs, qds, qdds = _sampled(ref)
    assert np.all(np.abs(qds) <= V * (1 + SLACK))
    # accelerations are 0 or +-the limit: parabolic blends at full acceleration
    mid = 0.5 * (ref.breaks[:-1] + ref.breaks[1:])
    acc = ref.evaluate(mid)[2]
    on = np.isclose(np.abs(acc), A, rtol=1e-12) | np.isclose(acc, 0.0, atol=1e-12)
    assert np.all(on)
    # C1: continuous position and velocity across every breakpoint
    for b in ref.breaks[1:-1]:
        left = ref.evaluate(np.nextafter(b, -np.inf))
        right = ref.evaluate(b)
        np.testing.assert_allclose(left[0], right[0], atol=1e-12)
        np.testing.assert_allclose(left[1], right[1], atol=1e-9)
    # not a stop at the interior points: theta1 still moves at the via times
    # (the interior points are passed near, not through)
    assert np.min(np.abs(qds[:, 0][(qs[:, 0] > 0.3) & (qs[:, 0] < 0.9)])) > 0.1


def test_via_point_durations_given_and_refused(paper):
    ref = trajectory.via_points(paper, VIAS, profile="quintic", durations=[1.0, 1.0, 1.0])
    np.testing.assert_allclose(ref.breaks, [0, 1, 2, 3])
    np.testing.assert_allclose(ref.evaluate(ref.breaks)[0], VIAS, atol=1e-12)
    with pytest.raises(InputError, match="break the .* limit"):
        trajectory.via_points(paper, VIAS, profile="quintic", durations=[0.05, 0.05, 0.05])
    with pytest.raises(InputError, match="do not fit"):
        trajectory.via_points(paper, VIAS, profile="trapezoidal", durations=[0.05, 0.05, 0.05])
    with pytest.raises(InputError, match="3 positive numbers"):
        trajectory.via_points(paper, VIAS, durations=[1.0, 1.0])
    with pytest.raises(InputError, match="same"):
        trajectory.via_points(paper, [VIAS[0], VIAS[0], VIAS[1]])
    with pytest.raises(InputError, match=r"\(n, 4\)"):
        trajectory.via_points(paper, [[0, 1, 0]])
    with pytest.raises(JointLimitError, match="point 2"):
        trajectory.via_points(paper, [VIAS[0], [0, 3.0, 0, 0], VIAS[1]])


def test_peak_rates_match_dense_sampling(paper):
    for ref in (trajectory.via_points(paper, VIAS, profile="quintic"),
                trajectory.point_to_point(paper, VIAS[0], VIAS[2]),
                trajectory.quintic(paper, VIAS[0], VIAS[3], 1.3)):
        vmax, amax = trajectory.peak_rates(ref)
        _, _, qd, qdd = _sampled(ref, 200001)
        np.testing.assert_allclose(vmax, np.abs(qd).max(axis=0), rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(amax, np.abs(qdd).max(axis=0), rtol=1e-6, atol=1e-12)


def test_quintic_hermite_meets_its_end_conditions():
    rng = np.random.default_rng(7)
    p0, v0, a0, p1, v1, a1 = rng.normal(size=(6, 4))
    h = 0.37
    c = trajectory.quintic_hermite_coefficients(p0, v0, a0, p1, v1, a1, h)  # (6, 4)
    P = np.polynomial.polynomial
    for j in range(4):
        cj = c[:, j]
        assert P.polyval(0.0, cj) == pytest.approx(p0[j])
        assert P.polyval(h, cj) == pytest.approx(p1[j], abs=1e-12)
        assert P.polyval(h, P.polyder(cj)) == pytest.approx(v1[j], abs=1e-12)
        assert P.polyval(0.0, P.polyder(cj, 2)) == pytest.approx(a0[j], abs=1e-12)
        assert P.polyval(h, P.polyder(cj, 2)) == pytest.approx(a1[j], abs=1e-11)


def test_concatenate_and_hold(paper):
    a = trajectory.point_to_point(paper, VIAS[0], VIAS[1])
    h = trajectory.hold(paper, VIAS[1], 0.25)
    b = trajectory.point_to_point(paper, VIAS[1], VIAS[2], profile="quintic")
    joined = trajectory.concatenate([a, h, b])
    Ta, Tb = a.breaks[-1], b.breaks[-1]
    assert joined.breaks[-1] == pytest.approx(Ta + 0.25 + Tb)
    t = np.linspace(0, Tb, 101)
    np.testing.assert_allclose(joined.evaluate(Ta + 0.25 + t)[0], b.evaluate(t)[0], atol=1e-12)
    np.testing.assert_allclose(joined.evaluate(Ta + 0.1)[0], VIAS[1], atol=1e-15)
    with pytest.raises(InputError, match="starts at"):
        trajectory.concatenate([a, b, h])
    with pytest.raises(InputError, match="step"):
        trajectory.concatenate([a, trajectory.step(paper, VIAS[1], VIAS[2])])
    with pytest.raises(InputError, match="nothing"):
        trajectory.concatenate([])
    with pytest.raises(InputError, match="hold time"):
        trajectory.hold(paper, VIAS[0], 0.0)


def test_planned_references_drive_the_closed_loop(paper):
    from scarasim.sim.simulation import simulate

    ref = trajectory.via_points(paper, VIAS[:3], profile="trapezoidal", t_final=2.0)
    res = simulate(paper, ref)
    assert res.success
    np.testing.assert_allclose(res["q1_ref"], ref.evaluate(res.t)[0][:, 0], atol=1e-12)
    assert abs(res.summary["final_error_theta1_rad"]) < 1e-4
