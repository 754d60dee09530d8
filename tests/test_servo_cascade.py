"""The cascade (P position -> PI velocity -> PI current per drive) and computed torque.

* the default tuning rule's gains against the formulas written out by hand for the paper robot;
* a PI loop's steady state under a constant load: zero position error, the velocity integral
  equal to the load's current over the integral gain, the current integral R i / Kci;
* the current command clamp (|i| stays at the limit) and the voltage clamp;
* the model's forces of the compiled feed-forward against dynamics.inverse_dynamics (property);
* computed torque with the exact model tracks better than with a perturbed one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from scarasim.model.controller_file import cascade_gains
from scarasim.model.drives import drive_constants
from scarasim.model.dynamics import inverse_dynamics
from scarasim.model.robot import robot_from_dict
from scarasim.motion import scenarios, trajectory
from scarasim.sim import checks, kernel, servo, servo_run
from scarasim.sim.simulation import DEFAULT_ATOL, simulate


def _with(robot, controller):
    data = robot.to_dict()
    data["controller"] = controller
    return robot_from_dict(data, source="test")


@pytest.fixture(scope="module")
def cascade(paper):
    return _with(paper, {"type": "cascade"})


def test_default_tuning_rule_matches_the_hand_formulas(paper, cascade):
    g = cascade_gains(cascade)
    wc = 2 * math.pi * 8000 / 20  # 2513.3 rad/s: f_current / 20
    wv = min(wc / 4, 2 * math.pi * 8000 / 25)  # 628.3 rad/s
    d1 = paper.drives[0]
    assert g.current[0] == pytest.approx(d1.L * wc)  # 1.3e-3 H * 2513.3 = 3.267 V/A
    assert g.current[0] == pytest.approx(3.2673, abs=1e-4)
    assert g.current_integral[0] == pytest.approx(d1.R * wc)  # zero at R/L
    # velocity: J = M11 at the stretched arm (m11_0 + 2h), over k eta KT
    M = paper.mass_matrix([0.0, 0.0, 0.0, 0.0])
    assert g.velocity[0] == pytest.approx(M[0, 0] * wv / (d1.gear_ratio * d1.efficiency * d1.KT))
    assert g.velocity[2] == pytest.approx(M[2, 2] * wv / drive_constants(paper.drives[2])
                                          .force_per_amp)
    assert g.velocity_integral[1] == pytest.approx(g.velocity[1] * wv / 4)
    assert g.position == pytest.approx((wv / 4,) * 3)
    assert g.current_limit == pytest.approx(tuple(d.Vs / d.R for d in paper.drives))


def test_file_gains_replace_the_rule_one_key_at_a_time(paper):
    robot = _with(paper, {"type": "cascade", "position_gain": [50.0, 60.0, 70.0],
                          "current_limit": [1.0, 2.0, 3.0]})
    g = cascade_gains(robot)
    assert g.position == (50.0, 60.0, 70.0) and g.current_limit == (1.0, 2.0, 3.0)
    assert g.velocity == cascade_gains(_with(paper, {"type": "cascade"})).velocity


def _run(robot, reference, t_end, **kw):
    run = checks.settings(reference, t_end=t_end, dt_out=1e-3, rtol=1e-8, atol=None,
                          default_atol=DEFAULT_ATOL, h_max=None, max_steps=10**8)
    P = kernel.pack(robot, **kw)
    return run, P, servo_run.run(robot, reference, run, P)


@pytest.mark.parametrize("keys", [{}, {"sample_rate": 2000.0, "current_sample_rate": 8000.0},
                                  {"delay": True}])
def test_pi_steady_state_under_a_constant_load(paper, keys):
    cascade = _with(paper, {"type": "cascade", **keys})
    load = (2.0, -1.0, 5.0)  # N m, N m, N on the joints
    pose = [0.3, 1.0, 0.05, 0.0]
    hold = trajectory.hold(cascade, pose, 2.0)
    run, P, (Y, V, status, *_, mem) = _run(cascade, hold, 2.0, external_force=load)
    assert status == kernel.OK
    g = cascade_gains(cascade)
    gravity = (0.0, 0.0, P[kernel.P_G3])
    for j in range(3):
        kf = drive_constants(cascade.drives[j]).force_per_amp
        i_load = -(load[j] + gravity[j]) / kf  # statics: k eta KT i + f + (0, 0, m3 g) = 0
        assert Y[-1, j] == pytest.approx(pose[j], abs=1e-9)  # no steady error: the integral
        rel = 1e-6
        assert Y[-1, 6 + j] == pytest.approx(i_load, rel=rel)
        zv = mem[j * servo.M_STRIDE + servo.M_ZV]
        assert zv * g.velocity_integral[j] == pytest.approx(i_load, rel=rel)  # = load / gain
        zi = mem[j * servo.M_STRIDE + servo.M_ZI]  # the current integral holds R i (at rest)
        assert zi * g.current_integral[j] == pytest.approx(cascade.drives[j].R * i_load,
                                                           rel=rel)


def test_current_command_is_clamped_at_the_limit(paper):
    limit = 0.2
    robot = _with(paper, {"type": "cascade", "current_limit": [limit] * 3})
    step = scenarios.paper_reference(paper, "paper-3", mode="step", t_end=0.3)
    res = simulate(robot, step, dt_out=1e-4)
    i1 = np.abs(res["i1"])
    assert np.max(i1) <= limit * 1.02  # the current loop follows the clamped command
    assert np.max(i1) >= limit * 0.98  # ... which the step does reach
    for j in range(3):
        assert np.max(np.abs(res[f"v{j + 1}"])) <= paper.drives[j].Vs


def test_cascade_tracks_paper_3_closer_than_the_paper_pd(paper, cascade):
    ref = scenarios.paper_reference(paper, "paper-3")
    pd, cas = simulate(paper, ref), simulate(cascade, ref)
    assert cas.success
    assert cas.summary["max_tracking_error_theta1_rad"] < \
        pd.summary["max_tracking_error_theta1_rad"] / 100
    assert cas.summary["final_tool_error_mm"] < 1e-6
    assert cas.summary["controller"] == "cascade" and cas.summary["sample_rate_hz"] == 8000.0


_angle = st.floats(-3.0, 3.0)
_rate = st.floats(-5.0, 5.0)


@given(q=st.tuples(_angle, _angle, st.floats(0.0, 0.1)), qd=st.tuples(_rate, _rate, _rate),
       qdd=st.tuples(_rate, _rate, _rate))
def test_model_forces_equal_the_numpy_inverse_dynamics(paper, q, qd, qdd):
    tau = np.empty(3)
    servo.model_forces(kernel.pack(paper), np.array(q), np.array(qd), np.array(qdd), tau)
    assert tau == pytest.approx(inverse_dynamics(paper, q, qd, qdd), rel=1e-12, abs=1e-12)


def test_model_error_scales_the_model_the_feedforward_uses(paper):
    from scarasim.model.controller_file import ModelError

    model = servo_run.model_robot(paper, ModelError(scale=1.5))
    tau = np.array(inverse_dynamics(model, [0, 0.5, 0], [0, 0, 0], [1.0, 1.0, 1.0]))
    base = np.array(inverse_dynamics(paper, [0, 0.5, 0], [0, 0, 0], [1.0, 1.0, 1.0]))
    # every inertial parameter (links and rotors) times 1.5: the inertial forces 1.5 x;
    # gravity m3 g scales with the quill's mass
    assert tau == pytest.approx(1.5 * base, rel=1e-12)


def test_computed_torque_exact_model_beats_a_wrong_one(paper):
    ref = scenarios.paper_reference(paper, "paper-3")
    pd = {"kp": list(paper.controller.kp), "kd": list(paper.controller.kd)}
    exact = simulate(_with(paper, {"type": "computed-torque", **pd}), ref)
    wrong = simulate(_with(paper, {"type": "computed-torque", **pd,
                                   "model_error": {"scale": 1.3}}), ref)
    plain = simulate(_with(paper, {**pd, "sample_rate": 8000.0}), ref)
    e = [r.summary["max_tracking_error_theta1_rad"] for r in (exact, wrong, plain)]
    assert e[0] < e[1] < e[2]
    assert e[0] < e[2] / 100  # the feed-forward does the work, the PD corrects what is left
