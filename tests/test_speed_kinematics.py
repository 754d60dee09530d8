"""Single-pose fast paths of fk and ik (model/scalarkin.py, issue 15): the same numbers as the
numpy path (IK bit for bit, FK within 1 ulp: math.cos against numpy's cos), the same errors, and
the fast path really taken for a plain pose."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import scarasim
from scarasim.common.errors import InputError, JointLimitError, UnreachableError
from scarasim.model import kinematics

ROBOTS = {name: scarasim.load_robot(name) for name in ("paper", "cobra600")}
PROPERTY = settings(max_examples=200, deadline=None)
angles = st.floats(-20.0, 20.0)


@PROPERTY
@given(name=st.sampled_from(sorted(ROBOTS)), t1=angles, t2=angles, d3=st.floats(-1, 1), t4=angles)
def test_fk_single_equals_the_batch_path(name, t1, t2, d3, t4):
    robot = ROBOTS[name]
    q = [t1, t2, d3, t4]
    fast = kinematics.fk(robot, q)
    assert fast.shape == (4, 4) and fast.dtype == np.float64
    ref = kinematics._fk_numpy(robot, np.array([q]))[0]  # the batch path, untouched
    np.testing.assert_array_max_ulp(fast, ref, maxulp=1)
    for form in (tuple(q), np.array(q), np.array(q, dtype=np.float32).astype(float)):
        np.testing.assert_array_max_ulp(kinematics.fk(robot, form),
                                        kinematics._fk_numpy(robot, np.asarray(form, float)), 1)


def test_fk_single_takes_the_fast_path(paper, monkeypatch):
    def no_numpy(*args):
        raise AssertionError("the numpy path was taken for one plain pose")

    monkeypatch.setattr(kinematics, "_fk_numpy", no_numpy)
    T = paper.fk([0.0, 0.0, 0.01, 0.0])
    # hand value: stretched arm along x, L1 + L2 = 0.4 m, z = d1 - d3 - d4 = -0.01
    np.testing.assert_array_equal(T, [[1, 0, 0, 0.4], [0, -1, 0, 0], [0, 0, -1, -0.01],
                                      [0, 0, 0, 1]])
    assert T[0, 1] == 0.0 and T.flags.writeable
    T[0, 0] = 5.0  # the caller's copy: the next call is not affected
    assert paper.fk([0.0, 0.0, 0.01, 0.0])[0, 0] == 1.0


def _outcome(fn):
    """fn()'s result, or its exception's type and text."""
    try:
        return fn()
    except Exception as exc:  # noqa: BLE001 - comparing the exception is the point
        return type(exc), str(exc)


@pytest.mark.parametrize("q", [[0, 0, 0], [[0, 0, 0, 0]], "abcd", [0, 0, 0, "x"], ["1", 0, 0, 0],
                               [0, 0, 0, 1j], np.zeros((4, 4)), [True, 0, 0, 0], None])
def test_fk_odd_inputs_meet_the_numpy_path(paper, q):
    """Whatever is not one plain pose goes to the numpy path: same result or same error."""
    fast = _outcome(lambda: kinematics.fk(paper, q))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(kinematics, "fk_single", lambda robot, q: None)
        ref = _outcome(lambda: kinematics.fk(paper, q))
    if isinstance(ref, tuple):
        assert fast == ref
    else:
        np.testing.assert_array_equal(fast, ref)


def test_fk_infinite_angle_is_nan_as_before(paper):
    with np.errstate(invalid="ignore"):
        T = paper.fk([math.inf, 0.0, 0.0, 0.0])
    assert np.isnan(T[0, 0]) and np.isnan(T[0, 3]) and T[2, 3] == 0.0 - 0.0 - paper.geometry.d4


def _solutions(robot, p, elbow):
    return [(s.elbow, s.q.tolist(), s.within_limits, s.violations)
            for s in kinematics.ik(robot, p, elbow=elbow)]


@PROPERTY
@given(name=st.sampled_from(sorted(ROBOTS)), r=st.floats(0.0, 1.0), alpha=angles,
       z=st.floats(-0.5, 0.5), phi=angles, elbow=st.sampled_from(["both", "pos", "neg"]))
def test_ik_single_equals_the_numpy_path_bit_for_bit(name, r, alpha, z, phi, elbow):
    robot = ROBOTS[name]
    g = robot.geometry
    radius = abs(g.L1 - g.L2) + r * (g.L1 + g.L2 - abs(g.L1 - g.L2))
    p = [radius * math.cos(alpha), radius * math.sin(alpha), z, phi]
    try:
        fast = _solutions(robot, p, elbow)
    except (UnreachableError, JointLimitError) as exc:
        fast = (type(exc), str(exc))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(kinematics, "_ik_single_fast", lambda robot, target, names: None)
        try:
            ref = _solutions(robot, p, elbow)
        except (UnreachableError, JointLimitError) as exc:
            ref = (type(exc), str(exc))
    assert fast == ref
    # and the batch path (numpy below 2048 targets) gives the same joints
    batch = kinematics.ik(robot, np.array([p]), elbow=elbow)
    if isinstance(fast, list):
        got = np.array([q for _, q, _, _ in fast])
        np.testing.assert_array_equal(got, batch.q.reshape(-1, 4))


def test_ik_single_takes_the_fast_path(paper, monkeypatch):
    def no_numpy(*args):
        raise AssertionError("the numpy path was taken for one plain target")

    monkeypatch.setattr(kinematics, "_ik_branch", no_numpy)
    pos, neg = paper.ik([0.25, 0.15, -0.01, 0.0])
    # hand values (tests/test_kinematics.py): theta2 = +-90 deg, theta1 = 0 on the pos branch
    np.testing.assert_allclose(pos.q, [0.0, math.pi / 2, 0.01, -math.pi / 2], rtol=0, atol=1e-15)
    assert neg.q[1] == pytest.approx(-math.pi / 2, abs=1e-15)
    assert pos.within_limits and neg.within_limits


@pytest.mark.parametrize("target, error", [
    ([0.3, 0.4, 0.0, 0.0], UnreachableError),       # r = 0.5 beyond 0.4
    ([0.03, 0.04, 0.0, 0.0], UnreachableError),     # r = 0.05 inside 0.1
    ([0.3, 0.2, 0.01, 0.0], JointLimitError),       # d3 = -0.01 below its limit on both branches
    ([math.nan, 0.2, 0.0, 0.0], InputError),
    ([math.inf, -math.inf, 0.0, 0.0], InputError),
    ([0.3, 0.2, 0.0], InputError),
])
def test_ik_single_errors_unchanged(paper, target, error):
    with pytest.raises(error) as fast:
        paper.ik(target)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(kinematics, "_ik_single_fast", lambda robot, t, names: None)
        with pytest.raises(error) as ref:
            paper.ik(target)
    assert str(fast.value) == str(ref.value)


def test_ik_single_one_branch_outside_its_limits():
    """theta2 in [-10, 145] deg: the neg branch's violation text is the numpy path's."""
    robot = scarasim.robot_from_dict({
        "name": "custom", "geometry": {"L1": 0.3, "L2": 0.2, "d1": 0.4, "d4": 0.05},
        "limits": {"theta1_deg": [-170.0, 170.0], "theta2_deg": [-10.0, 145.0],
                   "d3": [0.0, 0.2], "theta4_deg": [-360.0, 360.0]}})
    p = robot.tool_pose([0.2, math.radians(60), 0.05, 0.0]).tolist()
    pos, neg = robot.ik(p)
    assert pos.within_limits and not neg.within_limits
    assert neg.violations == ("theta2 = -60 deg outside [-10, 145] deg",)
