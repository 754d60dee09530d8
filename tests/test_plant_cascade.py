"""The cascade on a real plant (sim/plant_cascade.py) against independent computations.

* an independent cascade written here in numpy (encoders as docs/control.md says, the feed-forward
  through rigid4.mass_matrix's diagonal and G^-T, the PI blocks with clamping anti-windup), its
  plant integrated between the same current-loop instants by scipy DOP853 at rtol = atol = 1e-12
  with the same held voltages: 1e-6 rad, 1e-8 m, with and without delay and encoder counts;
* the steady state under a constant external load by hand: no encoder error, the velocity
  integral carrying the load's current (the spline nut's too: it holds the screw's torque), the
  current integral R i, the gear twist -F / K - backlash / 2;
* the tuning rule on the plant by hand (drive 4, the anti-resonance cap, the current limit);
* the current command's clamp seen in the currents; bad input in one line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import scarasim
from scarasim.model import rigid4
from scarasim.model.robot import robot_from_dict
from scarasim.motion.reference import step
from scarasim.motion.trajectory import point_to_point
from scarasim.sim import plant_cascade as pc, plant_kernel as pk, plant_servo
from scarasim.sim.plant_run import initial_state
from scarasim.sim.servo import G_CUR, G_CURI, G_ILIM, G_POS, G_VEL, G_VELI
from scarasim.sim.simulation import simulate

from test_plant_servo import _encoders, integrate_held, model_currents

RATE, FAST = 1000.0, 4000.0  # Hz: few enough intervals for the scipy reference
T_END = 0.1


def cascade_robot(**controller):
    """scara-600 (every plant option) with a cascade [controller]."""
    data = scarasim.load_robot("scara600").to_dict()
    data["controller"] = {"type": "cascade", "gravity_feedforward": True, **controller}
    return robot_from_dict(data, source="<test>")


def _pi(err, z, kp, ki, ff, limit, T):
    """A PI step with clamping anti-windup, written out (numpy, per drive)."""
    u = kp * err + ki * z + ff
    out = np.clip(u, -limit, limit)
    return out, np.where((out == u) | (err * u <= 0.0), z + err * T, z)


def _reference_cascade(robot, ref, delay=False, counts=None, inverse_dynamics=False):
    """The cascade written out in numpy; its plant (pk.rhs with the gains at zero) integrated
    by DOP853 between the current loop's instants."""
    P = pk.pack(robot)
    Pp = plant_servo.plant_parameters(P)
    G = rigid4.transmission(robot)
    k = np.diag(G)
    drive = [pk.P_DRIVE + j * pk.P_STRIDE for j in range(4)]
    R, ke, vs, v_hold = (np.array([P[o + key] for o in drive]) for key in
                         (pk.D_R, pk.D_KE, pk.D_VS, pk.D_VFF))
    gains = pc.drive_gains(robot, P)  # (the rule's values: test_tuning_rule_on_the_plant)
    kpos, kv, kvi, kc, kci, ilim = (gains[:, c] for c in
                                    (G_POS, G_VEL, G_VELI, G_CUR, G_CURI, G_ILIM))
    T, n_fast = 1.0 / FAST, int(round(FAST / RATE))
    step_enc = 2 * math.pi / (k * counts) if counts else None
    x = initial_state(ref, P)
    y_prev = np.round(_encoders(robot, P, G, x)[0] / step_enc) * step_enc if counts else None
    zv, zi, pending, held = np.zeros(4), np.zeros(4), None, None
    states = [x.copy()]
    for n in range(int(round(T_END / T))):
        t = n * T
        if n % n_fast == 0:  # position and velocity loops
            r, rd, rdd = (a[0] for a in ref.evaluate(np.array([t])))
            y, yd = _encoders(robot, P, G, x)
            if counts:
                y = np.round(y / step_enc) * step_enc
                yd, y_prev = (y - y_prev) * RATE, y
            rm, rdm = G @ r / k, G @ rd / k  # compensate = true
            # (computed torque: the model holds gravity; no known force here)
            hold = 0.0 if inverse_dynamics else v_hold / R
            i_ff = model_currents(robot, P, r, rd, rdd, inverse_dynamics) + hold
            ic, zv = _pi(kpos * (rm - y) + rdm - yd, zv, kv, kvi, i_ff, ilim, 1.0 / RATE)
            command = ic if (pending is None or not delay) else pending
            pending = ic
        v, zi = _pi(command - x[16:20], zi, kc, kci, ke * k * yd, vs, T)
        x = integrate_held(Pp, ref, x, t, T, v if (held is None or not delay) else held)
        held = v
        states.append(x.copy())
    return np.array(states)


