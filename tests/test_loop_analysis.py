"""Loop analysis: the linearized loop against the compiled right-hand side, margins against
python-control and hand values, the delay, the `loop` command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

control = pytest.importorskip("control")

from scarasim import load_robot  # noqa: E402
from scarasim.common.errors import InputError  # noqa: E402
from scarasim.motion.reference import hold  # noqa: E402
from scarasim.sim import kernel  # noqa: E402
from scarasim.sim.linearize import controller, linearize, plant  # noqa: E402
from scarasim.sim.loop_analysis import analyze_loop, margins  # noqa: E402

POSE = [0.3, 0.5, 0.02]


@pytest.fixture(scope="module")
def paper():
    return load_robot("paper")


@pytest.fixture(scope="module")
def pid(paper):
    return paper.with_values({"controller.type": "pid", "controller.ki": [40.0, 60.0, 900.0]})


def equilibrium(robot, q0, P):
    """The loop's rest state with the reference held at q0: statics by hand (joints 1, 2 carry
    no load; the quill's drive holds m3 g, a PD through a droop, a PID through its integral)."""
    o = kernel.P_DRIVE + 2 * kernel.P_STRIDE
    i3 = -P[kernel.P_G3] / P[o + kernel.D_KETAKT]
    v3 = P[o + kernel.D_R] * i3 - P[o + kernel.D_VFF]
    x = np.zeros(kernel.NX)
    x[:3] = q0
    x[8] = i3
    if P[o + kernel.D_KI] > 0.0:
        x[11] = v3 / P[o + kernel.D_KI]
    else:
        x[2] = q0[2] - v3 / P[o + kernel.D_KP]
    return x


def fd_jacobian(robot, q0):
    P = kernel.pack(robot)
    ref = hold(robot, list(q0) + [0.0], 1.0)
    x0 = equilibrium(robot, np.asarray(q0), P)
    dx = np.empty(kernel.NX)
    n = 12 if np.any(P[[kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_KI
                        for j in range(3)]] > 0) else 9  # a PD integrates no z
    kernel.rhs(0.5, x0, P, ref.breaks, ref.coefs, dx)
    assert np.max(np.abs(dx[:n])) < 1e-9  # it is the equilibrium
    J = np.empty((n, n))
    for m in range(n):
        h = 1e-6 * max(1.0, abs(x0[m]))
        xp, xm = x0.copy(), x0.copy()
        xp[m] += h
        xm[m] -= h
        fp, fm = np.empty(kernel.NX), np.empty(kernel.NX)
        kernel.rhs(0.5, xp, P, ref.breaks, ref.coefs, fp)
        kernel.rhs(0.5, xm, P, ref.breaks, ref.coefs, fm)
        J[:, m] = (fp[:n] - fm[:n]) / (2 * h)
    return J


def _match(a, b):
    a, b = np.sort_complex(a), np.sort_complex(b)
    return np.max(np.abs(a - b) / np.abs(b))


@pytest.mark.parametrize("which", ["pd", "pid"])
@pytest.mark.parametrize("q0", [POSE, [-1.0, 2.0, 0.07]])
def test_poles_are_the_eigenvalues_of_the_compiled_loops_jacobian(paper, pid, which, q0):
    robot = paper if which == "pd" else pid
    poles = linearize(robot, q0).poles()
    eig = np.linalg.eigvals(fd_jacobian(robot, q0))
    assert len(poles) == (9 if which == "pd" else 12)
    assert _match(poles, eig) < 1e-6


def test_poles_move_with_the_pose_through_the_mass_matrix(paper):
    """theta2 changes M (c2 terms): the poles must follow; theta1 and d3 do not enter M."""
    base = np.sort_complex(linearize(paper, [0.0, 0.0, 0.02]).poles())
    same = np.sort_complex(linearize(paper, [1.0, 0.0, 0.06]).poles())
    other = np.sort_complex(linearize(paper, [0.0, 2.0, 0.02]).poles())
    assert np.allclose(base, same, rtol=1e-12)
    assert np.max(np.abs(base - other)) > 1.0


def test_unit_dc_gain_with_integral_action_and_droop_free_pd_in_the_linear_model(pid, paper):
    """r -> q at s = 0: the linear model is the deviation from equilibrium, so each joint
    follows its reference with gain 1 (PD: Kp e = R i with no load on the deviation)."""
    for robot in (paper, pid):
        G = linearize(robot, POSE).dcgain()
        assert np.allclose(G, np.eye(3), atol=1e-9)


