"""Closed-loop simulation (issue 4): the right-hand side against the library's own blocks,
the integrator against a tight DOP853 reference, steady states by hand, saturation, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import scarasim
from scarasim.model import dynamics, drives
from scarasim.sim import kernel
from scarasim.motion import scenarios, trajectory
from scarasim.sim.simulation import COLUMNS, kinematic_run, simulate

CASES = list(scenarios.PAPER_CASES)


@pytest.fixture(scope="module")
def robot():
    return scarasim.load_robot("paper")


def numpy_rhs(robot, ref, rotor_coupling=True, external_force=(0.0, 0.0, 0.0)):
    """The closed loop wired from dynamics.py and drives.py, block by block (no kernel code)."""
    kp = np.array(robot.controller.kp)
    kd = np.array(robot.controller.kd)
    vs = np.array([d.Vs for d in robot.drives])

    def f(t, x):
        q, qd, i = x[:3], x[3:6], x[6:9]
        qr, qdr, _ = ref.evaluate(t)
        v = np.clip(kp * (qr[:3] - q) + kd * (qdr[:3] - qd), -vs, vs)
        di = np.array([drives.current_rate(d, v[j], i[j], drives.motor_speed(d, qd[j]))
                       for j, d in enumerate(robot.drives)])
        Q = np.array([drives.joint_force(d, i[j], qd[j]) for j, d in enumerate(robot.drives)])
        qdd = dynamics.forward_dynamics(robot, q, qd, Q + np.asarray(external_force),
                                        rotor_coupling=rotor_coupling)
        return np.concatenate([qd, qdd, di])

    return f


@pytest.mark.parametrize("coupling", [True, False])
def test_kernel_rhs_equals_the_blocks(robot, coupling):
    rng = np.random.default_rng(1)
    ref = scenarios.paper_reference(robot, "paper-3")
    f = numpy_rhs(robot, ref, rotor_coupling=coupling, external_force=(0.1, -0.2, 5.0))
    P = kernel.pack(robot, rotor_coupling=coupling, external_force=(0.1, -0.2, 5.0))
    for _ in range(200):
        t = rng.uniform(-0.1, 2.6)
        x = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(0, 0.07, 1),
                            rng.uniform(-5, 5, 3), rng.uniform(-8, 8, 3), rng.uniform(-1, 1, 3)])
        dx = np.empty(kernel.NX)
        kernel.rhs(t, x, P, ref.breaks, ref.coefs, dx)
        np.testing.assert_allclose(dx[:9], f(t, x[:9]), rtol=1e-12, atol=1e-9)
        qr, qdr, _ = ref.evaluate(t)
        np.testing.assert_allclose(dx[9:], qr[:3] - x[:3], rtol=1e-13, atol=1e-14)  # z integrates e


def tight_reference(robot, ref, t_eval, rotor_coupling=True, P=None):
    """DOP853 at rtol = atol = 1e-12 on the compiled right-hand side (itself checked above),
    for the robot's parameter vector or the given P."""
    P = kernel.pack(robot, rotor_coupling=rotor_coupling) if P is None else P

    def f(t, x):
        dx = np.empty(kernel.NX)
        kernel.rhs(t, x, P, ref.breaks, ref.coefs, dx)
        return dx

    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    sol = solve_ivp(f, (t_eval[0], t_eval[-1]), x0, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=t_eval)
    assert sol.success
    return sol.y.T


def assert_meets_the_targets(robot, ref, res) -> np.ndarray:
    """A run's largest joint errors against :func:`tight_reference` within 1e-6 rad and 1e-8 m;
    returns them, (3,)."""
    assert res.success, res.message
    Y = tight_reference(robot, ref, res.t)
    err = np.max(np.abs(res.array(["q1", "q2", "q3"]) - Y[:, :3]), axis=0)
    assert err[0] < 1e-6 and err[1] < 1e-6, err  # rad
    assert err[2] < 1e-8, err  # m
    return err


