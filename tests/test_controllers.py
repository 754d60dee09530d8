"""Controllers beyond the paper's PD: steady depth error under a thrust, PID, anti-windup,
gravity and thrust feed-forward, selected in the robot file or by override.

Sign conventions of docs/model.md: d3 grows downward, gravity enters tau3 as -m3 g (it pulls the
quill down), the drilling thrust -(F0 + C max(d3', 0)) pushes it up.  At rest the drive must
supply Q3 = F0 - m3 g, i.e. i3 = (F0 - m3 g) / (k3 eta3 KT3) and V3 = R3 i3 = Kp3 e3 with a PD,
so the quill settles e3 = R3 (F0 - m3 g) / (k3 eta3 KT3 Kp3) short of its reference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scarasim.motion import trajectory
from scarasim.jobs.drilling import load_job
from scarasim.common.errors import RobotFileError
from scarasim.model.robot import robot_from_dict
from scarasim.sim.simulation import simulate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "drill_job.toml"
HOLD_Q = [0.5, 1.5, 0.04, 0.0]  # quill 40 mm down, 10 mm below a plate at d3 = 30 mm
SURFACE_D3 = 0.03


def _with_controller(robot, **keys):
    data = robot.to_dict()
    data["controller"].update(keys)
    return robot_from_dict(data, source="test")


def _hand_pd_error(robot, f0: float) -> float:
    """e3 = R3 (F0 - m3 g) / (k3 eta3 KT3 Kp3), written out from the paper robot's numbers."""
    R, KT, eta, D, kp = 3.5, 0.047, 1.0, 0.030, 3000.0
    m3g = 0.4 * 9.81
    k3 = 2.0 / D
    assert robot.drives[2].R == R and robot.controller.kp[2] == kp  # the numbers used here
    return R * (f0 - m3g) / (k3 * eta * KT * kp)


@pytest.fixture(scope="module")
def hold_ref(paper):
    return trajectory.hold(paper, HOLD_Q, 3.0)


@pytest.mark.parametrize("f0", [0.0, 10.0, 15.0])
def test_pd_steady_depth_error_matches_hand_value(paper, hold_ref, f0):
    res = simulate(paper, hold_ref, thrust=(SURFACE_D3, f0, 0.0))
    e3 = res.summary["final_error_d3_m"]
    assert e3 == pytest.approx(_hand_pd_error(paper, f0), abs=1e-9)
    # 10 N of thrust: 2.262 mm short (hand: 3.5 * 6.076 / (66.67 * 0.047 * 3000))
    if f0 == 10.0:
        assert e3 == pytest.approx(2.26234e-3, abs=1e-8)
    if f0 == 0.0:  # gravity alone: the quill droops below its reference
        assert e3 < 0


def test_pd_depth_error_of_the_example_job_thrust(paper):
    """The README's number: PD, thrust force of the shipped example job."""
    job = load_job(EXAMPLE)
    expected = _hand_pd_error(paper, job.thrust_force)
    assert expected == pytest.approx(1.5177e-3, abs=1e-7)  # 8 N: 1.518 mm
    res = simulate(paper, trajectory.hold(paper, HOLD_Q, 3.0),
                   thrust=(SURFACE_D3, job.thrust_force, job.thrust_per_feed))
    assert res.summary["final_error_d3_m"] == pytest.approx(expected, abs=1e-9)


def test_pid_removes_the_steady_depth_error(paper, hold_ref):
    res = simulate(paper, hold_ref, thrust=(SURFACE_D3, 10.0, 0.0), ki=[0.0, 0.0, 60000.0])
    assert abs(res.summary["final_error_d3_m"]) < 1e-6
    # the same controller from the robot file
    pid = _with_controller(paper, type="pid", ki=[0.0, 0.0, 60000.0])
    res2 = simulate(pid, hold_ref, thrust=(SURFACE_D3, 10.0, 0.0))
    assert abs(res2.summary["final_error_d3_m"]) < 1e-6
    np.testing.assert_allclose(res2["q3"], res["q3"], atol=1e-12)


def test_pd_gravity_droop_without_feedforward(paper, hold_ref):
    plain = simulate(paper, hold_ref)
    assert plain.summary["final_error_d3_m"] == pytest.approx(_hand_pd_error(paper, 0.0),
                                                              abs=1e-9)
    assert plain.summary["final_error_d3_m"] == pytest.approx(-1.46106e-3, abs=1e-8)


