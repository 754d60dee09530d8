"""The stiff integrator (issue 15): the analytic Jacobian against central differences of the
right-hand side, the small numerics (LU, Hermite) against numpy, the output samples against
Reference.evaluate bit for bit, long holds at a step count the electrical mode no longer
bounds, the accuracy of RODAS4 against DOP853 at rtol = atol = 1e-12 (PID with anti-windup,
feed-forward, a trapezoidal multi-piece reference), and a thrust run handed to DP5."""

from __future__ import annotations

import numpy as np
import pytest

import scarasim
from scarasim.motion import scenarios, trajectory
from scarasim.sim import kernel, rodas
from scarasim.sim.simulation import simulate
from test_simulation import tight_reference


@pytest.fixture(scope="module")
def robot():
    return scarasim.load_robot("paper")


def _random_state(rng, ref, t, surface=None):
    """Anywhere (drives mostly clamped) or near the reference (drives mostly inside)."""
    x = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(0, 0.07, 1), rng.uniform(-5, 5, 3),
                        rng.uniform(-8, 8, 3), rng.uniform(-1e-3, 1e-3, 3)])
    if rng.random() < 0.5:
        qr, qdr, _ = ref.evaluate(t)
        x[:3] = qr[:3] + rng.normal(0, 2e-3, 3) * [1, 1, 0.2]
        x[3:6] = qdr[:3] + rng.normal(0, 0.02, 3)
    if surface is not None:  # keep clear of the plate surface (the thrust jumps there)
        x[2] = surface + rng.choice([-1, 1]) * rng.uniform(1e-3, 0.02)
    return x


def _central_jacobian(t, x, P, ref, nx, d=1e-6):
    J = np.empty((nx, nx))
    fp, fm = np.empty(kernel.NX), np.empty(kernel.NX)
    for m in range(nx):
        xp, xm = x.copy(), x.copy()
        step = d * max(1.0, abs(x[m]))
        xp[m] += step
        xm[m] -= step
        kernel.rhs(t, xp, P, ref.breaks, ref.coefs, fp)
        kernel.rhs(t, xm, P, ref.breaks, ref.coefs, fm)
        J[:, m] = (fp[:nx] - fm[:nx]) / (2 * step)
    fp_t, fm_t = np.empty(kernel.NX), np.empty(kernel.NX)
    kernel.rhs(t + 1e-7, x, P, ref.breaks, ref.coefs, fp_t)
    kernel.rhs(t - 1e-7, x, P, ref.breaks, ref.coefs, fm_t)
    return J, (fp_t[:nx] - fm_t[:nx]) / 2e-7


@pytest.mark.parametrize("options", [
    dict(),
    dict(rotor_coupling=False, external_force=(0.3, -0.2, 4.0)),
    dict(ki=(50.0, 80.0, 60000.0), thrust=(0.02, 8.0, 200.0), force_feedforward=True),
    dict(kp=(60.0, 50.0, 300.0), kd=(1.0, 1.0, 5.0), ki=(3000.0, 2000.0, 9e4),
         gravity_feedforward=True),
])
@pytest.mark.parametrize("aw", ["clamping", "back-calculation", "none"])
def test_jacobian_equals_central_differences(robot, options, aw):
    """Away from the clamp corners and the plate surface the analytic Jacobian and df/dt
    match central differences of rhs() (whose state and voltage clamps they differentiate)."""
    rob = robot.with_values({"controller.anti_windup": aw})
    ref = scenarios.paper_reference(robot, "paper-3")
    P = kernel.pack(rob, **options)
    nx = 12 if "ki" in options else 9
    surface = options.get("thrust", (None,))[0]
    rng = np.random.default_rng(3)
    checked = {0: 0, 1: 0}  # states with a drive inside / beyond its clamp
    for _ in range(120):
        t = rng.uniform(0.0, 2.6)
        x = _random_state(rng, ref, t, surface)
        f = np.empty(kernel.NX)
        sides = kernel.rhs_sides(t, x, P, ref.breaks, ref.coefs, f)
        gaps = [abs(kernel.clamp_gap(t, x, P, ref.breaks, ref.coefs, j, side))
                for j in range(3) for side in (1.0, -1.0)]
        if min(gaps) < 1.0:  # too near a corner for central differences
            continue
        J, ft = np.zeros((12, 12)), np.zeros(12)
        kernel.jacobian(t, x, f, P, ref.breaks, ref.coefs, nx, J, ft)
        Jn, ftn = _central_jacobian(t, x, P, ref, nx)
        np.testing.assert_allclose(J[:nx, :nx], Jn, rtol=1e-6, atol=1e-6 * np.abs(Jn).max())
        np.testing.assert_allclose(ft[:nx], ftn, rtol=1e-5, atol=1e-6 * max(1, np.abs(ftn).max()))
        checked[int(any(sides))] += 1
    assert checked[0] > 5 and checked[1] > 5, checked


