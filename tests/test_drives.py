"""scarasim.drives against hand-computed values (docs/model.md "Drives", eq. 45-51).

Paper drives (docs/model.md "The paper robot"): Vs = 24 V, R = 3.5 ohm, L = 1.3 mH,
Ke = KT = 0.047, Jm = 3.3e-6 kg m^2, B = 1e-6 N m s/rad, gr1 = 90, gr2 = 220,
D = 0.030 m (k3 = 2/D = 66.67 rad/m), eta = 0.9, 0.9, 1.0, Jg = 1e-6, 1e-6, 0.
Quill m3 = 0.4 kg, g = 9.81 m/s^2.  Every expected value below is written as its arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import scarasim
from scarasim.model import drives
from scarasim import load_robot

K3 = 2 / 0.030  # rad/m, eq. 51


@pytest.fixture(scope="module")
def paper():
    return load_robot("paper")


# ------------------------------------------------------------------------------- motor, gears


def test_motor_equations(paper):
    d1 = paper.drives[0]
    # di/dt = (V - R i - Ke w) / L at V = 12 V, i = 1 A, w = 100 rad/s
    assert drives.current_rate(d1, 12.0, 1.0, 100.0) == pytest.approx(
        (12 - 3.5 * 1 - 0.047 * 100) / 1.3e-3, rel=1e-14)  # 2923.08 A/s
    assert drives.motor_torque(d1, 2.0) == pytest.approx(0.094, rel=1e-14)  # 0.047 * 2
    assert drives.back_emf(d1, 100.0) == pytest.approx(4.7, rel=1e-14)  # 0.047 * 100
    # vectorized
    np.testing.assert_allclose(drives.motor_torque(d1, np.array([1.0, -3.0])), [0.047, -0.141])


def test_motor_speed_and_worm_wheel(paper):
    d1, d2, d3 = paper.drives
    assert drives.motor_speed(d1, 0.5) == pytest.approx(45.0, rel=1e-14)  # 90 * 0.5
    assert drives.motor_speed(d2, -0.1) == pytest.approx(-22.0, rel=1e-14)  # 220 * -0.1
    # eq. 51: w_m = 2 d3' / D; d3' = 0.1 m/s, D = 0.03 m -> 6.667 rad/s
    assert drives.worm_wheel_motor_speed(0.03, 0.1) == pytest.approx(0.2 / 0.03, rel=1e-14)
    assert drives.motor_speed(d3, 0.1) == pytest.approx(0.2 / 0.03, rel=1e-14)
    # the wheel's rim speed (D/2) w_m equals the quill speed
    assert 0.03 / 2 * drives.worm_wheel_motor_speed(0.03, 0.1) == pytest.approx(0.1, rel=1e-14)
    np.testing.assert_allclose(drives.worm_wheel_motor_speed(0.05, np.array([0.0, 1.0])),
                               [0.0, 40.0])


def test_worm_wheel_force_balances_power():
    """F v = eta T w with w = 2 v / D: F = eta T 2 / D; T = 0.1 N m, D = 0.03, eta = 0.9
    -> 0.9 * 0.1 * 2 / 0.03 = 6 N."""
    F = drives.worm_wheel_force(0.03, 0.1, 0.9)
    assert F == pytest.approx(6.0, rel=1e-14)
    v = 0.07
    assert F * v == pytest.approx(0.9 * 0.1 * drives.worm_wheel_motor_speed(0.03, v), rel=1e-14)
    assert drives.worm_wheel_force(0.03, 0.1) == pytest.approx(0.2 / 0.03, rel=1e-14)


def test_joint_force(paper):
    d1, _, d3 = paper.drives
    # Q = k (eta KT i - B k q'): i = 2 A, q' = 0.5 rad/s
    #   = 90 * (0.9 * 0.047 * 2 - 1e-6 * 90 * 0.5) = 90 * (0.0846 - 0.000045) = 7.60995 N m
    assert drives.joint_force(d1, 2.0, 0.5) == pytest.approx(7.60995, rel=1e-12)
    # quill, i = 1 A, d3' = 0.1 m/s: (2/0.03) * (1.0 * 0.047 - 1e-6 * (2/0.03) * 0.1) N
    assert drives.joint_force(d3, 1.0, 0.1) == pytest.approx(
        K3 * (0.047 - 1e-6 * K3 * 0.1), rel=1e-12)  # 3.132889 N


def test_reflected_inertia(paper):
    """eq. 50: J = Jm + J_L / gr^2."""
    d1, d2, d3 = paper.drives
    # 3.3e-6 + 0.3 / 8100 = 4.0337e-5
    assert drives.reflected_inertia(d1, 0.3) == pytest.approx(3.3e-6 + 0.3 / 8100, rel=1e-14)
    # 3.3e-6 + 0.5 / 48400 = 1.36306e-5
    assert drives.reflected_inertia(d2, 0.5) == pytest.approx(1.3630578512e-5, rel=1e-9)
    # worm wheel: a 0.4 kg quill seen at the motor is m (D/2)^2 = 0.4 * 0.015^2 = 9e-5
    assert drives.reflected_inertia(d3, 0.4) == pytest.approx(3.3e-6 + 0.4 * 0.015 ** 2,
                                                                rel=1e-12)
    assert drives.reflected_inertia(d1, 0.0) == 3.3e-6


# ------------------------------------------------------------------------------- limits


def test_drive_limits_paper(paper):
    lim = drives.drive_limits(paper)
    assert [d.joint for d in lim] == [1, 2, 3]
    # stall: k eta KT Vs / R
    assert lim[0].stall_force == pytest.approx(90 * 0.9 * 0.047 * 24 / 3.5, rel=1e-12)  # 26.105
    assert lim[0].stall_force == pytest.approx(26.105, abs=5e-4)
    assert lim[1].stall_force == pytest.approx(220 * 0.9 * 0.047 * 24 / 3.5, rel=1e-12)  # 63.813
    assert lim[2].stall_force == pytest.approx(K3 * 1.0 * 0.047 * 24 / 3.5, rel=1e-12)  # 21.486 N
    for d in lim:
        assert d.stall_current == pytest.approx(24 / 3.5, rel=1e-14)  # 6.857 A
    # no-load motor speed, zero force on the joint: eta KT i = B w and Vs = R i + Ke w give
    # w = Vs eta KT / (eta KT Ke + R B)
    # joints 1, 2 (eta 0.9): 24 * 0.9 * 0.047 / (0.9 * 0.047^2 + 3.5e-6) = 509.74 rad/s
    w9 = 24 * 0.9 * 0.047 / (0.9 * 0.047 * 0.047 + 3.5 * 1e-6)
    assert w9 == pytest.approx(509.742, rel=1e-5)
    # joint 3 (eta 1): 24 * 0.047 / (0.047^2 + 3.5e-6) = 509.83 rad/s
    w1 = 24 * 0.047 / (0.047 * 0.047 + 3.5 * 1e-6)
    assert w1 == pytest.approx(509.8305, rel=1e-6)
    assert lim[0].no_load_speed == pytest.approx(w9 / 90, rel=1e-12)  # 5.664 rad/s
    assert lim[1].no_load_speed == pytest.approx(w9 / 220, rel=1e-12)  # 2.317 rad/s
    assert lim[2].no_load_speed == pytest.approx(w1 * 0.03 / 2, rel=1e-12)  # 7.647 m/s
    assert [d.unit_speed for d in lim] == ["rad/s", "rad/s", "m/s"]
    assert [d.unit_force for d in lim] == ["N m", "N m", "N"]


def test_stall_force_is_what_drive_demand_allows(paper):
    """Consistency: holding joint 1 still against its stall torque needs exactly Vs."""
    stall = drives.drive_limits(paper)[0].stall_force
    t = np.linspace(0.0, 1.0, 11)
    q = np.tile([0.3, 1.0, 0.02, 0.0], (11, 1))
    z = np.zeros((11, 4))
    dem = drives.drive_demand(paper, t, q, z, z, external_force=[-stall, 0.0, 0.0])
    np.testing.assert_allclose(dem.voltage[:, 0], 24.0, rtol=1e-12)


@pytest.mark.parametrize("joint", [
    1, 2, 3,
])
def test_no_load_speed_consistent_with_drive_model(paper, joint):
    """At the no-load speed, with no load on the joint (tau_j = 0), the drive needs exactly Vs.

    Joint j alone at constant speed, no gravity: tau_1 = 0 when theta2' = 0; tau_2 = h theta1'^2
    = 0 when theta1' = 0; tau_3 = 0 with g = 0.  Then V = R i + Ke k q' with
    eta KT i = B k q' (Q = 0).
    """
    robot = paper.with_values({"gravity": 0.0})
    speed = drives.drive_limits(robot)[joint - 1].no_load_speed
    t = np.linspace(0.0, 0.01, 11)
    q = np.tile([0.3, 1.0, 0.0, 0.0], (11, 1))
    qd = np.zeros((11, 4))
    q[:, joint - 1] += speed * t
    qd[:, joint - 1] = speed
    dem = drives.drive_demand(robot, t, q, qd, np.zeros((11, 4)))
    np.testing.assert_allclose(dem.tau[:, joint - 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(dem.voltage[:, joint - 1], 24.0, rtol=1e-9)


def test_quill_holding(paper):
    i, V = drives.quill_holding(paper)
    # i3 = -m3 g / (k3 eta3 KT) = -0.4 * 9.81 / ((2/0.03) * 1.0 * 0.047) = -1.25234 A
    assert i == pytest.approx(-0.4 * 9.81 / (K3 * 1.0 * 0.047), rel=1e-12)
    assert i == pytest.approx(-1.25234, abs=1e-5)
    assert V == pytest.approx(3.5 * i, rel=1e-12)  # -4.38319 V


# ------------------------------------------------------------------------------- drive_demand


def test_demand_hold_quill(paper):
    """(a) Quill still against gravity at q = (0.3, 1.0, 0.02, 0)."""
    n = 21
    t = np.linspace(0.0, 1.0, n)
    q = np.tile([0.3, 1.0, 0.02, 0.0], (n, 1))
    z = np.zeros((n, 4))
    dem = drives.drive_demand(paper, t, q, z, z)
    i3 = -0.4 * 9.81 / (K3 * 1.0 * 0.047)
    for arr in (dem.tau, dem.current, dem.motor_speed, dem.voltage):
        assert arr.shape == (n, 3)
    np.testing.assert_allclose(dem.tau, np.tile([0.0, 0.0, -0.4 * 9.81], (n, 1)), atol=1e-14)
    np.testing.assert_allclose(dem.current, np.tile([0.0, 0.0, i3], (n, 1)), rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_allclose(dem.voltage, np.tile([0.0, 0.0, 3.5 * i3], (n, 1)), rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_array_equal(dem.motor_speed, 0.0)
    np.testing.assert_array_equal(dem.supply_voltage, [24.0, 24.0, 24.0])
    np.testing.assert_array_equal(dem.t, t)
    assert dem.feasible and dem.exceeds == ()


def test_demand_external_support_of_the_quill(paper):
    """A support pushing the quill up (generalized force -m3 g along d3, which grows downward)
    carries its weight: the drives need nothing."""
    n = 5
    t = np.linspace(0.0, 1.0, n)
    q = np.tile([0.3, 1.0, 0.02, 0.0], (n, 1))
    z = np.zeros((n, 4))
    dem = drives.drive_demand(paper, t, q, z, z, external_force=[0.0, 0.0, -0.4 * 9.81])
    np.testing.assert_allclose(dem.current, 0.0, atol=1e-14)
    dem2 = drives.drive_demand(paper, t, q, z, z,
                               external_force=np.tile([0.0, 0.0, -0.4 * 9.81], (n, 1)))
    np.testing.assert_allclose(dem2.current, 0.0, atol=1e-14)


def test_demand_constant_speed_turn(paper):
    """(b) Joint 1 at w = 1 rad/s, theta2 = 1.0 and d3 = 0.02 held.

    tau1 = 0 (no Coriolis on joint 1 when theta2' = 0, no acceleration).
    tau2 = h w^2: the fore-arm masses move on circles about joint 1 and need a centripetal
    force m w^2 |p| towards joint 1; its moment about the elbow is m w^2 L1 rho sin(theta2) for
    a mass at rho from the elbow, so
    h = L1 sin(theta2) (m2 r2 + (m3 + mm3) L2) = 0.25 sin(1) (1.2 * 0.075 + 0.75 * 0.15).
    tau3 = -m3 g (quill held).
    i1 = (tau1 / k1 + B k1 w) / (eta1 KT) = 1e-6 * 90 * 1 / (0.9 * 0.047) = 2.1277e-3 A,
    V1 = R i1 + Ke k1 w = 3.5 * 2.1277e-3 + 0.047 * 90 = 4.23745 V (constant: L di/dt = 0).
    i2 = h / (220 * 0.9 * 0.047), V2 = 3.5 i2.
    """
    n = 201
    w = 1.0
    t = np.linspace(0.0, 2.0, n)
    q = np.column_stack([0.1 + w * t, np.full(n, 1.0), np.full(n, 0.02), np.zeros(n)])
    qd = np.column_stack([np.full(n, w), np.zeros(n), np.zeros(n), np.zeros(n)])
    qdd = np.zeros((n, 4))
    dem = drives.drive_demand(paper, t, q, qd, qdd)
    h = 0.25 * math.sin(1.0) * (1.2 * 0.075 + 0.75 * 0.15)  # 0.042599 N m s^2
    assert h == pytest.approx(0.0425998, rel=1e-5)
    np.testing.assert_allclose(dem.tau[:, 0], 0.0, atol=1e-14)
    np.testing.assert_allclose(dem.tau[:, 1], h * w ** 2, rtol=1e-12)
    np.testing.assert_allclose(dem.tau[:, 2], -0.4 * 9.81, rtol=1e-12)
    i1 = 1e-6 * 90 * w / (0.9 * 0.047)
    i2 = h * w ** 2 / (220 * 0.9 * 0.047)
    i3 = -0.4 * 9.81 / (K3 * 1.0 * 0.047)
    np.testing.assert_allclose(dem.current, np.tile([i1, i2, i3], (n, 1)), rtol=1e-10)
    V1 = 3.5 * i1 + 0.047 * 90 * w
    assert V1 == pytest.approx(4.23745, abs=1e-5)
    np.testing.assert_allclose(dem.voltage[:, 0], V1, rtol=1e-10)
    np.testing.assert_allclose(dem.voltage[:, 1], 3.5 * i2, rtol=1e-9)
    np.testing.assert_allclose(dem.voltage[:, 2], 3.5 * i3, rtol=1e-10)
    np.testing.assert_allclose(dem.motor_speed, np.tile([90 * w, 0.0, 0.0], (n, 1)))
    assert dem.feasible
    # q with 3 columns gives the same answer
    dem3 = drives.drive_demand(paper, t, q[:, :3], qd[:, :3], qdd[:, :3])
    np.testing.assert_array_equal(dem3.voltage, dem.voltage)


@pytest.mark.parametrize("w", [10.0, -10.0])
def test_demand_too_fast(paper, w):
    """(c) 10 rad/s on joint 1 needs a back-EMF of 0.047 * 90 * 10 = 42.3 V > 24 V throughout."""
    n = 101
    t = np.linspace(0.0, 2.0, n)
    q = np.column_stack([w * t, np.full(n, 1.0), np.full(n, 0.02)])
    qd = np.column_stack([np.full(n, w), np.zeros(n), np.zeros(n)])
    dem = drives.drive_demand(paper, t, q, qd, np.zeros((n, 3)))
    assert not dem.feasible
    assert dem.exceeds == ((1, 0.0, 2.0),)
    assert np.all(np.abs(dem.voltage[:, 0]) > 42.3)


def test_demand_ramp_exceeds_from_the_crossing_time(paper):
    """Joint 1 accelerates at a = 5 rad/s^2 from rest with theta2 = pi/2 held; the voltage
    V1(t) = R i1 + L di1/dt + Ke k1 a t is linear in t, with
    i1 = (M11 a / k1 + B k1 a t) / (eta KT) (theta2' = 0: tau1 = M11 a).

    M11 is the moment of inertia about joint 1 with the elbow at a right angle
    (distances^2 from axis 1: r1^2, L1^2, L1^2 + r2^2, L1^2 + L2^2), rotors 2 and 3 turning
    with the arm, rotor 1 at k1 times the arm speed:
      J1 + m1 r1^2 + mm2 L1^2 + J2 + m2 (L1^2 + r2^2) + (m3 + mm3)(L1^2 + L2^2) + J3
      + Jr1 k1^2 + Jr2 + Jr3
    """
    M11 = (0.0104166666667 + 2.0 * 0.125 ** 2 + 0.35 * 0.25 ** 2 + 0.00225
           + 1.2 * (0.25 ** 2 + 0.075 ** 2) + 0.75 * (0.25 ** 2 + 0.15 ** 2) + 2e-5
           + 4.3e-6 * 90 ** 2 + 4.3e-6 + 3.3e-6)
    assert M11 == pytest.approx(0.2461493, rel=1e-6)
    a, k1, eta, KT, B, R, L, Ke = 5.0, 90.0, 0.9, 0.047, 1e-6, 3.5, 1.3e-3, 0.047
    alpha = R * (M11 * a / k1) / (eta * KT) + L * B * k1 * a / (eta * KT)
    beta = R * B * k1 * a / (eta * KT) + Ke * k1 * a
    t_cross = (24.0 - alpha) / beta  # about 1.08 s

    n = 2001
    t = np.linspace(0.0, 2.0, n)
    q = np.column_stack([0.5 * a * t ** 2, np.full(n, np.pi / 2), np.zeros(n)])
    qd = np.column_stack([a * t, np.zeros(n), np.zeros(n)])
    qdd = np.column_stack([np.full(n, a), np.zeros(n), np.zeros(n)])
    dem = drives.drive_demand(paper, t, q, qd, qdd)
    np.testing.assert_allclose(dem.voltage[:, 0], alpha + beta * t, rtol=1e-9, atol=1e-9)
    assert not dem.feasible
    assert len(dem.exceeds) == 1
    joint, t0, t1 = dem.exceeds[0]
    assert joint == 1 and t1 == 2.0
    dt = t[1] - t[0]
    assert t0 - dt <= t_cross < t0


def test_demand_several_intervals(paper):
    """theta1' = 10 cos(pi t): |V1| > 24 V near t = 0, 1 and 2 only (|w| > ~5.7 rad/s)."""
    n = 401
    t = np.linspace(0.0, 2.0, n)
    q = np.column_stack([10 / np.pi * np.sin(np.pi * t), np.full(n, 1.0), np.full(n, 0.02)])
    qd = np.column_stack([10 * np.cos(np.pi * t), np.zeros(n), np.zeros(n)])
    qdd = np.column_stack([-10 * np.pi * np.sin(np.pi * t), np.zeros(n), np.zeros(n)])
    dem = drives.drive_demand(paper, t, q, qd, qdd)
    ex = dem.exceeds
    assert [e[0] for e in ex] == [1, 1, 1]
    assert ex[0][1] == 0.0 and 0.1 < ex[0][2] < 0.4
    assert 0.6 < ex[1][1] < 1.0 < ex[1][2] < 1.4
    assert 1.6 < ex[2][1] < 2.0 and ex[2][2] == 2.0
    for _, a, b in ex:  # every sample inside an interval exceeds, none outside
        inside = (t >= a) & (t <= b)
        assert np.all(np.abs(dem.voltage[inside, 0]) > 24.0)
    outside = np.ones(n, bool)
    for _, a, b in ex:
        outside &= ~((t >= a) & (t <= b))
    assert np.all(np.abs(dem.voltage[outside, 0]) <= 24.0)


def _ok(n=5):
    t = np.linspace(0.0, 1.0, n)
    q = np.tile([0.3, 1.0, 0.02, 0.0], (n, 1))
    return t, q, np.zeros((n, 4)), np.zeros((n, 4))


@pytest.mark.parametrize("case", [
    "t_repeated", "t_decreasing", "t_2d", "t_too_short", "t_nan", "q_nan", "qd_inf", "qdd_nan",
    "q_wrong_rows", "q_wrong_cols", "qd_1d",
])
def test_demand_bad_inputs(paper, case):
    t, q, qd, qdd = _ok()
    if case == "t_repeated":
        t = np.array([0.0, 0.25, 0.25, 0.5, 1.0])
    elif case == "t_decreasing":
        t = t[::-1].copy()
    elif case == "t_2d":
        t = t[None, :]
    elif case == "t_too_short":
        t, q, qd, qdd = t[:2], q[:2], qd[:2], qdd[:2]
    elif case == "t_nan":
        t[2] = np.nan
    elif case == "q_nan":
        q[2, 1] = np.nan
    elif case == "qd_inf":
        qd[1, 0] = np.inf
    elif case == "qdd_nan":
        qdd[4, 2] = np.nan
    elif case == "q_wrong_rows":
        q = q[:4]
    elif case == "q_wrong_cols":
        q = q[:, :2]
    elif case == "qd_1d":
        qd = np.zeros(4)
    with pytest.raises(scarasim.InputError):
        drives.drive_demand(paper, t, q, qd, qdd)


def test_demand_rejects_five_columns(paper):
    t, q, qd, qdd = _ok()
    q5 = np.column_stack([q, np.full(len(t), 7.0)])
    with pytest.raises(scarasim.InputError):
        drives.drive_demand(paper, t, q5, qd, qdd)


def test_demand_external_force_wrong_shape(paper):
    with pytest.raises(scarasim.InputError):
        drives.drive_demand(paper, *_ok(), external_force=[1.0, 2.0])


def test_demand_external_force_nan(paper):
    with pytest.raises(scarasim.InputError):
        drives.drive_demand(paper, *_ok(), external_force=[np.nan, 0.0, 0.0])


@pytest.mark.parametrize("call", [
    lambda r: drives.drive_limits(r),
    lambda r: drives.quill_holding(r),
    lambda r: drives.drive_demand(r, *_ok()),
], ids=["drive_limits", "quill_holding", "drive_demand"])
def test_cobra600_has_no_drive_data(call):
    with pytest.raises(scarasim.MissingDataError) as info:
        call(load_robot("cobra600"))
    assert "[links]" in str(info.value) and "[drives]" in str(info.value)


def test_joint_drive_limits_follow_a_plants_transmission(paper, capsys):
    """With a ball-screw spline drive 3 turns n3 2 pi / lead per metre of stroke (not its
    gear's k): its stall force and no-load speed scale by that reduction over k; drive 4 is
    listed; a paper-like robot's limits are drive_limits'.  `scarasim drives` prints them."""
    from scarasim.cli.main import main

    assert drives.joint_drive_limits(paper) == drives.drive_limits(paper)
    r = load_robot("scara600")
    lims, plain = drives.joint_drive_limits(r), drives.drive_limits(r)
    assert [d.joint for d in lims] == [1, 2, 3, 4]
    d3 = r.drives[2]
    ratio = d3.gear_ratio * 2 * math.pi / r.plant.spline.lead / d3.k
    assert lims[2].stall_force == pytest.approx(plain[2].stall_force * ratio, rel=1e-12)
    assert lims[2].no_load_speed == pytest.approx(plain[2].no_load_speed / ratio, rel=1e-12)
    assert lims[:2] == plain[:2]
    assert main(["drives", "scara600"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()[2:6]]
    assert [row[0] for row in rows] == ["1", "2", "3", "4"]
    assert float(rows[2][3]) == pytest.approx(lims[2].stall_force, rel=1e-3)


@pytest.mark.parametrize("even", [False, True])
@pytest.mark.parametrize("ndim", [1, 2])
def test_time_derivative_is_numpys_gradient_bit_for_bit(even, ndim):
    from scarasim.model.drives import time_derivative

    rng = np.random.default_rng(ndim)
    t = np.arange(40) * 1e-3 if even else np.cumsum(rng.uniform(0.5e-3, 2e-3, 40))
    f = rng.normal(size=(40, 3) if ndim == 2 else 40)
    assert np.array_equal(time_derivative(f, t), np.gradient(f, t, axis=0, edge_order=2))


def test_a_blocks_time_derivative_is_its_runs_where_only_the_block_is_evenly_spaced():
    """A kinematic run written a block at a time (sim/run_columns.py): the block's own spacing
    can be exactly even where the run's is not, and np.gradient would then take its even-
    spacing formula for the block only (1 ulp apart); with the run's choice it does not."""
    from scarasim.model.drives import time_derivative

    t = np.append(np.arange(0.0, 1.0, 0.1), 1.0)[:-1]  # arange drifts: uneven in the last bit
    dt = np.diff(t)
    assert not (dt == dt[0]).all()
    f = np.cos(7.0 * t) * 1e3
    whole = time_derivative(f, t)
    starts = [k for k in range(len(t) - 3) if (np.diff(t[k:k + 4]) == dt[k]).all()]
    assert starts  # some 4-sample block of it is exactly even, where numpy's own differs:
    assert any(not np.array_equal(np.gradient(f[k:k + 4], t[k:k + 4], edge_order=2)[1:-1],
                                  whole[k + 1:k + 3]) for k in starts)
    for k in starts:
        block = time_derivative(f[k:k + 4], t[k:k + 4], uniform=False)
        assert np.array_equal(block[1:-1], whole[k + 1:k + 3])