def test_gravity_feedforward_removes_the_droop_with_pd(paper, hold_ref):
    ff = simulate(paper, hold_ref, gravity_feedforward=True)
    assert abs(ff.summary["final_error_d3_m"]) < 1e-9
    from_file = simulate(_with_controller(paper, gravity_feedforward=True), hold_ref)
    assert abs(from_file.summary["final_error_d3_m"]) < 1e-9


def test_thrust_feedforward_cancels_the_known_thrust_with_pd(paper, hold_ref):
    # only the thrust fed forward: the gravity droop is left, as with no thrust at all
    res = simulate(paper, hold_ref, thrust=(SURFACE_D3, 10.0, 0.0), force_feedforward=True)
    assert res.summary["final_error_d3_m"] == pytest.approx(_hand_pd_error(paper, 0.0),
                                                            abs=1e-9)
    # a velocity-proportional thrust is fed forward too: a plunge at 10 mm/s through the
    # surface then follows the run without thrust, but for the short transient where the
    # thrust switches on and the armature current (L/R = 0.37 ms) lags its feed-forward voltage
    plunge = trajectory.point_to_point(paper, [0.5, 1.5, 0.02, 0.0], [0.5, 1.5, 0.06, 0.0],
                                       velocity=[3.0, 1.5, 0.01, 6.0], t_final=5.0)
    with_c = simulate(paper, plunge, thrust=(SURFACE_D3, 5.0, 300.0), force_feedforward=True)
    without = simulate(paper, plunge, force_feedforward=True)
    gap = np.abs(with_c["q3"] - without["q3"])
    assert gap.max() < 1e-4
    assert gap[-1] < 1e-9
    pd_no_ff = simulate(paper, plunge, thrust=(SURFACE_D3, 5.0, 300.0))
    assert np.abs(pd_no_ff["q3"] - without["q3"]).max() > 10 * gap.max()


def test_gravity_and_thrust_feedforward_together_leave_no_error(paper, hold_ref):
    res = simulate(paper, hold_ref, thrust=(SURFACE_D3, 10.0, 0.0),
                   gravity_feedforward=True, force_feedforward=True)
    assert abs(res.summary["final_error_d3_m"]) < 1e-9


def _overshoot(robot, ref, column, target):
    res = simulate(robot, ref)
    assert res.success
    return float(np.max(res[column]) - target), res


@pytest.mark.parametrize("joint", ["theta1", "d3"])
def test_anti_windup_limits_overshoot_of_a_saturating_step(paper, joint):
    if joint == "theta1":
        q0, q1 = [0.0, 1.5, 0.01, 0.0], [1.0, 1.5, 0.01, 0.0]
        ki, kb, col, target = [3000.0, 0.0, 0.0], [20.0, 0.0, 0.0], "q1", 1.0
    else:
        q0, q1 = [0.5, 1.5, 0.01, 0.0], [0.5, 1.5, 0.06, 0.0]
        ki, kb, col, target = [0.0, 0.0, 60000.0], [0.0, 0.0, 50.0], "q3", 0.06
    ref = trajectory.step(paper, q0, q1, t_final=2.0)
    over = {}
    for aw in ("none", "clamping", "back-calculation"):
        robot = _with_controller(paper, type="pid", ki=ki, anti_windup=aw, kb=kb)
        over[aw], res = _overshoot(robot, ref, col, target)
        j = 0 if joint == "theta1" else 2
        assert res.summary["saturated_time_s"][j] > 0.01  # the step does saturate
    assert over["clamping"] < 0.5 * over["none"]
    assert over["back-calculation"] < 0.5 * over["none"]
    # the PD (no integral) is the reference point: PID without anti-windup is far worse
    pd_over, _ = _overshoot(paper, ref, col, target)
    assert over["none"] > pd_over


def test_controller_file_errors(paper):
    with pytest.raises(RobotFileError, match="needs ki"):
        _with_controller(paper, type="pid")
    with pytest.raises(RobotFileError, match="anti_windup"):
        _with_controller(paper, type="pid", ki=[0, 0, 1.0], anti_windup="sometimes")
    with pytest.raises(RobotFileError, match="ki is given but type is 'pd'"):
        _with_controller(paper, ki=[0, 0, 1.0])
