"""The sampled loop (sim/servo.py) against independent computations.

* an independent sampled PD written here in numpy, whose plant is integrated between the same
  instants by scipy DOP853 at rtol = atol = 1e-12 with the same held voltages: 1e-6 rad;
* a P current loop's sampled-data pole against the hand value z = a - (1 - a) Kc / R with
  a = exp(-R T / L) (ZOH on a first-order plant), and with the one-sample delay the recurrence
  e[k+2] = a e[k+1] - (1 - a) Kc / R e[k];
* encoder readings are multiples of the count step; a Python law equals the built-in one.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from scarasim.common.jit import COMPILED
from scarasim.model.robot import robot_from_dict
from scarasim.motion import scenarios, trajectory
from scarasim.sim import held, kernel, servo, servo_run
from scarasim.sim.simulation import simulate

RATE = 2000.0  # Hz: few enough intervals for the scipy reference
CURRENT_RATE = 20000.0  # Hz: T = 0.14 L/R, a current pole z = 0.80 that decays slowly
T_END = 0.3


def _sampled(robot, **keys):
    data = robot.to_dict()
    data["controller"].update(keys)
    return robot_from_dict(data, source="test")


def _reference_pd(robot, ref, rate, t_end, delay=False, counts=None):
    """The sampled PD of docs/control.md written out in numpy, its plant (kernel.rhs with the
    gains at zero: the voltage V = P[D_VFF]) integrated by DOP853 between the instants."""
    P = kernel.pack(robot)
    Pp = servo.plant_parameters(P)
    kp, kd = np.array(robot.controller.kp), np.array(robot.controller.kd)
    vs = np.array([d.Vs for d in robot.drives])
    step = (np.array([2 * math.pi / (d.k * counts) for d in robot.drives]) if counts
            else None)
    T = 1.0 / rate
    n = int(round(t_end / T))
    x = np.zeros(kernel.NX)
    x[:3] = ref.q_start[:3]
    breaks, coefs = ref.breaks, ref.coefs
    dx = np.empty(kernel.NX)
    q_prev = np.round(x[:3] / step) * step if counts else None
    held = None
    states = [x.copy()]
    for k in range(n):
        t = k * T
        qr, qdr, _ = ref.evaluate(np.array([t]))
        if counts:
            q = np.round(x[:3] / step) * step
            qd = (q - q_prev) / T
            q_prev = q
        else:
            q, qd = x[:3], x[3:6]
        v = np.clip(kp * (qr[0, :3] - q) + kd * (qdr[0, :3] - qd), -vs, vs)
        applied = v if (held is None or not delay) else held
        held = v
        for j in range(3):
            Pp[kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_VFF] = applied[j]

        def f(tt, y):
            kernel.rhs(tt, y, Pp, breaks, coefs, dx)
            return dx.copy()

        sol = solve_ivp(f, (t, t + T), x, method="DOP853", rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1].copy()
        x[9:] = 0.0
        states.append(x.copy())
    return np.arange(n + 1) * T, np.array(states)


@pytest.fixture(scope="module")
def paper3(paper):
    return scenarios.paper_reference(paper, "paper-3")


@pytest.mark.parametrize("delay, counts", [(False, None), (True, None), (False, 4096)])
def test_sampled_pd_matches_dop853_between_the_same_samples(paper, paper3, delay, counts):
    keys = dict(sample_rate=RATE, delay=delay)
    if counts:
        keys["encoder_counts"] = counts
    robot = _sampled(paper, **keys)
    res = simulate(robot, paper3, t_end=T_END, dt_out=1.0 / RATE)
    t_ref, X = _reference_pd(paper, paper3, RATE, T_END, delay=delay, counts=counts)
    assert res.t == pytest.approx(t_ref, abs=1e-15)
    for j in range(3):
        assert np.max(np.abs(res[f"q{j + 1}"] - X[:, j])) < 1e-6
    assert np.max(np.abs(res["i1"] - X[:, 6])) < 1e-5
    # the loop did move: tracking a real reference, voltages up to the clamp
    assert np.ptp(res["q1"]) > 0.1


def test_sampled_pd_at_8khz_is_close_to_the_continuous_pd(paper, paper3):
    cont = simulate(paper, paper3)
    samp = simulate(_sampled(paper, sample_rate=8000.0), paper3)
    # the ZOH at 8 kHz delays the loop by about T/2 = 62.5 us: the same run within 1e-4 rad
    assert np.max(np.abs(samp["q1"] - cont["q1"])) < 1e-4
    assert samp.summary["max_tracking_error_theta1_rad"] == pytest.approx(
        cont.summary["max_tracking_error_theta1_rad"], rel=1e-3)


def _current_p_robot(paper):
    """Joint 1 on a 1e4 kg m^2 arm: it hardly moves in 20 ms, so its back EMF is negligible
    (below 1e-9 of the voltages here) and the current sees L di/dt = V - R i alone."""
    data = paper.to_dict()
    data["links"]["main_arm"]["inertia"] = 1e4
    return _sampled(robot_from_dict(data, source="test"), sample_rate=CURRENT_RATE)


@functools.cache  # one law for both cases: the loop compiled for it once, not twice
def _current_p_law():
    import numba

    @numba.njit
    def law(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
        v[0] = S[0] * (S[1] - i[0])
        v[1] = 0.0
        v[2] = -3.5 * 0.4 * 9.81 * 0.015 / 0.047  # hold the quill: R m3 g D / (2 KT)
    return law


@pytest.mark.skipif(not COMPILED, reason="a numba law needs numba")
@pytest.mark.parametrize("delay", [False, True])
def test_p_current_loop_sampled_pole_is_the_hand_value(paper, delay):
    robot = _current_p_robot(paper)
    if delay:
        robot = _sampled(robot, delay=True)
    kc, i_ref = 2.0, 1.0
    d = robot.drives[0]
    T = 1.0 / CURRENT_RATE
    a = math.exp(-d.R * T / d.L)
    b = (1.0 - a) * kc / d.R
    hold = trajectory.hold(robot, [0.0, 0.0, 0.0, 0.0], 0.02)
    res = simulate(robot, hold, dt_out=T, controller=_current_p_law(),
                   controller_params=np.array([kc, i_ref]))
    i = res["i1"]
    i_inf = b * i_ref / (1.0 - a + b)  # the fixed point of i = a i + b (i_ref - i)
    e = i - i_inf
    if not delay:  # e[k+1] = (a - b) e[k]: the pole z = a - (1 - a) Kc / R
        z = e[2:12] / e[1:11]
        assert z == pytest.approx(np.full(10, a - b), rel=1e-6)
        assert a - b == pytest.approx(0.80208, abs=1e-5)  # a = exp(-3.5 5e-5 / 1.3e-3) = 0.87405
    else:  # e[k+2] = a e[k+1] - b e[k], to the integrator's accuracy (rtol 1e-8 a step)
        assert e[3:14] == pytest.approx(a * e[2:13] - b * e[1:12], abs=2e-8 * i_ref)
    assert abs(e[1]) > 1e-3  # the response is not trivially at rest


def test_encoder_readings_are_multiples_of_the_count_step(paper, paper3):
    counts = 1000
    robot = _sampled(paper, sample_rate=1000.0, encoder_counts=counts)
    seen = []

    def law(t, q, qd, i, ref):
        seen.append(q)
        return np.zeros(3)

    simulate(robot, paper3, t_end=0.05, controller=law)
    steps = np.array([2 * math.pi / (d.k * counts) for d in paper.drives])
    counts_read = np.array(seen) / steps
    assert np.max(np.abs(counts_read - np.round(counts_read))) < 1e-9
    assert len(seen) == 50


def test_python_law_equals_the_built_in_sampled_pd(paper, paper3):
    robot = _sampled(paper, sample_rate=1000.0)
    kp, kd = np.array(paper.controller.kp), np.array(paper.controller.kd)

    def pd(t, q, qd, i, ref):
        r, rd, _ = ref
        return kp * (r - q) + kd * (rd - qd)

    built = simulate(robot, paper3, t_end=0.2)
    user = simulate(robot, paper3, t_end=0.2, controller=pd)
    assert np.max(np.abs(user["q1"] - built["q1"])) < 1e-12
    assert np.max(np.abs(user["v2"] - built["v2"])) < 1e-9
    assert user.summary["controller"] == "user"


def test_voltages_stay_within_the_supply(paper):
    step = scenarios.paper_reference(paper, "paper-3", mode="step", t_end=0.5)
    res = simulate(_sampled(paper, sample_rate=4000.0), step)
    for j in range(3):
        assert np.max(np.abs(res[f"v{j + 1}"])) <= paper.drives[j].Vs
    assert np.max(np.abs(res["v1"])) == paper.drives[0].Vs  # the step saturates drive 1


@pytest.mark.skipif(not COMPILED, reason="a numba law needs numba")
def test_compiled_user_law_equals_the_built_in_sampled_pd(paper, paper3):
    import numba

    @numba.njit
    def pd(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
        for j in range(3):
            v[j] = S[j] * (r[j] - q[j]) + S[3 + j] * (rd[j] - qd[j])

    robot = _sampled(paper, sample_rate=1000.0, encoder_counts=8192, delay=True)
    gains = np.array(paper.controller.kp + paper.controller.kd)
    built = simulate(robot, paper3, t_end=0.5)
    user = simulate(robot, paper3, t_end=0.5, controller=pd, controller_params=gains)
    assert np.max(np.abs(user["q1"] - built["q1"])) < 1e-12
    assert np.max(np.abs(user["i3"] - built["i3"])) < 1e-9


# --- the explicit span integrator (sim/held.py) ------------------------------------------------

_held_states = st.lists(st.floats(-3.0, 3.0), min_size=9, max_size=9)
_held_voltages = st.lists(st.floats(-24.0, 24.0), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(state=_held_states, volts=_held_voltages, new_volts=_held_voltages)
def test_held_rhs_is_the_plant_rhs_bit_for_bit(paper, state, volts, new_volts):
    """held_rhs = kernel.rhs of the plant's parameters (gains zero, voltage P[D_VFF]), exactly;
    after new voltages, new_voltages' slope equals a fresh evaluation, exactly (the FSAL
    reuse across an instant is no approximation)."""
    ref = scenarios.paper_reference(paper, "paper-3")
    Pp = servo.plant_parameters(kernel.pack(paper))
    x = np.zeros(kernel.NX)
    x[:9] = state
    x[2] = 0.1 * state[2]  # the quill within its travel

    def set_volts(v):
        for j in range(3):
            Pp[kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_VFF] = v[j]

    set_volts(volts)
    full, lean = np.empty(kernel.NX), np.zeros(kernel.NX)
    kernel.rhs(0.7, x, Pp, ref.breaks, ref.coefs, full)
    held.held_rhs(x, Pp, lean)
    np.testing.assert_array_equal(lean[:9], full[:9])
    before = lean.copy()
    set_volts(new_volts)
    held.new_voltages(x, Pp, lean)
    fresh = np.zeros(kernel.NX)
    held.held_rhs(x, Pp, fresh)
    np.testing.assert_array_equal(lean, fresh)
    np.testing.assert_array_equal(lean[:6], before[:6])  # the mechanics ignore the voltages
    for j in range(3):  # L di/dt = V - R i - Ke k qd: the slope moves by (V' - V) / L
        L = paper.drives[j].L
        assert lean[6 + j] - before[6 + j] == pytest.approx((new_volts[j] - volts[j]) / L,
                                                            rel=1e-9, abs=1e-6)


def _reference_cascade(robot, ref, t_end):
    """The sampled cascade with its compiled law (builtin_law, called from here) and the plant
    integrated between the same instants by DOP853 at rtol = atol = 1e-12."""
    rate, P = robot.controller.servo.sample_rate, kernel.pack(robot)
    S = servo_run.builtin_parameters(robot, P, robot.controller.servo, rate, True)
    Pp, mem, T = servo.plant_parameters(P), np.zeros(servo.NMEM), 1.0 / rate
    x = np.concatenate([ref.q_start[:3], np.zeros(kernel.NX - 3)])
    r, rd, rdd, v = np.zeros((4, 3))

    def f(t, y):
        dx = np.empty(kernel.NX)
        kernel.rhs(t, y, Pp, ref.breaks, ref.coefs, dx)
        return dx

    states = [x.copy()]
    for k in range(int(round(t_end / T))):
        servo.reference_at(k * T, ref.breaks, ref.coefs, r, rd, rdd)
        servo.builtin_law(k * T, True, x[:3].copy(), x[3:6].copy(), x[6:9].copy(), r, rd, rdd,
                          S, mem, v)
        for j in range(3):
            o = kernel.P_DRIVE + j * kernel.P_STRIDE
            Pp[o + kernel.D_VFF] = min(max(v[j], -Pp[o + kernel.D_VS]), Pp[o + kernel.D_VS])
        x = solve_ivp(f, (k * T, (k + 1) * T), x, method="DOP853", rtol=1e-12,
                      atol=1e-12).y[:, -1].copy()
        states.append(x.copy())
    return np.array(states)


def test_cascade_at_8khz_matches_dop853_between_the_same_samples(paper, paper3):
    """The 8 kHz cascade (125 us = 0.34 L/R: one explicit step an interval) against DOP853
    between the same instants: 1e-6 rad, 1e-8 m."""
    data = paper.to_dict()
    data["controller"] = {"type": "cascade"}  # 8 kHz, the documented tuning rule
    robot = robot_from_dict(data, source="test")
    t_end = 0.05  # 400 intervals, the start of paper-3's motion
    res = simulate(robot, paper3, t_end=t_end, dt_out=1.0 / 8000.0)
    X = _reference_cascade(robot, paper3, t_end)
    assert len(res.t) == len(X)
    for j, tol in enumerate((1e-6, 1e-6, 1e-8)):
        assert np.max(np.abs(res[f"q{j + 1}"] - X[:, j])) < tol
    assert np.max(np.abs(res["i1"] - X[:, 6])) < 1e-5
    assert res.summary["n_steps"] == 400  # one explicit step per interval
    assert np.ptp(res["i1"]) > 0.1  # the drive did work


@pytest.mark.parametrize("rate, explicit", [(2000.0, True), (50.0, False)])
def test_the_span_integrator_follows_the_span_against_l_over_r(paper, paper3, rate, explicit):
    """A span up to EXPLICIT_SPAN_TAUS L/R goes to the explicit step, a longer one to RODAS4;
    both match DOP853 between the same samples (the test above's 1e-6 rad)."""
    tau = held.electrical_time(servo.plant_parameters(kernel.pack(paper)))
    assert tau == pytest.approx(min(d.L / d.R for d in paper.drives), rel=1e-15)
    assert (1.0 / rate <= held.EXPLICIT_SPAN_TAUS * tau) == explicit
    robot = _sampled(paper, sample_rate=rate)
    res = simulate(robot, paper3, t_end=T_END, dt_out=1.0 / rate)
    _, X = _reference_pd(paper, paper3, rate, T_END)
    for j in range(3):
        assert np.max(np.abs(res[f"q{j + 1}"] - X[:, j])) < 1e-6
    assert np.ptp(res["q1"]) > 0.1


@settings(max_examples=200, deadline=None)  # (the first call compiles)
@given(h=st.floats(1e-7, 1e-2), err=st.one_of(st.floats(0.0, 0.02), st.floats(0.0, 1.0)),
       wanted=st.floats(1.0, 8.0), cap=st.floats(0.5, 1e4), last=st.booleans(),
       rejected=st.booleans())
def test_next_step_without_pow_is_the_full_formula(h, err, wanted, cap, last, rejected):
    """held._next_step skips the pow when the factor cannot matter: the same step size as the
    whole rule, min(h min(cap, 0.9 err^-1/5), h_max), after a span's last step at least the
    step wanted (capped), written out here."""
    h_wanted, h_max = h * wanted, h * cap  # (around the shortcut's edge 5 h = h_wanted)
    fac = 0.9 * err ** -0.2 if err > held.SMALL_ERROR else 5.0
    expected = min(h * min(1.0 if rejected else 5.0, fac), h_max)
    if last:
        expected = max(expected, min(h_wanted, h_max))
    assert held._next_step(h, err, rejected, last, h_wanted, h_max) == expected