def test_lu_and_hermite_against_numpy():
    rng = np.random.default_rng(0)
    for n in (3, 9, 12):
        A = rng.normal(size=(12, 12))
        b = rng.normal(size=12)
        G, piv = A.copy(), np.empty(12, np.int64)
        assert kernel_lu(G, n, piv)
        y = b.copy()
        rodas.lu_solve(G, n, piv, y)
        np.testing.assert_allclose(y[:n], np.linalg.solve(A[:n, :n], b[:n]), rtol=1e-10)
    singular = np.zeros((3, 3))
    assert not kernel_lu(singular, 3, np.empty(3, np.int64))
    # the cubic Hermite interpolant reproduces a cubic exactly
    p = np.polynomial.Polynomial([0.3, -1.0, 2.0, 0.7])
    t0, h = 0.4, 0.25
    x0, x1 = np.array([p(t0)]), np.array([p(t0 + h)])
    f0, f1 = np.array([p.deriv()(t0)]), np.array([p.deriv()(t0 + h)])
    out = np.empty(1)
    for th in (0.0, 0.3, 0.71, 1.0):
        rodas.hermite(x0, f0, x1, f1, h, th, 1, out)
        assert out[0] == pytest.approx(p(t0 + th * h), abs=1e-14)


def kernel_lu(G, n, piv):
    return rodas.lu_factor(G, n, piv)


def test_rodas4_tableau_order_conditions():
    """The coefficients (KPP's form of RODAS4) meet the eight order-4 conditions of a Rosenbrock
    method (Hairer & Wanner II, Table IV.7.1), after the change back to the classical form:
    Gamma = (I / gamma - C)^-1, alpha = A Gamma, b = M Gamma, beta = alpha + Gamma."""
    g, s = rodas.GAMMA, rodas.STAGES
    A, C = np.zeros((s, s)), np.zeros((s, s))
    A[:, :5], C[:, :5] = rodas.A, rodas.C
    Gam = np.linalg.inv(np.eye(s) / g - C)
    alpha = A @ Gam
    b = rodas.M @ Gam
    B = np.tril(alpha + Gam, -1)  # beta_ij, j < i
    bp = B.sum(1)
    c = alpha.sum(1)
    np.testing.assert_allclose(c, rodas.ALPHA, atol=1e-12)  # the stage times
    np.testing.assert_allclose(Gam.sum(1), rodas.GAMMAS, atol=1e-12)  # the f_t weights
    conditions = [
        (b.sum(), 1.0), (b @ bp, 0.5 - g), (b @ c ** 2, 1 / 3), (b @ B @ bp, 1 / 6 - g + g * g),
        (b @ c ** 3, 1 / 4), (b @ (c * (np.tril(alpha, -1) @ bp)), 1 / 8 - g / 3),
        (b @ B @ c ** 2, 1 / 12 - g / 3), (b @ B @ B @ bp, 1 / 24 - g / 2 + 1.5 * g * g - g ** 3),
    ]
    for got, want in conditions:
        assert got == pytest.approx(want, abs=1e-9)
    # stiffly accurate and L-stable: the solution is the last stage, R(inf) = 0
    np.testing.assert_allclose(b, np.r_[np.tril(alpha + Gam)[5, :5], g], atol=1e-12)


def _tight(P, ref, t):
    """DOP853 at rtol = atol = 1e-12 on rhs() with the parameter vector P."""
    return tight_reference(None, ref, t, P=P)


@pytest.mark.parametrize("aw, mode", [("clamping", "step"), ("back-calculation", "step"),
                                      ("none", "trapezoidal")])