# (with the delay or the encoder at the default rtol = 1e-8, one discrete choice can go the
# other way at one sample: a clamping anti-windup branch (out == u) in the saturating step, 4e-6
# rad apart, or an encoder count on the move, 3e-7 m apart; at rtol = 1e-10 the loops agree to
# 1e-8 rad and 1e-11 m)
def _reference_of(robot, kind):
    """A step (it saturates the loops: the clamps) or a fast quintic move with a hold (its
    speeds and accelerations: the feed-forward), both T_END long."""
    start, goal = [0.1, -0.5, 0.0, 0.0], [0.13, -0.47, 0.003, 0.2]
    if kind == "step":
        return step(robot, start, goal, t_final=T_END)
    return point_to_point(robot, start, goal[:3] + [0.1], profile="quintic",
                          t_move=0.7 * T_END, t_final=T_END)


@pytest.mark.parametrize("delay, counts, rtol, computed_torque, kind", [
    (False, None, None, False, "step"), (False, 2 ** 14, None, False, "move"),
    (True, None, 1e-10, False, "step"), (True, 2 ** 14, 1e-10, False, "move"),
    (False, None, None, True, "move"), (True, 2 ** 14, 1e-10, True, "move")])
def test_cascade_on_a_plant_matches_an_independent_loop(delay, counts, rtol, computed_torque,
                                                        kind):
    keys = {"sample_rate": RATE, "current_sample_rate": FAST, "delay": delay}
    if counts:
        keys["encoder_counts"] = counts
    if computed_torque:
        keys.update(type="computed-torque", feedback="cascade")
    robot = cascade_robot(**keys)
    ref = _reference_of(robot, kind)
    tight = {} if rtol is None else {"rtol": rtol, "atol": rtol / 10}
    res = simulate(robot, ref, dt_out=1.0 / FAST, **tight)
    assert res.success, res.message
    assert res.summary["controller"] == robot.controller.type
    assert res.summary["sample_rate_hz"] == RATE
    X = _reference_cascade(robot, ref, delay=delay, counts=counts,
                           inverse_dynamics=computed_torque)
    rad = 1e-6 if rtol is None else 1e-7
    for j, col in enumerate(("q1", "q2", "q3", "q4")):
        tol = rad / 100 if col == "q3" else rad
        assert np.max(np.abs(res[col] - X[:, j])) < tol, col
    assert np.max(np.abs(res["p1"] - X[:, 8])) < rad
    assert np.max(np.abs(res["i4"] - X[:, 19])) < 1e-4  # A
    if kind == "step":  # exercised: the step drives the current command to the limits
        assert max(res.summary["current_limited_time_s"]) > 0.0
        assert np.max(np.abs(res["i3"])) > 0.9 * robot.plant.extras[2].current_limit


def test_pi_steady_state_under_a_constant_load_is_the_hand_value():
    """At rest the velocity integral carries the load's current (the holding current feeds
    gravity forward), the current integral R i, the encoders read the reference exactly."""
    robot = cascade_robot(sample_rate=1000.0, current_sample_rate=4000.0)
    pose = [0.3, 0.5, 0.05, 0.0]
    ref = step(robot, pose, pose, t_final=6.0)  # (the flexible drives settle slowly)
    F = np.array([3.0, -2.0, 15.0])  # N m, N m, N on joints 1..3
    res = simulate(robot, ref, external_force=tuple(F), force_feedforward=False)
    assert res.success, res.message
    P = pk.pack(robot, external_force=tuple(F), force_feedforward=False)
    mem = np.zeros(pc.NMEM)
    run = _settings(robot, ref, P)
    Y, *_ = pc.integrate_cascade(robot, initial_state(ref, P), P, run, ref.breaks, ref.coefs,
                                 1e6, mem)
    assert np.array_equal(Y[-1, 0:4], [res["q1"][-1], res["q2"][-1], res["q3"][-1],
                                       res["q4"][-1]])
    gains = pc.drive_gains(robot, P)
    drives = rigid4.all_drives(robot)
    lead = robot.plant.spline.lead
    n3, k4 = drives[2].gear_ratio, drives[3].gear_ratio
    eta_kt = np.array([d.efficiency * d.KT for d in drives])
    # the load's motor torques by hand: G^T tau_m = -f; the screw nut's force on d3 turns the
    # shaft too (n3 tau_m3), which the spline nut holds
    tau3 = -F[2] * lead / (2 * math.pi * n3)
    tau_load = np.array([-F[0] / drives[0].gear_ratio, -F[1] / drives[1].gear_ratio, tau3,
                         -n3 * tau3 / k4])
    i_load = tau_load / eta_kt
    for j in range(4):
        assert abs(mem[pc.M_Y + j] - (pose[j] if j != 2 else pose[2])) < 1e-9, j
        assert mem[pc.M_ZV + j] * gains[j, G_VELI] == pytest.approx(i_load[j], rel=1e-6), j
        i_total = Y[-1, pk.X_I + j]
        assert mem[pc.M_ZI + j] * gains[j, G_CURI] == pytest.approx(drives[j].R * i_total,
                                                                   rel=1e-6), j
    # the screw's current also holds gravity (the holding current, fed forward)
    m_g = (robot.links.quill.mass + robot.plant.payload.mass) * robot.gravity
    assert Y[-1, pk.X_I + 2] == pytest.approx((-(F[2] + m_g)) * lead / (2 * math.pi * n3)
                                              / eta_kt[2], rel=1e-6)
    extras = robot.plant.extras[0]
    assert res["p1"][-1] - res["q1"][-1] == pytest.approx(-F[0] / extras.stiffness
                                                          - extras.backlash / 2, abs=1e-9)