def test_closed_loop_of_one_joint_equals_feedback_of_its_open_loop(paper):
    """T = L/(1+L) with L = C P (the other joints closed) is the linearized loop's r_j -> q_j."""
    sys = linearize(paper, POSE)
    for j in range(3):
        L = controller(paper, j + 1) * plant(paper, POSE, j + 1)
        T = control.feedback(L, 1)
        for f in (0.3, 5.0, 40.0, 300.0):
            s = 2j * math.pi * f
            direct = complex(control.ss2tf(sys[j, j])(s))
            assert abs(complex(T(s)) - direct) < 1e-9 * max(1.0, abs(direct))


def test_margins_of_a_known_transfer_function_against_python_control():
    s = control.tf("s")
    L0 = 10 / (s * (s + 1) * (s + 5))
    f = lambda w: np.array([complex(L0(1j * x)) for x in np.atleast_1d(w)])  # noqa: E731
    m = margins(f, np.logspace(-2, 3, 800))
    gm, pm, wp, wc = control.margin(L0)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=1e-9)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(3.0), abs=1e-9)  # hand: 30/10
    assert m.phase_margin_deg == pytest.approx(pm, abs=1e-8)
    assert m.crossover == pytest.approx(wc, rel=1e-9)
    assert m.phase_crossover == pytest.approx(math.sqrt(5.0), rel=1e-9)  # hand: w^2 = 5


def test_margins_of_an_integrator_with_a_delay_by_hand():
    """L = K e^{-s Td} / s: crossover at w = K, phase margin 90 - K Td (deg), phase crossover
    at w Td = pi/2 with gain margin 20 log10(pi / (2 K Td))."""
    K, Td = 50.0, 4e-3
    f = lambda w: K * np.exp(-1j * np.atleast_1d(w) * Td) / (1j * np.atleast_1d(w))  # noqa
    m = margins(f, np.logspace(-1, 4, 1000))
    assert m.crossover == pytest.approx(K, rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(90.0 - math.degrees(K * Td), abs=1e-8)
    assert m.phase_crossover == pytest.approx(math.pi / (2 * Td), rel=1e-9)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(math.pi / (2 * K * Td)), abs=1e-8)


def test_paper_loops_against_python_control_and_the_delay_costs_w_td(paper):
    for j in (1, 2, 3):
        rep = analyze_loop(paper, j, POSE, delay_s=0.0)
        L = controller(paper, j) * plant(paper, POSE, j)
        _, pm, _, wc = control.margin(L)
        assert rep.phase_margin_deg == pytest.approx(pm, abs=1e-6)
        assert rep.crossover_hz == pytest.approx(wc / (2 * math.pi), rel=1e-8)
        assert rep.bandwidth_hz == pytest.approx(
            control.bandwidth(control.feedback(L, 1)) / (2 * math.pi), rel=1e-6)
        late = analyze_loop(paper, j, POSE, delay_s=1e-3)
        assert late.crossover_hz == pytest.approx(rep.crossover_hz, rel=1e-9)
        assert late.phase_margin_deg == pytest.approx(
            rep.phase_margin_deg - 360.0 * rep.crossover_hz * 1e-3, abs=1e-6)
        assert math.isfinite(late.gain_margin_db) and late.gain_margin_db > 0


@pytest.mark.parametrize("bad, match", [
    (dict(joint=4), "joint must be 1, 2 or 3"),
    (dict(joint=True), "joint must be 1, 2 or 3"),
    (dict(q0=[0.0, math.nan, 0.0]), "pose must be 3 or 4 finite"),
    (dict(q0=[0.0, 0.0]), "pose must be 3 or 4 finite"),
    (dict(delay_s=-1.0), "delay must be a finite number >= 0"),
])
def test_bad_inputs_name_what_is_allowed(paper, bad, match):
    kw = dict(joint=1, q0=POSE) | bad
    with pytest.raises(InputError, match=match):
        analyze_loop(paper, kw.pop("joint"), kw.pop("q0"), **kw)