@pytest.mark.parametrize("mode", ["quintic", "step"])
@pytest.mark.parametrize("case", CASES)
def test_accuracy_against_tight_reference(robot, case, mode):
    ref = scenarios.paper_reference(robot, case, mode=mode)
    res = simulate(robot, ref)
    assert_meets_the_targets(robot, ref, res)
    assert res.t[-1] == pytest.approx(2.5)


def test_steady_state_matches_the_pd_law(robot):
    """theta1, theta2 settle with zero error (no static load on them); the quill droops until
    the PD voltage drives the holding current: e3 = R i3 / Kp3, i3 = -m3 g / (k3 eta3 KT)."""
    res = simulate(robot, scenarios.paper_reference(robot, "paper-3"))
    s = res.summary
    # by hand: i3 = -0.4 * 9.81 / ((2 / 0.030) * 1.0 * 0.047) = -3.924 / 3.13333 = -1.252340 A
    i3 = -0.4 * 9.81 / ((2 / 0.030) * 1.0 * 0.047)
    assert i3 == pytest.approx(-1.252340, abs=1e-6)
    # e3 = 3.5 * (-1.252340) / 3000 = -1.461064e-3 m (the quill sits 1.46 mm low)
    e3 = 3.5 * i3 / 3000.0
    assert s["final_error_d3_m"] == pytest.approx(e3, rel=1e-7)
    assert abs(s["final_error_theta1_rad"]) < 1e-9
    assert abs(s["final_error_theta2_rad"]) < 1e-9
    assert res["i3"][-1] == pytest.approx(i3, rel=1e-7)
    assert res["v3"][-1] == pytest.approx(3.5 * i3, rel=1e-7)


def test_saturation_clamps_exactly_at_supply_voltage(robot):
    ref = scenarios.paper_reference(robot, "paper-3", mode="step")
    res = simulate(robot, ref)
    qr, qdr, _ = ref.evaluate(res.t)
    for j, (kp, kd) in enumerate(zip(robot.controller.kp, robot.controller.kd)):
        pd = kp * (qr[:, j] - res[f"q{j + 1}"]) + kd * (qdr[:, j] - res[f"qd{j + 1}"])
        sat = np.abs(pd) > 24.0
        if j < 2:
            assert sat.sum() > 100  # a step of > 0.7 rad saturates joints 1 and 2
        np.testing.assert_array_equal(np.abs(res[f"v{j + 1}"][sat]), 24.0)
        np.testing.assert_allclose(res[f"v{j + 1}"][~sat], pd[~sat], rtol=1e-12, atol=1e-12)
        assert res.summary["saturated_time_s"][j] == pytest.approx(sat.sum() * 1e-3, abs=2e-3)
    assert res.summary["peak_voltage_v"][0] == 24.0


def test_result_columns_summary_and_immutability(robot):
    ref = scenarios.paper_reference(robot, "paper-1")
    res = simulate(robot, ref, dt_out=2e-3)
    assert list(res.columns) == COLUMNS
    assert len(res.t) == 1251 and res.t[0] == 0.0 and res.t[-1] == pytest.approx(2.5)
    with pytest.raises(ValueError):
        res["q1"][0] = 1.0  # read-only arrays
    with pytest.raises(TypeError):
        res.summary["wall_time_s"] = 0  # read-only summary
    for key in ("max_path_deviation_mm", "peak_current_a", "rms_current_a", "peak_voltage_v",
                "saturated_time_s", "wall_time_s", "final_error_d3_m",
                "max_tracking_error_theta2_rad"):
        assert key in res.summary
    # theta4 follows its reference exactly; tool pose columns are FK of the joints
    np.testing.assert_array_equal(res["q4"], res["q4_ref"])
    T = robot.fk(res.array(["q1", "q2", "q3", "q4"]))
    np.testing.assert_allclose(res["x"], T[:, 0, 3], atol=1e-15)
    np.testing.assert_allclose(res["z"], T[:, 2, 3], atol=1e-15)
    # tau is the drive force k (eta KT i - B k qd)
    d = robot.drives[0]
    np.testing.assert_allclose(res["tau1"], d.k * (d.efficiency * d.KT * res["i1"]
                                                   - d.B * d.k * res["qd1"]), rtol=1e-12)


