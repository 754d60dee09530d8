"""A 4-axis kinematic run (sim/kinematic4.py): theta4, the spline's motor angles and the
drives' demand against hand values for scara-600 (n3 = 1.5, lead 0.02 m, n4 = 10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scarasim import load_robot
from scarasim.motion.reference import hold
from scarasim.motion.trajectory import point_to_point
from scarasim.sim.kinematic4 import motor_angles
from scarasim.sim.simulation import kinematic_run

Q0 = [0.3, 0.8, 0.05, 0.2]
G33 = 1.5 * 2 * math.pi / 0.02  # screw nut turns per metre of stroke, times n3


@pytest.fixture(scope="module")
def s600():
    return load_robot("scara600")


def test_turning_theta4_turns_the_screw_motor_with_the_spline_motor(s600):
    """theta4 by 1 rad at constant d3: the spline motor turns n4 = 10 rad, the screw motor
    n3 = 1.5 rad (the nut follows the shaft), motors 1 and 2 not at all; the motor speeds are
    G q' at every sample."""
    q1 = np.array(Q0) + [0.0, 0.0, 0.0, 1.0]
    run = kinematic_run(s600, point_to_point(s600, Q0, q1))
    assert run.summary["motor_turns_rad"] == pytest.approx([0.0, 0.0, 1.5, 10.0], abs=1e-12)
    assert run["q4"][-1] == pytest.approx(Q0[3] + 1.0, abs=1e-12)
    assert np.all(run["q3"] == Q0[2])
    np.testing.assert_allclose(run["w3"], 1.5 * run["qd4"], rtol=1e-14)
    np.testing.assert_allclose(run["w4"], 10.0 * run["qd4"], rtol=1e-14)
    q = np.column_stack([run[f"q{j}"] for j in range(1, 5)])
    np.testing.assert_allclose(motor_angles(s600, q)[:, 2], G33 * run["q3"] + 1.5 * run["q4"],
                               rtol=1e-14)


def test_a_stroke_turns_the_screw_motor_alone(s600):
    q1 = np.array(Q0) + [0.0, 0.0, 0.01, 0.0]
    run = kinematic_run(s600, point_to_point(s600, Q0, q1))
    assert run.summary["motor_turns_rad"] == pytest.approx([0.0, 0.0, G33 * 0.01, 0.0],
                                                           rel=1e-12, abs=1e-12)
    assert G33 * 0.01 == pytest.approx(1.5 * math.pi, rel=1e-15)


def test_holding_still_the_screw_carries_the_weight_and_motor_4_its_reaction(s600):
    """At rest: Q3 = -(m3 + mp) g = -2.8 * 9.81 N; tau_m3 = Q3 / G33; the screw torque acts on
    the shaft too (G34 = 1.5), which motor 4 holds: tau_m4 = -1.5 tau_m3 / 10.  Currents
    tau_m / (eta KT), voltages R i."""
    run = kinematic_run(s600, hold(s600, Q0, 0.05))
    tau_m3 = -2.8 * 9.81 / G33
    tau_m4 = -1.5 * tau_m3 / 10.0
    assert run["tau3"] == pytest.approx(np.full(len(run.t), -2.8 * 9.81), rel=1e-12)
    assert run["i3"] == pytest.approx(np.full(len(run.t), tau_m3 / (0.85 * 0.06)), rel=1e-12)
    assert run["i4"] == pytest.approx(np.full(len(run.t), tau_m4 / (0.8 * 0.06)), rel=1e-12)
    assert run["v4"] == pytest.approx(2.0 * run["i4"], rel=1e-9)
    assert np.all(run["i1"] == 0.0) and np.all(run["i2"] == 0.0)
    assert run._units()["i4"] == "A" and run._units()["w4"] == "rad/s"  # writable outputs


def test_accelerating_theta4_by_hand(s600):
    """theta4 alone accelerating at a (trapezoid): its row of M is J3 + Jp + mp rho^2 plus the
    rotors Jr4 n4^2 + Jr3 n3^2 (no velocity terms: theta4' alone moves no arm);
    Q4 = M44 a.  The screw rotor accelerates with the shaft: Q3 = -(m3 + mp) g + Jr3 G33 n3 a.
    Motor 4 supplies Q4 and the screw's reaction; each motor adds B w and its regularized
    Coulomb friction (0.005 N m, tanh(w / 0.5))."""
    q1 = np.array(Q0) + [0.0, 0.0, 0.0, 2.0]
    ref = point_to_point(s600, Q0, q1)
    run = kinematic_run(s600, ref, dt_out=1e-3)
    k = 5  # 5 ms in: still accelerating
    _, qd, qdd = ref.evaluate(run.t[k])
    a, w4 = qdd[3], qd[3]
    assert a > 0 and w4 > 0
    M44 = 2e-4 + 0.005 + 2.0 * 0.02 ** 2 + 8e-6 * 10 ** 2 + 8e-6 * 1.5 ** 2
    assert run["tau4"][k] == pytest.approx(M44 * a, rel=1e-12)
    Q3 = -2.8 * 9.81 + 8e-6 * G33 * 1.5 * a
    assert run["tau3"][k] == pytest.approx(Q3, rel=1e-12)
    tau_m3 = Q3 / G33
    tau_m4 = (M44 * a - 1.5 * tau_m3) / 10.0
    fric = lambda w: 0.005 * math.tanh(w / 0.5)  # noqa: E731
    i3 = (tau_m3 + 5e-6 * 1.5 * w4 + fric(1.5 * w4)) / (0.85 * 0.06)
    i4 = (tau_m4 + 5e-6 * 10 * w4 + fric(10 * w4)) / (0.8 * 0.06)
    assert run["i3"][k] == pytest.approx(i3, rel=1e-12)
    assert run["i4"][k] == pytest.approx(i4, rel=1e-12)


def test_the_paper_robots_kinematic_run_is_unchanged(paper):
    """No plant: the paper's inverse drive model (model/drives.drive_demand), three drives."""
    from scarasim.model.drives import drive_demand

    ref = point_to_point(paper, [0.0, 0.0, 0.0, 0.0], [0.5, 0.5, 0.05, 0.5])
    run = kinematic_run(paper, ref)
    q, qd, qdd = ref.evaluate(run.t)
    dem = drive_demand(paper, run.t, q, qd, qdd)
    assert np.array_equal(run["i2"], dem.current[:, 1])
    assert "i4" not in run.columns and "motor_turns_rad" not in run.summary