def test_loop_command_json_and_figure(tmp_path, capsys):
    from scarasim.cli.main import main

    assert main(["loop", "--joint", "2", "--pose", "0.3", "0.5", "0.02", "--json",
                 "--out", str(tmp_path / "o")]) == 0
    data = json.loads(capsys.readouterr().out)
    rep = analyze_loop(load_robot("paper"), 2, POSE)
    assert data["phase_margin_deg"] == pytest.approx(rep.phase_margin_deg, abs=1e-9)
    assert data["bandwidth_hz"] == pytest.approx(rep.bandwidth_hz, rel=1e-9)
    assert "gain_margin_db" in data
    assert (tmp_path / "o" / "bode.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "o" / "loop.json").read_text()) == data


def test_loop_command_refuses_a_pose_outside_the_limits(capsys):
    from scarasim.cli.main import main

    assert main(["loop", "--joint", "1", "--pose", "9", "0", "0"]) == 2
    assert "outside the joint limits" in capsys.readouterr().err


def test_linearize_is_public_and_offers_currents_and_both_reference_inputs(paper):
    import scarasim

    sys = scarasim.linearize(paper, POSE, outputs=("position", "current"),
                             reference="position+velocity")
    assert sys.ninputs == 6 and sys.noutputs == 6
    assert list(sys.output_labels) == ["q1", "q2", "q3", "i1", "i2", "i3"]
    # a quill held still draws no extra current at DC: i3 follows the reference with gain 0
    assert abs(control.dcgain(sys[5, 2])) < 1e-9
    with pytest.raises(InputError, match="reference"):
        scarasim.linearize(paper, POSE, reference="speed")
    with pytest.raises(InputError, match="outputs"):
        scarasim.linearize(paper, POSE, outputs=("torque",))


def test_a_sampled_pd_adds_half_a_sample_and_its_computation_delay(paper):
    """ZOH: T/2 on average; with delay = true one more sample (T = 1 ms here)."""
    from scarasim.sim.loop_analysis import controller_delay

    hold = paper.with_values({"controller.sample_rate": 1000.0})
    late = paper.with_values({"controller.sample_rate": 1000.0, "controller.delay": True})
    assert controller_delay(paper) == 0.0
    assert controller_delay(hold) == pytest.approx(0.5e-3, rel=1e-12)
    assert controller_delay(late) == pytest.approx(1.5e-3, rel=1e-12)
    base = analyze_loop(paper, 1, POSE)
    rep = analyze_loop(late, 1, POSE)
    assert rep.delay_s == pytest.approx(1.5e-3)
    assert rep.phase_margin_deg == pytest.approx(
        base.phase_margin_deg - 360.0 * base.crossover_hz * 1.5e-3, abs=1e-6)


def _cascade_robot(paper, **controller):
    from scarasim import robot_from_dict

    data = paper.to_dict()
    data["controller"] = {"type": "cascade", **controller}
    return robot_from_dict(data)


def test_cascade_poles_are_the_jacobian_eigenvalues_of_its_continuous_laws(paper):
    """An independent nonlinear right-hand side of the cascade's laws (servo.py without the
    clamps, in continuous time) around its rest state: the linear model's poles are its
    Jacobian's eigenvalues."""
    from scarasim.model.controller_file import cascade_gains
    from scarasim.model.dynamics import forward_dynamics

    robot = _cascade_robot(paper)
    g = cascade_gains(robot)
    q0 = np.array(POSE)
    dr = robot.drives

    def f(x):
        q, w, i, zv, zi = x[0:3], x[3:6], x[6:9], x[9:12], x[12:15]
        ew = np.array(g.position) * (q0 - q) - w
        ic = np.array(g.velocity) * ew + np.array(g.velocity_integral) * zv
        ei = ic - i
        v_minus_emf = np.array(g.current) * ei + np.array(g.current_integral) * zi
        tau = np.array([d.k * (d.efficiency * d.KT * i[j] - d.B * d.k * w[j])
                        for j, d in enumerate(dr)])
        qdd = forward_dynamics(robot, np.r_[q, 0.0], np.r_[w, 0.0], tau)
        di = (v_minus_emf - np.array([d.R for d in dr]) * i) / np.array([d.L for d in dr])
        return np.concatenate([w, qdd, di, ew, ei])

    x0 = np.zeros(15)
    x0[:3] = q0
    d3 = dr[2]
    # gravity (in forward_dynamics' bias) is held by a constant current: tau3 = -m3 g
    x0[8] = -robot.links.quill.mass * robot.gravity / (d3.k * d3.efficiency * d3.KT)
    x0[14] = d3.R * x0[8] / g.current_integral[2]  # the current PI holds it: L i' = 0
    x0[11] = x0[8] / g.velocity_integral[2]  # and the velocity PI commands it
    assert np.max(np.abs(f(x0))) < 1e-9
    J = np.empty((15, 15))
    for m in range(15):
        h = 1e-6 * max(1.0, abs(x0[m]))
        e = np.zeros(15)
        e[m] = h
        J[:, m] = (f(x0 + e) - f(x0 - e)) / (2 * h)
    poles = linearize(robot, POSE).poles()
    assert len(poles) == 15
    assert _match(poles, np.linalg.eigvals(J)) < 1e-6


def test_cascade_open_loop_closes_to_its_position_loop(paper):
    """feedback(Kp G, 1) is the closed cascade from r_j (no velocity feed-forward) to q_j."""
    from scarasim.sim.cascade_linear import cascade_matrices
    from scarasim.sim.loop_analysis import open_loop_function

    robot = _cascade_robot(paper)
    A, B, _ = cascade_matrices(robot, POSE)
    for j in range(3):
        L = open_loop_function(robot, POSE, j + 1)
        T = control.feedback(L.rational, 1)
        direct = control.ss(A, B[:, [j]], np.eye(15)[[j]], 0.0)
        for f in (0.5, 20.0, 150.0):
            s = 2j * math.pi * f
            assert abs(complex(T(s)) - complex(direct(s))) < 1e-9 * max(1.0,
                                                                       abs(complex(direct(s))))


def test_cascade_linear_model_predicts_the_sampled_servo_at_a_high_rate(paper):
    """The real sampled cascade (sim/servo.py) at 40 kHz on a 1 urad step of joint 1 (small:
    no clamp acts) follows the linear model's step response within 3 % of the step."""
    from scarasim.motion.reference import step
    from scarasim.sim.cascade_linear import cascade_matrices

    robot = _cascade_robot(paper, sample_rate=40000.0, gravity_feedforward=True)
    q0 = POSE + [0.0]
    q1 = [POSE[0] + 1e-6, POSE[1], POSE[2], 0.0]
    res = scarasim_simulate(robot, step(robot, q0, q1, t_final=0.12), dt_out=1e-4)
    assert res.success
    A, B, _ = cascade_matrices(robot, POSE)
    lin = control.forced_response(control.ss(A, B[:, [0]], np.eye(15)[[0]], 0.0), T=res.t,
                                  U=np.full(len(res.t), 1e-6))
    dev = res["q1"] - POSE[0]
    assert np.max(np.abs(dev - np.ravel(lin.outputs))) < 0.03 * 1e-6
    assert np.max(dev) > 0.9e-6  # it did move


def test_cascade_margins_shrink_with_the_delay(paper):
    fast = analyze_loop(_cascade_robot(paper), 1, POSE, delay_s=0.0)
    late = analyze_loop(_cascade_robot(paper), 1, POSE, delay_s=1e-3)
    assert late.crossover_hz == pytest.approx(fast.crossover_hz, rel=1e-9)
    assert late.phase_margin_deg == pytest.approx(
        fast.phase_margin_deg - 360.0 * fast.crossover_hz * 1e-3, abs=1e-6)
    with pytest.raises(InputError, match="cascade"):
        plant(_cascade_robot(paper), POSE, 1)


def scarasim_simulate(robot, ref, **kw):
    from scarasim import simulate

    return simulate(robot, ref, **kw)


# ------------------------------------------------------------ the sampled cascade (issue #14)

def _python_control_sampled_cascade(robot, j: int, T: float, delay: bool):
    """The single-rate sampled cascade built independently with python-control: the plant
    (rigid body at POSE by robot.mass_matrix, the drives by their hand constants) discretized by
    c2d zoh, each PI summed by the rectangle rule (z_{k+1} = z_k + T e_k, the output from z_k),
    each loop's output one sample late with ``delay``; joint j's position loop opened at the
    velocity command u: u -> Kp_j q_j."""
    from scarasim.model.controller_file import cascade_gains

    dr = robot.drives
    c = np.array([d.k * d.efficiency * d.KT for d in dr])
    damp = np.array([d.B * d.k ** 2 for d in dr])
    emf = np.array([d.Ke * d.k for d in dr])
    R, L = np.array([d.R for d in dr]), np.array([d.L for d in dr])
    Mi = np.linalg.inv(robot.mass_matrix(np.r_[POSE, 0.0]))
    A = np.zeros((9, 9))
    A[0:3, 3:6], A[3:6, 3:6], A[3:6, 6:9] = np.eye(3), -Mi * damp, Mi * c
    A[6:9, 3:6], A[6:9, 6:9] = np.diag(-emf / L), np.diag(-R / L)
    B = np.vstack([np.zeros((6, 3)), np.diag(1 / L)])
    names = lambda p: [f"{p}{k}" for k in range(3)]  # noqa: E731
    blocks = [control.c2d(control.ss(A, B, np.eye(9), 0, inputs=names("v"),
                                     outputs=names("q") + names("w") + names("i")), T, "zoh")]
    static = lambda D, i, o: control.ss([], [], [], D, inputs=i, outputs=o, dt=T)  # noqa: E731
    pi = lambda kp, ki, i, o: control.ss(1.0, T, ki, kp, inputs=i, outputs=o, dt=T)  # noqa
    late = lambda i, o: (control.ss(0.0, 1.0, 1.0, 0.0, inputs=i, outputs=o, dt=T) if delay
                         else static([[1.0]], i, o))  # noqa: E731
    g = cascade_gains(robot)
    for k in range(3):
        if k == j:
            blocks.append(static([[1.0, -1.0]], [f"u{k}", f"w{k}"], [f"ew{k}"]))
        else:
            blocks.append(static([[-g.position[k], -1.0]], [f"q{k}", f"w{k}"], [f"ew{k}"]))
        blocks += [pi(g.velocity[k], g.velocity_integral[k], [f"ew{k}"], [f"ic{k}"]),
                   late([f"ic{k}"], [f"ich{k}"]),
                   static([[1.0, -1.0]], [f"ich{k}", f"i{k}"], [f"ei{k}"]),
                   pi(g.current[k], g.current_integral[k], [f"ei{k}"], [f"vpi{k}"]),
                   static([[1.0, emf[k]]], [f"vpi{k}", f"w{k}"], [f"vc{k}"]),
                   late([f"vc{k}"], [f"v{k}"])]
    loop = control.interconnect(blocks, inplist=[f"u{j}"], outlist=[f"q{j}"], dt=T)
    return g.position[j] * loop


@pytest.mark.parametrize("rate, delay", [(8000.0, False), (8000.0, True), (2000.0, True)])
def test_sampled_cascade_margins_equal_python_controls_of_its_c2d_loop(paper, rate, delay):
    """`scarasim loop`'s sampled cascade against the loop python-control discretizes: the
    frequency responses agree to 1e-10 and the margins (python-control's stability_margins on
    that loop's frequency response up to Nyquist; its "poly" method loses the 15-21 state
    loop's polynomials to rounding) to 1e-6."""
    from scarasim.sim.loop_analysis import sampled_open_loop_function

    robot = _cascade_robot(paper, sample_rate=rate, delay=delay)
    T = 1.0 / rate
    # 5000 points: python-control's margins on this grid meet ours within 2e-10 (with 20000,
    # 5e-13; its spline through the points at 2000 still within 3e-9): far inside the 1e-6
    w = np.logspace(math.log10(2 * math.pi * 0.01), math.log10(math.pi / T), 5000)
    for j in range(3):
        ref = _python_control_sampled_cascade(robot, j, T, delay)
        ours = sampled_open_loop_function(robot, POSE, j + 1)
        probe = 2 * math.pi * np.array([0.5, 30.0, 300.0, 0.45 * rate])
        theirs = np.array([complex(ref(np.exp(1j * x * T))) for x in probe])
        assert np.max(np.abs(ours(probe) - theirs) / np.abs(theirs)) < 1e-10
        fr = control.frequency_response(ref, w)
        gm, pm, _, wpc, wgc, _ = control.stability_margins(
            (fr.magnitude, np.degrees(fr.phase), fr.omega))
        rep = analyze_loop(robot, j + 1, POSE)
        assert rep.model == "sampled" and rep.sample_rate_hz == rate and rep.delay_s == 0.0
        assert rep.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=1e-6)
        assert rep.phase_margin_deg == pytest.approx(pm, abs=1e-6)
        assert rep.crossover_hz == pytest.approx(wgc / (2 * math.pi), rel=1e-6)
        assert rep.phase_crossover_hz == pytest.approx(wpc / (2 * math.pi), rel=1e-6)


