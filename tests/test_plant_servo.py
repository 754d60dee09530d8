"""A sampled PD on a real plant (sim/plant_servo.py) against independent computations.

* an independent sampled PD written here in numpy (the encoders as docs/control.md says: p of a
  flexible drive, the screw motor's angle for the spline), its plant integrated between the same
  instants by scipy DOP853 at rtol = atol = 1e-12 with the same held voltages: 1e-6 rad, 1e-8 m;
* the steady state under a constant external torque by hand: encoder error -F R / (k eta KT kp),
  gear twist -F / K - backlash / 2;
* what stays refused (a law of one's own, computed torque) gets one line; the CLI runs the PD
  and the cascade on scara-600.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from scarasim.common.errors import InputError
from scarasim.model import rigid4
from scarasim.model.robot import robot_from_dict
from scarasim.motion.trajectory import point_to_point, step
from scarasim.sim import plant_kernel as pk, plant_servo
from scarasim.sim.plant_run import initial_state
from scarasim.sim.simulation import simulate

from test_plant_kernel import every_option_robot

RATE = 2000.0  # Hz: few enough intervals for the scipy reference
T_END = 0.2


def _encoders(robot, P, G, x):
    """Each drive's motor angle referred to its joint, and its speed (docs/model.md §12.3-4)."""
    y, yd = x[0:4].copy(), x[4:8].copy()
    for j, flex in enumerate(rigid4.flexible(robot)):
        if flex:
            y[j], yd[j] = x[8 + j], x[12 + j]
        elif np.count_nonzero(G[j]) > 1:  # the spline's screw motor
            y[j], yd[j] = G[j] @ x[0:4] / G[j, j], G[j] @ x[4:8] / G[j, j]
    return y, yd


def _friction(P, drive, w):
    """Viscous + regularized Coulomb/Stribeck friction at the motor (docs/model.md §12)."""
    B, fc, fs, vst, vreg = (np.array([P[o + key] for o in drive]) for key in
                            (pk.D_B, pk.D_FC, pk.D_FS, pk.D_VST, pk.D_VREG))
    with np.errstate(divide="ignore", invalid="ignore"):
        level = fc + (fs - fc) * np.exp(-(w / vst) ** 2)
        coulomb = np.where((fc == 0) & (fs == 0), 0.0, level * np.tanh(w / vreg))
    return B * w + coulomb


def model_currents(robot, P, r, rd, rdd, inverse_dynamics):
    """The feed-forward currents of every drive (all four driven): G^-T tau (tau: the diagonal
    of rigid4.mass_matrix times r'', or the whole inverse dynamics M r'' + bias) plus the motor
    friction at the reference's motor speed G r', over eta KT."""
    G = rigid4.transmission(robot)
    drive = [pk.P_DRIVE + j * pk.P_STRIDE for j in range(4)]
    M = rigid4.mass_matrix(robot, r)
    tau = M @ rdd + rigid4.bias(robot, r, rd) if inverse_dynamics else np.diag(M) * rdd
    eta_kt = np.array([P[o + pk.D_ETAKT] for o in drive])
    return (np.linalg.solve(G.T, tau) + _friction(P, drive, G @ rd)) / eta_kt


def _reference_loop(robot, ref, delay=False, counts=None, inverse_dynamics=False):
    """The sampled PD written out in numpy; its plant (pk.rhs with the gains at zero: the
    demand V = P[D_VFF]) integrated by DOP853 between the instants (computed torque: the
    feed-forward R i_ff + Ke G r' in place of the holding voltage)."""
    P = pk.pack(robot)
    Pp = plant_servo.plant_parameters(P)
    G = rigid4.transmission(robot)
    drive = [pk.P_DRIVE + j * pk.P_STRIDE for j in range(4)]
    kp, kd, vs, v_ff = (np.array([P[o + key] for o in drive])
                        for key in (pk.D_KP, pk.D_KD, pk.D_VS, pk.D_VFF))
    counts_step = 2 * math.pi / (np.diag(G) * counts) if counts else None
    T = 1.0 / RATE
    x = initial_state(ref, P)
    y_prev = np.round(_encoders(robot, P, G, x)[0] / counts_step) * counts_step if counts \
        else None
    held, states = None, [x.copy()]
    for k in range(int(round(T_END / T))):
        t = k * T
        r, rd, _ = (a[0] for a in ref.evaluate(np.array([t])))
        rd_joint = rd
        r, rd = G @ r / np.diag(G), G @ rd / np.diag(G)  # compensate = true
        y, yd = _encoders(robot, P, G, x)
        if counts:
            y = np.round(y / counts_step) * counts_step
            yd, y_prev = (y - y_prev) / T, y
        if inverse_dynamics:
            R, ke = (np.array([P[o + key] for o in drive]) for key in (pk.D_R, pk.D_KE))
            rdd = ref.evaluate(np.array([t]))[2][0]
            v_ff = R * model_currents(robot, P, ref.evaluate(np.array([t]))[0][0], rd_joint,
                                      rdd, True) + ke * np.diag(G) * rd
        v = np.clip(kp * (r - y) + kd * (rd - yd) + v_ff, -vs, vs)
        x = integrate_held(Pp, ref, x, t, T, v if (held is None or not delay) else held)
        held = v
        states.append(x.copy())
    return np.array(states)