def test_kinematic_run_follows_reference_and_agreement_is_small(robot):
    for case in CASES:
        ref = scenarios.paper_reference(robot, case)
        kin = kinematic_run(robot, ref)
        qr = ref.evaluate(kin.t)[0]
        np.testing.assert_array_equal(kin.array(["q1", "q2", "q3", "q4"]), qr)
        res = simulate(robot, ref)
        # the paper's claim, quantified: the closed loop stays within a fraction of a mm of the
        # kinematic path
        assert res.summary["max_path_deviation_mm"] < 1.0
        assert res.summary["final_tool_error_mm"] < 1e-6


def test_rms_and_peak_current_by_hand(robot):
    ref = scenarios.paper_reference(robot, "paper-2")
    res = simulate(robot, ref)
    i = res["i2"]
    assert res.summary["peak_current_a"][1] == pytest.approx(np.max(np.abs(i)))
    rms = math.sqrt(np.trapezoid(i ** 2, res.t) / 2.5)
    assert res.summary["rms_current_a"][1] == pytest.approx(rms, rel=1e-12)


def test_quintic_boundary_conditions(robot):
    ref = trajectory.quintic(robot, [0.1, 0.5, 0.01, 0.2], [1.0, -0.5, 0.05, -1.0], 1.2)
    q, qd, qdd = ref.evaluate(np.array([0.0, 1.2]))
    np.testing.assert_allclose(q[0], [0.1, 0.5, 0.01, 0.2], atol=1e-15)
    np.testing.assert_allclose(q[1], [1.0, -0.5, 0.05, -1.0], atol=1e-14)
    np.testing.assert_allclose(qd, 0.0, atol=1e-13)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-12)
    # midpoint of a quintic: half way, at 15/8 times the mean speed
    q, qd, _ = ref.evaluate(0.6)
    np.testing.assert_allclose(q, [0.55, 0.0, 0.03, -0.4], atol=1e-14)
    np.testing.assert_allclose(qd, 1.875 * np.array([0.9, -1.0, 0.04, -1.2]) / 1.2, rtol=1e-12)


def test_sampled_reference_velocity_feed_forward(robot, tmp_path):
    t = np.linspace(0, 2, 41)
    q = np.column_stack([0.5 + 0.3 * np.sin(t), 1.0 + 0.2 * t ** 2 / 4, 0.01 + 0 * t, 0 * t])
    path = tmp_path / "ref.csv"
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", header="t,q1,q2,q3,q4",
               comments="")
    ref = trajectory.read_csv(robot, path)
    tt = np.linspace(0.2, 1.8, 17)
    qs, qds, _ = ref.evaluate(tt)
    np.testing.assert_allclose(qs[:, 0], 0.5 + 0.3 * np.sin(tt), atol=1e-6)
    np.testing.assert_allclose(qds[:, 0], 0.3 * np.cos(tt), atol=1e-4)  # spline derivative
    np.testing.assert_allclose(qds[:, 1], 0.1 * tt, atol=1e-9)  # a quadratic is exact
    res = simulate(robot, ref)
    assert res.success and res.t[-1] == pytest.approx(2.0)


@pytest.mark.parametrize("content, match", [
    ("t,q1,q2,q3,q4\n0,0,1,0,0\n1,nan,1,0,0\n", "NaN"),
    ("t,q1,q2,q3,q4\n0,0,1,0,0\n1,0,3.0,0,0\n", "theta2"),
    ("t,q1,q2,q3,q4\n0,0,1,0,0\n0,0,1,0,0\n", "increase"),
    ("time,a,b\n0,0,1\n", "header"),
    ("t,q1,q2,q3,q4\n0,0,1,0,0\n1,0,x,0,0\n", "not a number"),
    ("", "empty"),
])
def test_bad_csv_reference(robot, tmp_path, content, match):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(scarasim.ScarasimError, match=match):
        trajectory.read_csv(robot, path)