def _held_then_step(robot, j: int, h: float, t_step: float, t_final: float):
    """At rest at POSE until t_step, then joint j's reference h higher (h = 0: the rest run)."""
    from scarasim.motion.reference import Reference, constant_piece

    q0 = np.array(POSE + [0.0])
    q1 = q0.copy()
    q1[j] += h
    return Reference(breaks=np.array([0.0, t_step, t_final]),
                     coefs=np.concatenate([constant_piece(q0), constant_piece(q1)]),
                     q_start=q0, kind="step", t_final=t_final)


@pytest.mark.parametrize("controller", [
    dict(sample_rate=8000.0),
    dict(sample_rate=8000.0, current_sample_rate=40000.0, delay=True),
])
def test_sampled_cascade_model_predicts_the_sampled_servo_at_its_instants(paper, controller):
    """The sampled servo (sim/servo.py) on a 1 urad (1 um) step of each joint, saturation
    inactive, minus the same run without the step (the start's own settling of the gravity
    current), against the lifted model's step response at the position loop's instants: within
    1e-4 of the step.  The continuous model (inner loops continuous) misses by 0.3 % at
    8 kHz single-rate, more than 10 times as much: the sampling is what the model adds."""
    from scarasim.sim.cascade_linear import cascade_matrices, sampled_matrices

    robot = _cascade_robot(paper, gravity_feedforward=True, **controller)
    m = sampled_matrices(robot, POSE)
    h, t_step, n = 1e-6, 0.01, 600
    T = m.T
    t = np.arange(n) * T
    A, B, _ = cascade_matrices(robot, POSE)
    for j in range(3):
        runs = [scarasim_simulate(robot, _held_then_step(robot, j, step, t_step, t[-1]),
                                  dt_out=T) for step in (h, 0.0)]
        assert all(r.success for r in runs)
        dev = runs[0][f"q{j + 1}"] - runs[1][f"q{j + 1}"]
        X, lifted = np.zeros(m.Phi.shape[0]), np.empty(n)
        r = np.zeros(3)
        for k in range(n):
            lifted[k] = (m.C @ X)[j]
            r[j] = h if k >= round(t_step / T) else 0.0
            X = m.Phi @ X + m.Gr @ r
        assert np.max(np.abs(dev - lifted)) < 1e-4 * h
        assert np.max(dev) > 0.9 * h  # it did move
        cont = control.forced_response(control.ss(A, B[:, [j]], np.eye(15)[[j]], 0.0), T=t,
                                       U=np.where(t >= t_step, h, 0.0))
        if "current_sample_rate" not in controller:
            assert np.max(np.abs(dev - np.ravel(cont.outputs))) > 1e-3 * h