def test_pid_runs_meet_the_targets(robot, aw, mode):
    """PID with each anti-windup rule (12 states integrated; the clamp saturates in a step) and a
    multi-piece trapezoidal move (the steps end at its breaks) against DOP853 1e-12."""
    rob = robot.with_values({"controller.type": "pid", "controller.anti_windup": aw,
                             "controller.ki": [400.0, 800.0, 60000.0]})
    q0, q1 = [0.232, 1.3521, 0.0, 0.0], [1.4695, 2.0944, 0.03, 0.0]
    ref = (trajectory.step(rob, q0, q1, t_final=2.0) if mode == "step"
           else trajectory.point_to_point(rob, q0, q1, t_final=2.0))
    res = simulate(rob, ref)
    assert res.success
    Y = _tight(kernel.pack(rob), ref, res.t)
    err = np.max(np.abs(res.array(["q1", "q2", "q3"]) - Y[:, :3]), axis=0)
    assert err[0] < 1e-6 and err[1] < 1e-6 and err[2] < 1e-8, err
    if mode == "step":
        assert max(res.summary["saturated_time_s"]) > 0.05  # the clamp and anti-windup acted


def test_a_long_hold_takes_few_steps_and_ends_at_the_hand_values(robot):
    """250 s of paper-3 (2.5 s of motion, then at rest): the explicit step was bounded at about
    1.27 ms (some 2e5 steps); the L-stable one is not.  The rest state is the PD law's by hand:
    i3 = -m3 g / (k3 eta3 KT) = -1.252340 A, e3 = R i3 / Kp3 = -1.461064 mm."""
    ref = scenarios.paper_reference(robot, "paper-3")
    res = simulate(robot, ref, t_end=250.0, dt_out=0.1)
    assert res.success
    assert res.summary["n_steps"] < 2000  # 250 s / 1.27 ms = 197 000 for the explicit step
    i3 = -0.4 * 9.81 / ((2 / 0.030) * 1.0 * 0.047)
    assert res["i3"][-1] == pytest.approx(i3, rel=1e-9)
    assert res.summary["final_error_d3_m"] == pytest.approx(3.5 * i3 / 3000.0, rel=1e-9)
    Y = _tight(kernel.pack(robot), ref, res.t[res.t <= 10.0])
    err = np.max(np.abs(res.array(["q1", "q2", "q3"])[: len(Y)] - Y[:, :3]), axis=0)
    assert err[0] < 1e-6 and err[1] < 1e-6 and err[2] < 1e-8, err


def test_a_thrust_run_is_integrated_by_dp5(robot):
    """With a drilling thrust the kernel hands the run to the explicit integrator, unchanged."""
    ref = scenarios.paper_reference(robot, "paper-1")
    P = kernel.pack(robot, thrust=(0.0005, 2.0, 50.0))
    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    t = np.linspace(0.0, 1.0, 101)
    args = (x0, t, P, ref.breaks, ref.coefs, 1e-7, np.full(12, 1e-9), 0.05, 10**6, 1e6)
    a, b = kernel.integrate(*args), kernel.integrate_dp5(*args)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[4] == b[4] and a[5] == b[5]


def test_zero_gains_hold_the_feed_forward_voltage(robot):
    """kp = kd = ki = 0: the applied voltage is clamp(V_ff, +-Vs) (the sampled-servo use of
    integrate_into), and each motor current then follows L di/dt = V - R i - Ke k qd."""
    P = kernel.pack(robot, kp=(0.0, 0.0, 0.0), kd=(0.0, 0.0, 0.0), ki=(0.0, 0.0, 0.0))
    for j, v in enumerate((3.0, -30.0, -4.0)):  # -30 V is beyond the clamp
        P[kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_VFF] = v
    ref = scenarios.paper_reference(robot, "paper-3")
    t = np.linspace(0.0, 0.05, 51)
    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    Y, status, *_ = kernel.integrate(x0, t, P, ref.breaks, ref.coefs, 1e-9,
                                     np.full(12, 1e-12), 0.01, 10**6, 1e6)
    assert status == kernel.OK
    V, _ = kernel.outputs(t, Y, P, ref.breaks, ref.coefs)
    np.testing.assert_array_equal(V, np.tile([3.0, -24.0, -4.0], (len(t), 1)))
    np.testing.assert_allclose(Y[:, :9], _tight(P, ref, t)[:, :9], rtol=0, atol=1e-7)