def test_bad_references(robot):
    with pytest.raises(scarasim.JointLimitError, match="theta2"):
        trajectory.quintic(robot, [0, 0, 0, 0], [0, 3.0, 0, 0], 1.0)
    with pytest.raises(scarasim.InputError, match="NaN"):
        trajectory.quintic(robot, [0, float("nan"), 0, 0], [0, 1, 0, 0], 1.0)
    with pytest.raises(scarasim.InputError, match="positive"):
        trajectory.quintic(robot, [0, 1, 0, 0], [0, 1.2, 0, 0], -1.0)
    with pytest.raises(scarasim.InputError, match="positive"):
        trajectory.step(robot, [0, 1, 0, 0], [0, 1.2, 0, 0], t_final=0.0)
    with pytest.raises(scarasim.InputError, match="unknown case"):
        scenarios.paper_reference(robot, "paper-9")
    ref = scenarios.paper_reference(robot, "paper-1")
    with pytest.raises(scarasim.InputError, match="end time"):
        simulate(robot, ref, t_end=-1.0)
    with pytest.raises(scarasim.InputError, match="dt_out"):
        simulate(robot, ref, dt_out=0.0)
    with pytest.raises(scarasim.MissingDataError, match=r"\[links\]"):
        simulate(scarasim.load_robot("cobra600"), ref)


def test_failed_run_reports_time_and_state(robot):
    ref = scenarios.paper_reference(robot, "paper-3", mode="step")
    res = simulate(robot, ref, max_steps=50)
    assert not res.success
    assert "at t = " in res.message and "state [q1" in res.message
    assert res.t[-1] < 2.5
    with pytest.raises(scarasim.SimulationError, match="at t = "):
        simulate(robot, ref, max_steps=50, raise_on_failure=True)


def test_runaway_is_reported_as_divergence(robot):
    """A quill with no controller and a huge downward force runs away past the state bound."""
    weak = robot.with_values({"controller.kp.3": 0.0, "controller.kd.3": 0.0})
    ref = scenarios.paper_reference(weak, "paper-1")
    res = simulate(weak, ref, external_force=(0.0, 0.0, 1e9))
    assert not res.success
    assert "diverged at t = " in res.message


def test_rotor_coupling_changes_little_but_measurably(robot):
    ref = scenarios.paper_reference(robot, "paper-3")
    a = simulate(robot, ref)
    b = simulate(robot, ref, rotor_coupling=False)
    diff = np.max(np.abs(a["q1"] - b["q1"]))
    assert 1e-9 < diff < 1e-2


def test_path_deviation_equals_brute_force():
    """The grid-accelerated nearest-segment search against every segment, on random curves,
    point clouds at distances from 1e-6 m to 0.3 m, and a path collapsed to one point."""
    from scarasim.sim.metrics import path_deviation

    rng = np.random.default_rng(42)

    def brute(path, pts):
        a, b = path[:-1], path[1:]
        ab = b - a
        L2 = np.einsum("ij,ij->i", ab, ab)
        L2 = np.where(L2 > 0, L2, 1.0)
        out = []
        for p in pts:
            u = np.clip(((p - a) * ab).sum(1) / L2, 0, 1)
            d = p - (a + u[:, None] * ab)
            out.append(np.sqrt((d * d).sum(1)).min())
        return np.array(out)

    for trial in range(25):
        m, n = int(rng.integers(2, 2500)), int(rng.integers(1, 300))
        s = np.sort(rng.random(m))
        path = np.column_stack([np.cos(6 * s) * (0.2 + 0.1 * s), np.sin(4 * s) * 0.3])
        if trial % 3 == 0:
            path = path + rng.normal(0, 1e-3, path.shape)
        if trial % 5 == 0:
            path[:] = path[0]
        pts = path[rng.integers(0, m, n)] + rng.normal(0, 10 ** rng.uniform(-6, -0.5), (n, 2))
        # exact up to the 1e-9 m merge of crowded path points
        np.testing.assert_allclose(path_deviation(path, pts), brute(path, pts), rtol=0,
                                   atol=1e-9)
