"""The plant kernel (sim/plant_kernel.py): the paper path untouched, flexible joints, friction,
the current limit and the closed loop with every option on against a tight reference."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from scarasim.model import rigid4
from scarasim.motion.scenarios import paper_reference
from scarasim.motion.trajectory import step
from scarasim.sim import kernel, plant_kernel as pk
from scarasim.sim.plant_blocks import EXP_IS_ZERO, TANH_IS_ONE, friction
from scarasim.sim.plant_run import PLANT_RTOL, default_atol, initial_state
from scarasim.sim.simulation import STATE_BOUND, simulate

from test_plant_rigid import plant_robot
from _nrt import left_by


@pytest.mark.parametrize("case", ["paper-1", "paper-2", "paper-3"])
def test_paper_runs_are_bit_identical_to_the_kernel_called_directly(paper, case):
    assert paper.plant is None
    ref = paper_reference(paper, case)
    res = simulate(paper, ref)
    P = kernel.pack(paper)
    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    from scarasim.sim import checks
    from scarasim.sim.simulation import DEFAULT_ATOL, DEFAULT_RTOL

    run = checks.settings(ref, t_end=None, dt_out=1e-3, rtol=DEFAULT_RTOL, atol=None,
                          default_atol=DEFAULT_ATOL, h_max=None, max_steps=5_000_000)
    Y, status, *_ = kernel.integrate(x0, res.t, P, np.ascontiguousarray(ref.breaks),
                                     np.ascontiguousarray(ref.coefs), run.rtol, run.atol,
                                     run.h_max, run.max_steps, STATE_BOUND)
    assert status == kernel.OK
    for j, name in enumerate(("q1", "q2", "q3", "qd1", "qd2", "qd3", "i1", "i2", "i3")):
        assert np.array_equal(res[name], Y[:, j]), name
    assert "plant" not in res.summary


def test_a_ratings_only_plant_matches_the_paper_kernel(paper):
    """Same physics through the other loop (theta4 of the paper cases is kinematic)."""
    robot = paper.with_values({"drives.1.rated_current": 3.0})
    assert robot.plant is not None and not robot.plant.changes_dynamics
    ref = paper_reference(paper, "paper-2")
    a, b = simulate(paper, ref), simulate(robot, ref)
    assert b.summary["plant"] is True and b.success
    # two integrators (the paper loop's RODAS4, the plant's DP5), each within 3e-8 rad and
    # 1.3e-10 m of DOP853 at 1e-12 on the paper cases
    assert np.max(np.abs(a["q1"] - b["q1"])) < 6e-8
    assert np.max(np.abs(a["q3"] - b["q3"])) < 3e-10
    assert np.max(np.abs(a["i3"] - b["i3"])) < 1e-5
    assert b.summary["rms_current_within_rating"][0] is True


def _run(robot, x0, t_end, dt=1e-4, rtol=1e-10, **pack):
    P = pk.pack(robot, **pack)
    ref = step(robot, [0, 0, 0, 0], [0, 0, 0, 0], t_final=t_end)
    t = np.linspace(0.0, t_end, round(t_end / dt) + 1)
    Y, status, *_ = pk.integrate(x0, t, P, np.ascontiguousarray(ref.breaks, dtype=float),
                                 np.ascontiguousarray(ref.coefs, dtype=float), rtol,
                                 default_atol(P) * rtol * 10, 1e-3, 10_000_000, STATE_BOUND)
    assert status == pk.OK
    return t, Y, P


def _zero_crossing_frequency(t, y) -> float:
    s = np.flatnonzero(np.sign(y[1:]) != np.sign(y[:-1]))
    tz = t[s] - y[s] * (t[s + 1] - t[s]) / (y[s + 1] - y[s])
    return math.pi / np.mean(np.diff(tz))  # two crossings per period


def test_natural_frequency_of_a_joint_locked_at_the_motor_side(paper):
    """Motor 1 and joint 2 held by huge rotors, no gravity, no control: the main arm swings on
    the gear spring at sqrt(K / J_link), J_link by hand from docs/model.md 5.6 (the bodies'
    M11 at theta2 = 0 without rotors: 0.3473993 - 0.03483 - 7.6e-6)."""
    robot = paper.with_values({"gravity": 0.0, "drives.1.stiffness": 3000.0,
                               "drives.1.Jm": 10.0, "drives.2.Jm": 10.0})
    x0 = np.zeros(pk.NX)
    x0[0] = 0.01
    t, Y, _ = _run(robot, x0, 0.5, rotor_coupling=False, kp=(0, 0, 0), kd=(0, 0, 0))
    J_link = 0.0416667 + 0.021875 + 0.00225 + 0.12675 + 0.12 + 2e-5
    assert _zero_crossing_frequency(t, Y[:, 0] - Y[:, 8]) == pytest.approx(
        math.sqrt(3000.0 / J_link), rel=2e-5)


def _energy(robot, P, x) -> float:
    Mb, b = np.zeros((8, 8)), np.zeros(4)
    rigid4.body_mass_bias(x[:4].copy(), x[4:8].copy(), rigid4.body_coefficients(robot), Mb, b)
    M = P[pk.P_MR:pk.P_MR + 64].reshape(8, 8).copy()
    M[:4, :4] += Mb[:4, :4]
    v = np.concatenate([x[4:8], x[12:16]])
    spring = 0.0
    for j, e in enumerate(robot.plant.extras):
        if e.flexible:
            spring += 0.5 * e.stiffness * (x[8 + j] - x[j]) ** 2
    return 0.5 * v @ M @ v + spring - P[pk.P_C + rigid4.MG] * x[2]


def test_energy_is_conserved_with_the_drives_disconnected(paper):
    """Flexible joints 1, 2, driven theta4, spline, offset payload; no friction, no gear
    damping, zero voltage and motors of tiny torque constant (KT = Ke, efficiency 1): the
    bodies' and springs' energy plus the inductances' 1/2 L i^2 and the heat R i^2 dissipated
    so far stays constant."""
    robot = plant_robot(paper, spline=0.02)
    off = {f"drives.{j}.{k}": v for j in (1, 2, 3, 4)
           for k, v in (("KT", 1e-6), ("Ke", 1e-6), ("B", 0.0), ("efficiency", 1.0))}
    robot = robot.with_values({**off, "drives.1.stiffness": 4000.0,
                               "drives.2.stiffness": 1500.0, "drives.4.kp": 0.0,
                               "drives.4.kd": 0.0})
    x0 = np.zeros(pk.NX)
    x0[0:4] = (0.2, -0.4, 0.01, 0.3)
    x0[4:8] = (1.0, -2.0, 0.05, 3.0)
    x0[8:10] = (0.205, -0.39)
    x0[12:14] = (0.5, 1.0)
    t, Y, P = _run(robot, x0, 0.3, dt=2e-5, rtol=1e-12, kp=(0, 0, 0), kd=(0, 0, 0))
    i = Y[:, 16:20]
    heat = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (3.5 * (i[1:] ** 2 + i[:-1] ** 2)
                                                                  ).sum(axis=1))])
    E = np.array([_energy(robot, P, y) for y in Y]) + 0.5 * 1.3e-3 * (i ** 2).sum(axis=1) + heat
    assert np.ptp(E) / abs(E[0]) < 1e-10, np.ptp(E)
    assert heat[-1] > 1e-8  # the dissipation was counted, not absent
    assert np.ptp(Y[:, 0] - Y[:, 8]) > 1e-3  # the springs did work


@pytest.mark.parametrize("force, moves", [(3.0, False), (6.0, True)])
def test_breakaway_a_joint_at_rest_stays_below_the_breakaway_force(paper, force, moves):
    """Breakaway 0.05 N m at motor 1 is k1 * 0.05 = 4.5 N m at the joint.  Below it the
    regularized friction lets the joint creep at most at the speed where
    Fs tanh(w / v_reg) = F / k1 (hand value); above it the joint runs away."""
    v_reg = 1e-2
    robot = paper.with_values({"gravity": 0.0, "drives.1.coulomb": 0.03,
                               "drives.1.stribeck": 0.05, "drives.1.friction_velocity": v_reg,
                               "drives.1.B": 0.0})
    t, Y, _ = _run(robot, np.zeros(pk.NX), 0.5, dt=1e-3, kp=(0, 0, 0), kd=(0, 0, 0),
                   external_force=(force, 0.0, 0.0))
    if moves:
        assert Y[-1, 0] > 0.05
    else:
        creep = v_reg * math.atanh(force / 90.0 / 0.05) / 90.0  # joint speed bound, rad/s
        assert 0.0 < Y[-1, 0] <= creep * 0.5
        assert creep * 0.5 < 1e-4  # rad: the joint does not move, to the regularization


def test_current_limit_holds_and_the_current_rises_as_by_hand(paper):
    """A step demand far above the limit: the amplifier caps V at R I_lim + Ke w, so the
    current rises as I_lim (1 - exp(-R t / L)) exactly and never exceeds I_lim."""
    robot = paper.with_values({"drives.2.current_limit": 1.5})
    ref = step(robot, [0, 0, 0, 0], [0, 1.0, 0, 0], t_final=0.3)
    res = simulate(robot, ref, dt_out=1e-4, rtol=1e-10, atol=1e-11)
    i2 = res["i2"]
    assert np.max(np.abs(i2)) <= 1.5 + 1e-7  # to the integrator's tolerance on currents
    early = res.t <= 2e-3
    hand = 1.5 * (1 - np.exp(-3.5 / 1.3e-3 * res.t[early]))
    np.testing.assert_allclose(i2[early], hand, rtol=1e-6, atol=1e-8)
    assert res.summary["current_limited_time_s"][1] > 0.01
    assert res.summary["current_limited_time_s"][0] == 0.0


def every_option_robot(paper):
    robot = plant_robot(paper, spline=0.02)
    return robot.with_values({
        "drives.1.stiffness": 4000.0, "drives.1.damping": 2.0, "drives.1.backlash": 2e-4,
        "drives.2.stiffness": 2500.0, "drives.2.damping": 1.0, "drives.1.coulomb": 0.004,
        "drives.2.coulomb": 0.003, "drives.2.stribeck": 0.005,
        "drives.2.friction_velocity": 0.5, "drives.3.current_limit": 1.2,
        "drives.1.friction_velocity": 0.5, "drives.1.current_limit": 0.5})


def test_closed_loop_with_every_option_matches_dop853(paper):
    robot = every_option_robot(paper)
    ref = step(robot, [0.1, -0.5, 0.0, 0.0], [0.4, -0.2, 0.03, 1.0], t_final=0.3)
    res = simulate(robot, ref)
    assert res.success, res.message
    P = pk.pack(robot)
    scratch = (np.zeros((8, 8)), np.zeros(pk.NV), np.ones(pk.NSW))
    breaks, coefs = (np.ascontiguousarray(a, dtype=float) for a in (ref.breaks, ref.coefs))

    def f(t, x):
        dx = np.empty(pk.NX)
        pk.rhs(t, x, P, breaks, coefs, dx, *scratch)
        return dx

    sol = solve_ivp(f, (0.0, 0.3), initial_state(ref, P), method="DOP853", rtol=1e-12,
                    atol=1e-12, t_eval=res.t, dense_output=False)
    assert sol.success
    for j, col in enumerate(("q1", "q2", "q3", "q4")):
        tol = 1e-8 if col == "q3" else 1e-6
        assert np.max(np.abs(res[col] - sol.y[j])) < tol, col
    assert np.max(np.abs(res["p1"] - sol.y[8])) < 1e-6
    assert res.summary["current_limited_time_s"][0] > 0.0  # the options were exercised


def test_batch_and_per_hole_drilling_refuse_what_only_simulate_runs(tmp_path):
    """simulate_batch and per-hole drilling drive the compiled paper loop directly: a plant
    robot or a sampled controller is refused there, naming why, instead of running the paper
    plant silently."""
    from scarasim import load_robot, simulate_batch
    from scarasim.common.errors import InputError
    from scarasim.motion import scenarios

    paper = load_robot("paper")
    ref = scenarios.paper_reference(paper, "paper-3")
    with pytest.raises(InputError, match="plant options.*simulate_batch"):
        simulate_batch(load_robot("scara600"), ref, {"controller.kp.1": [100.0]})
    sampled = paper.with_values({"controller.sample_rate": 1000.0})
    with pytest.raises(InputError, match="sampled controller.*simulate_batch"):
        simulate_batch(sampled, ref, {"controller.kp.1": [100.0]})


@pytest.mark.parametrize("flex, spline", [((), 0.02), (("2",), 0.02), (("1", "2"), 0.02),
                                          (("2", "4"), None), (("1", "2", "3", "4"), None)])
def test_the_packed_rotor_block_is_the_rotor_mass_over_the_active_coordinates(paper, flex,
                                                                               spline):
    """rhs() reads the rotors' inertia from a block packed once: rows and columns q1..q4, then
    the motor sides p_j of the flexible drives in order, zero elsewhere."""
    robot = plant_robot(paper, spline=spline).with_values(
        {f"drives.{j}.stiffness": 1000.0 * int(j) for j in flex})
    P = pk.pack(robot)
    active = [0, 1, 2, 3] + [3 + int(j) for j in sorted(flex)]
    want = np.zeros((pk.NQ, pk.NQ))
    n = len(active)
    want[:n, :n] = rigid4.rotor_mass(robot)[np.ix_(active, active)]
    assert P[pk.P_NACT] == n
    assert np.array_equal(P[pk.P_MRA:pk.P_MRA + pk.NQ * pk.NQ].reshape(pk.NQ, pk.NQ), want)
    assert np.count_nonzero(want[n - 1, :n]) > 0  # the last active row is filled


@numba.njit(cache=False)
def _friction_in_full(fc, fs, v_st, v_reg, w):
    """docs/model.md §12.5 as written, every exp and tanh evaluated."""
    return (fc + (fs - fc) * math.exp(-(w / v_st) ** 2)) * math.tanh(w / v_reg)


@numba.njit(cache=False)
def _friction_each(fc, fs, v_st, v_reg, w):
    out = np.empty((2, w.shape[0]))
    for k in range(w.shape[0]):
        out[0, k] = friction(fc, fs, v_st, v_reg, w[k])
        out[1, k] = _friction_in_full(fc, fs, v_st, v_reg, w[k])
    return out


@pytest.mark.parametrize("fc, fs, v_st, v_reg", [(0.02, 0.03, 1.0, 0.5), (0.005, 0.005, 1.0, 0.5),
                                                 (0.01, 0.015, 0.05, 1e-3), (0.0, 0.2, 3.0, 0.1)])
def test_friction_skips_exp_and_tanh_only_where_they_are_exact(fc, fs, v_st, v_reg):
    """friction() returns without exp where it is 0.0 and without tanh where it is +-1.0: the
    same bits as the formula with every call, on a dense grid and at the thresholds +- ulps."""
    edges = [TANH_IS_ONE * v_reg, math.sqrt(EXP_IS_ZERO) * v_st]
    near = [np.nextafter(e, s * np.inf) for e in edges for s in (1, -1)] + edges
    w = np.concatenate([np.linspace(-2000.0, 2000.0, 40001), np.geomspace(1e-9, 1e4, 3001),
                        near, np.array(near) * (1 + 1e-15), [0.0, np.inf, -np.inf]])
    w = np.concatenate([w, -w])
    got, want = _friction_each(fc, fs, v_st, v_reg, w)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    skipped = np.abs(w / v_reg) >= TANH_IS_ONE
    assert skipped.any() and (~skipped).any()  # both branches ran


def test_the_drives_alone_give_rhs_outputs_and_the_reference_bit_for_bit():
    """drive_side() (switch location, the output columns) evaluates what rhs() does of the
    drives, with the same bits; outputs_and_reference() also gives Reference.evaluate's r, r'."""
    from scarasim import load_robot
    from scarasim.motion.trajectory import quintic

    robot = load_robot("scara600")
    ref = quintic(robot, [0.0, 0.5, 0.0, 0.0], [1.2, -0.6, 0.1, 2.0], 0.3, t_final=0.4)
    res = simulate(robot, ref, thrust=(0.05, 20.0, 100.0))
    P = pk.pack(robot, thrust=(0.05, 20.0, 100.0))
    breaks, coefs = (np.ascontiguousarray(a, dtype=float) for a in (ref.breaks, ref.coefs))
    t = np.ascontiguousarray(res.t)
    rng = np.random.default_rng(3)
    Y = initial_state(ref, P) + rng.normal(0.0, 1e-3, (len(t), pk.NX))
    Y[:, pk.X_Q + 2] = rng.uniform(0.0, 0.1, len(t))  # above and below the surface
    Y[:, pk.X_I:pk.X_I + 4] = rng.uniform(-20.0, 20.0, (len(t), 4))  # past the limits too
    v1, v2 = np.zeros(pk.NV), np.zeros(pk.NV)
    sw1, sw2 = np.ones(pk.NSW), np.ones(pk.NSW)
    dx1, dx2, M = np.zeros(pk.NX), np.zeros(pk.NX), np.zeros((pk.NQ, pk.NQ))
    for s in range(0, len(t), 7):
        pk.rhs(t[s], Y[s], P, breaks, coefs, dx1, M, v1, sw1)
        pk.drive_side(t[s], Y[s], P, breaks, coefs, dx2, v2, sw2, 0, 4)
        assert np.array_equal(sw1, sw2)
        for j in range(4):  # one drive alone (a switch's location): its six functions
            one = np.ones(pk.NSW)
            pk.drive_side(t[s], Y[s], P, breaks, coefs, np.zeros(pk.NX), np.zeros(pk.NV), one,
                          j, j + 1)
            assert np.array_equal(one[6 * j:6 * j + 6], sw1[6 * j:6 * j + 6])
        assert np.array_equal(v1[pk.V_R:], v2[pk.V_R:])  # all but the forces (rhs solves them)
        assert np.array_equal(dx1[pk.X_I:], dx2[pk.X_I:])
    V, TAU, LIM, W, R, RD = pk.outputs_and_reference(t, Y, P, breaks, coefs)
    assert np.array_equal(np.stack(pk.outputs(t, Y, P, breaks, coefs)), np.stack([V, TAU, LIM, W]))
    q, qd, _ = ref.evaluate(t)
    assert np.array_equal(R, q) and np.array_equal(RD, qd)
    assert np.ptp(LIM) > 0  # the current limit was exercised


def test_the_rattle_after_a_move_stays_within_the_target_over_nearby_starts():
    """bench_plant's case: after the move the links rattle in their 2e-5 rad backlash, where a
    step that starts a hair short of a gap edge used to take its first slope from the old side
    (1e-6 to 1.8e-6 rad from DOP853 for 4 of these 8 starts 1e-15 rad apart); with the slope
    re-evaluated past the switch every start stays within 7e-7 rad (measured: 5.2e-7)."""
    from scarasim import load_robot
    from scarasim.motion.trajectory import quintic

    robot = load_robot("scara600")
    ref = quintic(robot, [0.0, 0.5, 0.0, 0.0], [1.2, -0.6, 0.1, 2.0], 1.5, t_final=2.5)
    P = pk.pack(robot)
    breaks, coefs = (np.ascontiguousarray(a, dtype=float) for a in (ref.breaks, ref.coefs))
    f = pk.python_rhs(P, breaks, coefs)

    t = np.linspace(0.0, 2.5, 2501)
    x0 = initial_state(ref, P)
    tight = solve_ivp(f, (0.0, 2.5), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    errors = []
    for k in range(8):
        x = x0.copy()
        x[pk.X_Q] += k * 1e-15
        Y, status, *_ = pk.integrate(x, t, P, breaks, coefs, PLANT_RTOL, default_atol(P), 0.125,
                                     5_000_000, STATE_BOUND)
        assert status == pk.OK
        errors.append(np.max(np.abs(Y[:, [0, 1, 3]] - tight.y[[0, 1, 3]].T)))
    assert max(errors) < 7e-7, errors


def test_the_right_hand_side_without_reference_counting_equals_its_python_run():
    """rhs(), drives() and drive_side() are compiled without numba's reference counting
    (common.jit.jit_borrowing: 1.8x the kernel's speed); their compiled results equal the same
    functions run as Python (py_func, math's libm) bit for bit, and a whole run frees all
    that it allocates."""
    from scarasim import load_robot
    from scarasim.motion.trajectory import quintic

    robot = load_robot("scara600")
    ref = quintic(robot, [0.0, 0.5, 0.0, 0.0], [1.2, -0.6, 0.1, 2.0], 0.3, t_final=0.5)
    P = pk.pack(robot, thrust=(0.05, 20.0, 100.0))
    breaks, coefs = (np.ascontiguousarray(a, dtype=float) for a in (ref.breaks, ref.coefs))
    assert not pk.rhs.targetoptions["_nrt"] and not pk.drives.targetoptions["_nrt"]
    t = np.linspace(0.0, 0.5, 501)
    args = (t, P, breaks, coefs, PLANT_RTOL, default_atol(P), 0.125, 5_000_000, STATE_BOUND)
    Y, status, *_ = pk.integrate(initial_state(ref, P), *args)
    assert status == pk.OK
    assert left_by(lambda: pk.integrate(initial_state(ref, P), *args))[0] == (0, 0)
    rng = np.random.default_rng(5)
    for s in range(0, len(t), 5):  # the run's states, and some near rest (friction's tanh)
        x = Y[s] if s % 2 else Y[s] * np.r_[np.ones(4), rng.uniform(0, 1e-3, 20)]
        out = []
        for fn in (pk.rhs, pk.rhs.py_func):
            dx, M, v, sw = np.zeros(pk.NX), np.zeros((pk.NQ, pk.NQ)), np.zeros(pk.NV), \
                np.ones(pk.NSW)
            fn(t[s], x, P, breaks, coefs, dx, M, v, sw)
            out.append(np.concatenate([dx, v, sw]))
        assert np.array_equal(out[0].view(np.int64), out[1].view(np.int64)), s
    assert np.ptp(Y[:, pk.X_Q]) > 0.1  # the arm moved