def _settings(robot, ref, P):
    from scarasim.sim import checks
    from scarasim.sim.plant_run import PLANT_RTOL, default_atol

    return checks.settings(ref, t_end=None, dt_out=1e-3, rtol=PLANT_RTOL, atol=None,
                           default_atol=default_atol(P), h_max=None, max_steps=5_000_000)


def test_tuning_rule_on_the_plant_is_the_hand_value():
    """docs/control.md "On a real plant": the rule of controller_file on each drive's plant
    inertia (drive 4's too), a flexible drive's bandwidth capped at its link's anti-resonance,
    the current limit the drive's, lowered by the cascade's own."""
    robot = cascade_robot(sample_rate=1000.0, current_sample_rate=4000.0,
                          current_limit=[3.0, 20.0, 1.0], position_gain=[50.0, 60.0, 70.0])
    P = pk.pack(robot)
    g = pc.drive_gains(robot, P)
    wc = 2 * math.pi * 4000 / 20
    wv = min(wc / 4, 2 * math.pi * 1000 / 25)  # 251.3 rad/s
    d2, d3, d4 = robot.drives[1], robot.drives[2], robot.plant.drive4
    pay = robot.plant.payload
    # drive 4: quill + payload (its own inertia and its mass off the axis) + rotors 4 and 3
    # (the screw nut turns with theta4 by n3)
    J4 = robot.links.quill.inertia + pay.inertia + pay.mass * 0.02 ** 2 + d4.Jr * 10.0 ** 2 \
        + d3.Jr * 1.5 ** 2
    kv4 = J4 * wv / (10.0 * d4.efficiency * d4.KT)
    assert g[3, G_VEL] == pytest.approx(kv4, rel=1e-12)
    assert g[3, G_VELI] == pytest.approx(kv4 * wv / 4, rel=1e-12)
    assert g[3, G_POS] == pytest.approx(wv / 4, rel=1e-12)  # (the file's are drives 1..3)
    assert g[3, G_CUR] == pytest.approx(d4.L * wc) and g[3, G_CURI] == pytest.approx(d4.R * wc)
    # the screw: d3's mass and rotor 3 through n3 2 pi / lead
    k3 = 1.5 * 2 * math.pi / robot.plant.spline.lead
    J3 = robot.links.quill.mass + pay.mass + d3.Jr * k3 ** 2
    assert g[2, G_VEL] == pytest.approx(J3 * wv / (k3 * d3.efficiency * d3.KT), rel=1e-12)
    # drive 2 flexible: its link's inertia (rotor 2 on the motor side) sets the cap
    M = rigid4.mass_matrix(robot, [0.0, 0.0, 0.0, 0.0])
    w_a = math.sqrt(robot.plant.extras[1].stiffness / (M[1, 1] - d2.Jr * d2.gear_ratio ** 2))
    assert w_a < wv
    kv2 = M[1, 1] * w_a / (d2.gear_ratio * d2.efficiency * d2.KT)
    assert g[1, G_VEL] == pytest.approx(kv2, rel=1e-12)
    assert g[1, G_VELI] == pytest.approx(kv2 * w_a / 4, rel=1e-12)
    assert tuple(g[:3, G_POS]) == (50.0, 60.0, 70.0)
    assert tuple(g[:, G_ILIM]) == (3.0, 8.0, 1.0, 5.0)