def integrate_held(Pp, ref, x, t, T, voltages):
    """The plant (pk.rhs, gains at zero) with the drives' voltages held from t to t + T,
    integrated by DOP853 at rtol = atol = 1e-12: its state at t + T."""
    for j in range(4):
        Pp[pk.P_DRIVE + j * pk.P_STRIDE + pk.D_VFF] = voltages[j]
    scratch = (np.zeros((8, 8)), np.zeros(pk.NV), np.ones(pk.NSW))

    def f(tt, xx):
        dx = np.empty(pk.NX)
        pk.rhs(tt, xx, Pp, ref.breaks, ref.coefs, dx, *scratch)
        return dx

    return solve_ivp(f, (t, t + T), x, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]


@pytest.mark.parametrize("delay, counts, computed_torque", [
    (False, None, False), (True, 2 ** 16, False), (False, None, True), (True, 2 ** 16, True)])
def test_sampled_pd_on_a_plant_matches_an_independent_loop(paper, delay, counts,
                                                           computed_torque):
    keys = {"controller.sample_rate": RATE, "controller.delay": delay}
    if counts:
        keys["controller.encoder_counts"] = counts
    robot = every_option_robot(paper).with_values(keys)
    if computed_torque:
        data = robot.to_dict()
        data["controller"]["type"] = "computed-torque"
        robot = robot_from_dict(data, source="<test>")
    ref = step(robot, [0.1, -0.5, 0.0, 0.0], [0.4, -0.2, 0.03, 1.0], t_final=T_END)
    if computed_torque:  # a move: its speeds and accelerations make the feed-forward
        ref = point_to_point(robot, [0.1, -0.5, 0.0, 0.0], [0.15, -0.45, 0.01, 0.1],
                             profile="quintic", t_move=0.7 * T_END, t_final=T_END)
    res = simulate(robot, ref, dt_out=1.0 / RATE)
    assert res.success, res.message
    assert res.summary["controller"] == robot.controller.type
    assert res.summary["sample_rate_hz"] == RATE
    X = _reference_loop(robot, ref, delay=delay, counts=counts,
                        inverse_dynamics=computed_torque)
    for j, col in enumerate(("q1", "q2", "q3", "q4")):
        tol = 1e-8 if col == "q3" else 1e-6
        assert np.max(np.abs(res[col] - X[:, j])) < tol, col
    assert np.max(np.abs(res["p1"] - X[:, 8])) < 1e-6
    # the loop was sampled: a held voltage changes only at the instants
    assert np.ptp(res["v1"][1:]) > 1.0 and res.summary["current_limited_time_s"][0] > 0.0


def test_steady_state_under_an_external_torque_is_the_hand_value():
    """At rest the motor holds F through the gear: i = -F / (k eta KT), V = R i = kp e."""
    import scarasim

    robot = scarasim.load_robot("scara600").with_values({"controller.sample_rate": 1000.0})
    ref = step(robot, [0.3, 0.5, 0.05, 0.0], [0.3, 0.5, 0.05, 0.0], t_final=2.0)
    F = 3.0
    res = simulate(robot, ref, external_force=(F, 0.0, 0.0), force_feedforward=False)
    assert res.success, res.message
    d = robot.drives[0]
    extras = robot.plant.extras[0]
    e_hand = -F * d.R / (d.k * d.efficiency * d.KT * robot.controller.kp[0])
    twist_hand = -F / extras.stiffness - extras.backlash / 2
    assert abs((0.3 - res["p1"][-1]) - e_hand) < 1e-9 * abs(e_hand) + 1e-12
    assert abs((res["p1"][-1] - res["q1"][-1]) - twist_hand) < 1e-9
    assert abs(res["i1"][-1] + F / (d.k * d.efficiency * d.KT)) < 1e-9