@pytest.mark.parametrize("case, mode", [("paper-3", "quintic"), ("paper-2", "step")])
def test_reference_samples_are_evaluate_bit_for_bit(robot, case, mode):
    from scarasim.sim.simulation import _ideal_path, _reference_samples

    ref = scenarios.paper_reference(robot, case, mode=mode)
    t = np.concatenate([[-0.5], np.linspace(0.0, 3.0, 3001), [1e3]])  # outside the breaks too
    q, qd = _reference_samples(ref, t)
    qe, qde, _ = ref.evaluate(t)
    np.testing.assert_array_equal(q, qe)
    np.testing.assert_array_equal(qd, qde)
    np.testing.assert_array_equal(_ideal_path(ref), ref.ideal_path())


def test_max_path_deviation_is_the_largest_distance():
    """The pruned maximum equals the largest of all the distances, exactly, on random curves
    and clouds with long runs of points at rest (as a run's hold), NaN included."""
    from scarasim.sim.metrics import max_path_deviation, path_deviation

    rng = np.random.default_rng(9)
    for trial in range(30):
        m, n = int(rng.integers(2, 2000)), int(rng.integers(1, 3000))
        s = np.sort(rng.random(m))
        path = np.column_stack([np.cos(5 * s) * 0.25, np.sin(3 * s) * 0.2])
        pts = path[rng.integers(0, m, n)] + rng.normal(0, 10 ** rng.uniform(-7, -1), (n, 2))
        rest = int(rng.integers(0, n))
        pts[rest:] = pts[rest] + rng.normal(0, 1e-9, (n - rest, 2))  # at rest, jitter only
        if trial % 7 == 6:
            pts[rng.integers(0, n)] = np.nan
        want = np.max(path_deviation(path, pts))
        got = max_path_deviation(path, pts)
        assert (got == want) or (np.isnan(got) and np.isnan(want)), (got, want)


def test_the_rodas4_loop_runs_without_reference_counting_and_frees_what_it_allocates(robot):
    """kernel.rodas_loop (and the thrust's thrust_kernel.thrust_loop) is compiled without numba's reference counting (jit_borrowing: 1.5x
    paper-3's integration, the same bits: tests/test_batch_and_compiled.py compares it with
    plain Python); a run frees all that it allocates, and a run in chunks allocates per chunk,
    not per step."""

    from _nrt import left_by

    assert not kernel.rodas_loop.targetoptions["_nrt"]
    ref = scenarios.paper_reference(robot, "paper-3")
    P = kernel.pack(robot)
    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    breaks, coefs = (np.ascontiguousarray(a, dtype=float) for a in (ref.breaks, ref.coefs))
    made = []
    for t_end in (0.5, 2.5):  # 5x the steps
        t = np.linspace(0.0, t_end, int(round(t_end * 1000)) + 1)
        args = (x0, t, P, breaks, coefs, 1e-7, np.full(kernel.NX, 1e-9), 0.02, 10**6, 1e6)
        kernel.integrate(*args)  # (compiled first)
        def check(out):
            assert out[1] == kernel.OK and out[-2] > 50

        left, count = left_by(lambda: kernel.integrate(*args), check)
        assert left == (0, 0)
        made.append(count)
    assert made[0] == made[1], made
    # the drilling thrust's loop (sim/thrust_kernel.py) likewise, with the contact engaged
    from scarasim.sim import thrust_kernel

    assert not thrust_kernel.thrust_loop.targetoptions["_nrt"]
    P = kernel.pack(robot, thrust=(0.0005, 20.0, 200.0))
    args = (x0, t, P, breaks, coefs, 1e-7, np.full(kernel.NX, 1e-9), 0.02, 10**6, 1e6)
    Y = thrust_kernel.integrate_thrust(*args)[0]
    assert left_by(lambda: thrust_kernel.integrate_thrust(*args))[0] == (0, 0)
    assert np.nanmax(Y[:, 2]) == 0.0005  # it rested on the plate