def test_a_gain_margin_at_the_nyquist_frequency_by_hand():
    """L(z) = K T / (z - 1) (a sampled integrator): real and negative at z = -1, |L| = K T / 2,
    so the gain margin is 2 / (K T) there (the closed-loop pole 1 - K T reaches -1)."""
    K, T = 400.0, 1e-3
    L = lambda w: K * T / (np.exp(1j * np.atleast_1d(w) * T) - 1.0)  # noqa: E731
    w = np.logspace(-1, math.log10(math.pi / T), 400)
    m = margins(L, w, nyquist=math.pi / T)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(2 / (K * T)), abs=1e-9)
    assert m.phase_crossover == pytest.approx(math.pi / T, rel=1e-12)


def test_loop_command_reports_the_sampled_cascade(tmp_path, capsys):
    from scarasim.cli.main import main

    robot = tmp_path / "cascade.toml"
    text = (load_robot("paper").source and open(load_robot("paper").source).read())
    robot.write_text(text.split("[controller]")[0] + "[controller]\ntype = \"cascade\"\n"
                     "sample_rate = 4000\ndelay = true\n")
    assert main(["loop", "--robot", str(robot), "--joint", "2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    rep = analyze_loop(load_robot(str(robot)), 2, d["pose"])
    assert d["model"] == "sampled" and d["sample_rate_hz"] == 4000.0
    assert d["gain_margin_db"] == pytest.approx(rep.gain_margin_db, rel=1e-12)
    assert main(["loop", "--robot", str(robot), "--joint", "2", "--delay", "0.001",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["model"] == "continuous"
    assert main(["loop", "--robot", str(robot), "--joint", "2"]) == 0
    assert "sampled cascade at 4000 Hz" in capsys.readouterr().out