@pytest.mark.parametrize("keys, controller, message", [
    ({"type": "computed-torque", "feedback": "pd", "kp": [1.0] * 3, "kd": [0.1] * 3,
      "model_error": {"scale": 1.1}}, None, "model_error runs on the paper's plant only"),
    ({"kp": [1.0] * 3, "kd": [0.1] * 3, "sample_rate": 1000.0}, lambda *a: (0.0, 0.0, 0.0),
     "it must return four finite voltages, one per drive slot"),
])
def test_what_stays_refused_on_a_plant_says_so(keys, controller, message):
    import scarasim
    from scarasim.model.robot import robot_from_dict

    data = scarasim.load_robot("scara600").to_dict()
    data["controller"] = keys
    robot = robot_from_dict(data, source="<test>")
    ref = step(robot, [0.3, 0.5, 0.05, 0.0], [0.4, 0.5, 0.05, 0.0], t_final=0.1)
    with pytest.raises(InputError, match=message) as err:
        simulate(robot, ref, controller=controller)
    assert "\n" not in str(err.value)


def _scara600_file(tmp_path, controller: str):
    """The scara600 preset's text with another [controller] section."""
    from importlib import resources

    text = (resources.files("scarasim.model.presets") / "scara600.toml").read_text()
    path = tmp_path / "robot.toml"
    path.write_text(text.split("[controller]")[0] + "[controller]\n" + controller)
    return path


@pytest.mark.parametrize("controller, code, says, tool_mm", [
    ('kp = [3000.0, 1500.0, 8000.0]\nkd = [60.0, 20.0, 120.0]\nsample_rate = 1000.0\n', 0,
     "pd", 0.02),
    # the default tuning, its flexible drives' bandwidth capped (sim/plant_cascade.py): slower
    ('type = "cascade"\ngravity_feedforward = true\n', 0, "cascade", 1.0),
    ('type = "computed-torque"\nfeedback = "cascade"\nmodel_error = {mass = 1.2}\n', 2,
     "model_error runs on the paper's plant only", None),
])
def test_cli_runs_a_sampled_pd_and_the_cascade_on_a_plant_and_refuses_the_rest_in_one_line(
        tmp_path, capsys, controller, code, says, tool_mm):
    import json

    from scarasim import cli

    out = tmp_path / "run"
    argv = ["simulate", "--robot", str(_scara600_file(tmp_path, controller)), "--from", "0",
            "30", "0", "0", "--to", "10", "20", "0.02", "30", "--deg", "--t-move", "0.2",
            "--settle", "0.1", "--out", str(out), "--no-figures"]
    assert cli.main(argv) == code
    err = capsys.readouterr().err
    if code == 0:
        loop = json.loads((out / "summary.json").read_text())["closed_loop"]
        assert loop["controller"] == says
        assert loop["sample_rate_hz"] == (1000.0 if says == "pd" else 8000.0)
        assert loop["final_tool_error_mm"] < tool_mm
    else:
        assert says in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("controller", [
    {"kp": [3000.0, 1500.0, 8000.0], "kd": [60.0, 20.0, 120.0], "sample_rate": 1000.0},
    {"type": "cascade", "gravity_feedforward": True}])
def test_the_sampled_loop_allocates_per_run_not_per_interval(controller):
    """The PD's and the cascade's loops make their integrator workspace and interval rows
    once (pk.workspace, plant_servo.loop_scratch): numba's allocation count of a run does not
    grow with its number of intervals, and a run frees all it allocates."""

    import scarasim
    from scarasim.sim import checks, plant_cascade
    from _nrt import left_by

    data = scarasim.load_robot("scara600").to_dict()
    data["controller"] = controller
    robot = robot_from_dict(data, source="<test>")
    integrate = (plant_servo.integrate_sampled if "sample_rate" in controller
                 else plant_cascade.integrate_cascade)
    counts = []
    for t_end in (0.05, 0.5):  # 10x the intervals
        ref = step(robot, [0.3, 0.5, 0.05, 0.0], [0.31, 0.5, 0.05, 0.0], t_final=t_end)
        P = pk.pack(robot)
        run = checks.settings(ref, t_end=None, dt_out=1e-3, rtol=1e-8, atol=None,
                              default_atol=np.where(pk.used_states(P), 1e-8, np.inf),
                              h_max=None, max_steps=5_000_000)
        breaks, coefs = (np.ascontiguousarray(a, dtype=float) for a in (ref.breaks, ref.coefs))
        args = (robot, initial_state(ref, P), P, run, breaks, coefs, 1e6)
        integrate(*args)  # (compiled first)
        def check(out):
            assert out[2] == pk.OK

        left, made = left_by(lambda: integrate(*args), check)
        assert left == (0, 0)
        counts.append(made)
    assert counts[0] == counts[1], counts  # (the 450 more intervals: none more)