def test_current_command_never_beyond_the_limit():
    """A fast step saturates the velocity loops: the currents stay at the cascade's limit (well
    below the amplifier's 12, 8 and 5 A) and do reach it."""
    limit = np.array([3.0, 2.0, 1.0])
    robot = cascade_robot(current_limit=list(limit), sample_rate=2000.0,
                          current_sample_rate=8000.0)
    ref = step(robot, [0.1, -0.5, 0.0, 0.0], [0.5, -0.1, 0.05, 1.0], t_final=0.15)
    res = simulate(robot, ref, dt_out=1e-4)
    assert res.success, res.message
    for j in range(3):
        i = np.abs(res[f"i{j + 1}"])
        # (the command is clamped; the current PI overshoots it by 2.3 % at most here)
        assert limit[j] * 0.98 <= np.max(i) <= limit[j] * 1.03, j
        assert np.max(np.abs(res[f"v{j + 1}"])) <= robot.drives[j].Vs
    assert np.max(np.abs(res["i4"])) <= robot.plant.extras[3].current_limit * (1 + 1e-9)


@pytest.mark.parametrize("controller, says", [
    ('type = "cascade"\nsample_rate = 1000.0\ncurrent_sample_rate = 2500.0\n',
     "must be a whole multiple of sample_rate = 1000 Hz"),
    ('type = "cascade"\nposition_gain = [50.0, 60.0]\n', "position_gain"),
    ('type = "cascade"\nvelocity_gain = [1.0, -2.0, 3.0]\n', "velocity_gain"),
    ('type = "cascade"\nkp = [1.0, 2.0, 3.0]\n', "kp is a PD gain"),
])
def test_cli_refuses_a_bad_cascade_on_a_plant_in_one_line(tmp_path, capsys, controller, says):
    from scarasim import cli
    from test_plant_servo import _scara600_file

    argv = ["simulate", "--robot", str(_scara600_file(tmp_path, controller)), "--from", "0",
            "30", "0", "0", "--to", "10", "20", "0.02", "30", "--deg", "--no-figures",
            "--out", str(tmp_path / "run")]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1, err
    assert "robot.toml" in err


def test_cascade_runs_without_a_driven_theta4():
    """Three drives (no [drives.4], no spline): theta4 follows its reference, drive 4 is off."""
    data = scarasim.load_robot("scara600").to_dict()
    del data["drives"]["4"], data["spline"], data["drives"]["3"]["gear_ratio"]
    data["drives"]["3"]["worm_wheel_diameter"] = 0.01  # (holds the quill at 2.7 A < 5 A)
    data["controller"] = {"type": "cascade", "sample_rate": 1000.0, "gravity_feedforward": True}
    robot = robot_from_dict(data, source="<test>")
    ref = step(robot, [0.1, -0.5, 0.0, 0.0], [0.1, -0.5, 0.01, 0.5], t_final=1.0)
    res = simulate(robot, ref)
    assert res.success, res.message
    assert np.all(res["i4"] == 0.0) and np.array_equal(res["q4"], res["q4_ref"])
    assert abs(res["q3"][-1] - 0.01) < 1e-6  # settled (joint 1, flexible: 6e-6 rad left)
    assert abs(res["q1"][-1] - 0.1) < 1e-5


def test_computed_torque_under_the_cascade_tracks_closer_than_the_cascade_alone():
    """The plant's inverse dynamics (M(r) r'' + bias, the coupling of the joints included) in
    place of the diagonal inertia: on a 0.6 s move theta2's error is 2.4 x smaller."""
    errors = []
    for keys in ({}, {"type": "computed-torque", "feedback": "cascade"}):
        robot = cascade_robot(**keys)
        ref = point_to_point(robot, [0.0, 0.5, 0.0, 0.0], [0.2, 0.3, 0.02, 0.5], t_move=0.6)
        res = simulate(robot, ref, t_end=0.7)
        assert res.success, res.message
        errors.append((res.summary["max_tracking_error_theta2_rad"],
                       res.summary["final_tool_error_mm"]))
    (cascade_e2, cascade_tool), (ct_e2, ct_tool) = errors
    assert ct_e2 < cascade_e2 / 2 and ct_tool < cascade_tool / 2
