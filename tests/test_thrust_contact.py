"""The drilling thrust's switch at the plate surface as a contact (sim/thrust_kernel.py,
docs/model.md §7.2 "At the plate surface"): against a tight scipy reference built here with the
same contact rule, a quill pushed by a known force checked by hand, and the contact force's
defining identity (d3'' = 0) on random states."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

import scarasim
from scarasim.motion import scenarios
from scarasim.jobs import drilling
from scarasim.jobs.drilling.plan import plan_cycle
from scarasim.jobs.drilling.run import CYCLE_ATOL_SCALE, CYCLE_RTOL
from scarasim.motion.reference import hold
from scarasim.sim import checks, kernel, thrust_kernel as tk
from scarasim.sim.simulation import DEFAULT_ATOL, DEFAULT_RTOL, STATE_BOUND, simulate

ABOVE, BELOW, RESTING = "above", "below", "resting"
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "drill_job.toml"


class Reference:
    """The drilling loop with the contact rule of docs/model.md, written from the model
    statement on loop.rhs: DOP853 at rtol = atol = 1e-12, each mode's end an event on its
    dense output, the integration restarted there in the next mode."""

    def __init__(self, P, breaks, coefs):
        self.P, self.breaks, self.coefs = P, breaks, coefs
        self.surf, self.F0 = P[kernel.P_SURF], P[kernel.P_F0]
        self.rows = {ABOVE: self._with(math.inf, P[kernel.P_F0], P[kernel.P_FC]),
                     BELOW: self._with(-math.inf, P[kernel.P_F0], P[kernel.P_FC])}

    def _with(self, surf, f0, c):
        Q = self.P.copy()
        Q[kernel.P_SURF], Q[kernel.P_F0], Q[kernel.P_FC] = surf, f0, c
        return Q

    def _rhs(self, t, x, Q):
        dx = np.empty(kernel.NX)
        kernel.rhs(t, np.ascontiguousarray(x), Q, self.breaks, self.coefs, dx)
        return dx

    def force(self, t, x):
        """The force f on the quill with d3'' = 0: d3'' is affine in f (two evaluations)."""
        a0 = self._rhs(t, x, self._with(-math.inf, 0.0, 0.0))[5]
        a1 = self._rhs(t, x, self._with(-math.inf, -1.0, 0.0))[5]  # f = +1 N
        return -a0 / (a1 - a0)

    def field(self, mode):
        if mode != RESTING:
            return lambda t, x: self._rhs(t, x, self.rows[mode])

        def resting(t, x):
            dx = self._rhs(t, x, self._with(-math.inf, -self.force(t, x), 0.0))
            dx[2] = dx[5] = 0.0
            return dx
        return resting

    def events(self, mode):
        if mode == ABOVE:
            ev = [lambda t, x: self.surf - x[2]]
        elif mode == BELOW:
            ev = [lambda t, x: x[2] - self.surf]
        else:
            ev = [lambda t, x: self.force(t, x) + self.F0, lambda t, x: -self.force(t, x)]
        for e in ev:
            e.terminal, e.direction = True, -1.0
        return ev

    def next_mode(self, mode, t, x, which):
        """The model's rule where ``mode`` ended (x set on the surface)."""
        x[2] = self.surf
        if mode == RESTING:
            return BELOW if which == 0 else ABOVE
        if x[5] < 0.0:
            return ABOVE
        v, x[5] = x[5], 0.0
        f = self.force(t, x)
        if f <= -self.F0:
            x[5] = v
            return BELOW
        return RESTING if f < 0.0 else ABOVE

    def run(self, x0, t_out, nx):
        mode = BELOW if x0[2] > self.surf else ABOVE
        t, x = t_out[0], x0[:nx].copy()
        Y, T, modes = [], [], [mode]
        while True:
            sol = solve_ivp(self.field(mode), (t, t_out[-1]), x, method="DOP853", rtol=1e-12,
                            atol=1e-12, events=self.events(mode), dense_output=True)
            assert sol.success
            fired = [k for k, te in enumerate(sol.t_events) if len(te)]
            t_end = sol.t_events[fired[0]][0] if fired else t_out[-1]
            inside = (t_out >= t) & (t_out <= t_end)
            T.append(t_out[inside])
            Y.append(sol.sol(t_out[inside]).T)
            if not fired:
                break
            t, x = t_end, sol.y_events[fired[0]][0].copy()
            mode = self.next_mode(mode, t, x, fired[0])
            modes.append(mode)
        T, idx = np.unique(np.concatenate(T), return_index=True)
        return T, np.concatenate(Y)[idx], modes


@pytest.fixture(scope="module", params=[False, True], ids=["pid", "pid+thrust-feedforward"])
def first_hole(request):
    """The drilling example up to just after its first hole's retract, its reference solution;
    also with the thrust fed forward (the contact force, while resting)."""
    job = drilling.load_job(EXAMPLE)
    plan = plan_cycle(job, order=None)
    ref = plan.reference
    P = kernel.pack(job.robot, thrust=(job.d3_surface, job.thrust_force, job.thrust_per_feed),
                    force_feedforward=request.param)
    t = checks.time_grid(plan.holes[0].t_end + 0.2, job.dt_out)
    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    breaks = np.ascontiguousarray(ref.breaks, float)
    coefs = np.ascontiguousarray(ref.coefs, float)
    T, Yref, modes = Reference(P, breaks, coefs).run(x0, t, kernel.NX)
    return dict(P=P, t=t, x0=x0, breaks=breaks, coefs=coefs, T=T, Yref=Yref, modes=modes,
                h_max=checks.default_h_max(t), feedforward=request.param)


def test_reference_sees_the_contact(first_hole):
    """The quill lands, rests, cuts and retracts: the reference goes through those modes."""
    assert first_hole["modes"] == [ABOVE, RESTING, BELOW, ABOVE]
    if first_hole["feedforward"]:  # the voltage fed forward for the contact force cuts sooner
        return
    assert np.array_equal(first_hole["T"], first_hole["t"])


@pytest.mark.parametrize("rtol, atol, d3_tol", [
    (DEFAULT_RTOL, DEFAULT_ATOL, 1e-8),  # simulate()'s tolerances: the accuracy target
    (CYCLE_RTOL, DEFAULT_ATOL * CYCLE_ATOL_SCALE, 1e-7)])  # the job's: 10x simulate()'s atol
def test_first_hole_matches_the_tight_reference(first_hole, rtol, atol, d3_tol):
    """q1, q2 within 1e-6 rad and d3 within 1e-8 m (at the job's 10x looser atol, 1e-7 m) of
    DOP853 at 1e-12 with the same contact rule; resting, the quill is exactly on the plate."""
    h = first_hole
    Y, status, *_ = tk.integrate_thrust(h["x0"], h["t"], h["P"], h["breaks"], h["coefs"], rtol,
                                        np.asarray(atol, float), h["h_max"], 5_000_000,
                                        STATE_BOUND)
    assert status == kernel.OK
    err = np.max(np.abs(Y[:, :3] - h["Yref"][:, :3]), axis=0)
    assert err[0] < 1e-6 and err[1] < 1e-6, err
    assert err[2] < d3_tol, err
    resting = np.abs(h["Yref"][:, 2] - h["P"][kernel.P_SURF]) < 1e-15
    assert resting.sum() > (3 if h["feedforward"] else 50)  # 5 ms, 0.1 s on the plate
    assert np.all(Y[resting, 2] == h["P"][kernel.P_SURF]) and np.all(Y[resting, 5] == 0.0)


def _pushed(paper, push, F0=8.0, C=200.0, t_end=0.2, rotor_coupling=False):
    """The quill at rest on the surface, the drive off (gains 0, no feed-forward, no current),
    pushed down by its weight plus an external force: the net push is ``push`` N."""
    surf = 0.03
    q = np.array([0.3, 0.8, surf, 0.0])
    weight = kernel.pack(paper)[kernel.P_G3]  # m3 g (+ its rotor's share), N
    res = simulate(paper, hold(paper, q, t_end), kp=[0, 0, 0], kd=[0, 0, 0], ki=[0, 0, 0],
                   gravity_feedforward=False, force_feedforward=False,
                   external_force=(0.0, 0.0, push - weight), thrust=(surf, F0, C),
                   rotor_coupling=rotor_coupling)
    assert res.success
    return res, surf


@pytest.mark.parametrize("rotor_coupling", [False, True])
def test_a_push_below_F0_rests_and_the_plate_pushes_back_as_hard(paper, rotor_coupling):
    """Hand check: a constant push of 5 N < F0 = 8 N does not penetrate; the contact force
    is -5 N (the plate pushes back as hard), the other joints stay put."""
    res, surf = _pushed(paper, 5.0, rotor_coupling=rotor_coupling)
    assert np.all(res["q3"] == surf) and np.all(res["qd3"] == 0.0)
    assert np.max(np.abs(res["q1"] - 0.3)) < 1e-12 and np.max(np.abs(res["q2"] - 0.8)) < 1e-12
    P = kernel.pack(paper, rotor_coupling=rotor_coupling, kp=[0, 0, 0], kd=[0, 0, 0],
                    ki=[0, 0, 0], gravity_feedforward=False, force_feedforward=False,
                    external_force=(0, 0, 5.0 - kernel.pack(paper)[kernel.P_G3]),
                    thrust=(surf, 8.0, 200.0))
    x = np.zeros(kernel.NX)
    x[:3] = (0.3, 0.8, surf)
    f = tk.contact_force(0.0, x, tk.mode_parameters(P), np.array([0.0, 1.0]),
                         np.zeros((1, 6, 4)), np.empty(kernel.NX))
    assert f == pytest.approx(-5.0, rel=1e-12)


def test_a_push_above_F0_cuts_at_the_speed_the_forces_balance(paper):
    """Hand check: a push of 10 N > F0 = 8 N cuts from rest and settles at the speed where
    2 N = (C + b + KT Ke / R) d3' (C the thrust's, b the drive's viscous damping, the last the
    shorted motor's back-EMF; rotor coupling off: the quill's motion is its own)."""
    res, surf = _pushed(paper, 10.0)
    P = kernel.pack(paper, rotor_coupling=False)
    o = kernel.P_DRIVE + 2 * kernel.P_STRIDE
    emf = P[o + kernel.D_KETAKT] * P[o + kernel.D_KEK] / P[o + kernel.D_R]
    v_inf = 2.0 / (200.0 + P[o + kernel.D_BK2] + emf)
    assert res["qd3"][-1] == pytest.approx(v_inf, rel=1e-6)
    assert np.all(np.diff(res["q3"]) > 0.0)  # in from the first step on


def test_a_pull_lifts_off(paper):
    """A net pull (push < 0) lifts the quill off at once: above the surface, no thrust."""
    res, surf = _pushed(paper, -1.0)
    assert np.all(res["q3"][1:] < surf)


@settings(max_examples=30, deadline=None)
@given(q2=st.floats(-2.5, 2.5), i=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       w=st.lists(st.floats(-2, 2), min_size=2, max_size=2), t=st.floats(0.0, 2.5))
def test_contact_force_holds_the_quill(paper, q2, i, w, t):
    """Property: the resting field has d3'' = 0 exactly where loop.rhs with the contact force
    as the thrust gives d3'' ~ 0 (to rounding), at random states of the paper loop."""
    ref = scenarios.paper_reference(paper, "paper-3")
    P = kernel.pack(paper, thrust=(0.03, 8.0, 200.0))
    breaks = np.ascontiguousarray(ref.breaks, float)
    coefs = np.ascontiguousarray(ref.coefs, float)
    x = np.zeros(kernel.NX)
    x[:3] = (0.4, q2, 0.03)
    x[3:5] = w
    x[6:9] = i
    Pm = tk.mode_parameters(P)
    dx = np.empty(kernel.NX)
    f = tk.contact_force(t, x, Pm, breaks, coefs, dx)
    Q = P.copy()
    Q[kernel.P_SURF], Q[kernel.P_F0], Q[kernel.P_FC] = -math.inf, -f, 0.0
    kernel.rhs(t, x, Q, breaks, coefs, dx)
    scale = abs(f) * P[kernel.P_M33] ** -1 + 1.0
    assert abs(dx[5]) < 1e-12 * scale
    tk.field(t, x, Pm, tk.RESTING, breaks, coefs, dx)
    assert dx[2] == 0.0 and dx[5] == 0.0


@pytest.mark.parametrize("feedforward", [False, True])
def test_resting_jacobian_is_the_fields(paper, feedforward):
    """The resting mode's Jacobian (loop.jacobian plus the contact force's own dependence on
    the state: with the thrust fed forward, R/L in di3/di3) against central differences of its
    right-hand side; d3, d3' rows and columns 0."""
    ref = scenarios.paper_reference(paper, "paper-3")
    breaks = np.ascontiguousarray(ref.breaks, float)
    coefs = np.ascontiguousarray(ref.coefs, float)
    t = 0.7
    q = ref.evaluate(np.array([t]))[0][0]  # the quill near its reference: its drive unclamped
    P = kernel.pack(paper, thrust=(q[2], 8.0, 200.0), ki=[0.0, 0.0, 500.0],
                    force_feedforward=feedforward)
    Pm = tk.mode_parameters(P)
    x = np.array([q[0] + 1e-3, q[1] - 1e-3, q[2], 0.3, -0.2, 0.0, 0.5, -0.4, 1.1, 1e-3, -2e-3,
                  1e-4])
    f0, J, ft = np.empty(kernel.NX), np.empty((kernel.NX, kernel.NX)), np.empty(kernel.NX)
    tk.field(t, x, Pm, tk.RESTING, breaks, coefs, f0)
    tk._mode_jacobian(t, x, f0, Pm, tk.RESTING, breaks, coefs, kernel.NX, J, ft,
                      np.empty((kernel.NX + 3, kernel.NX)))
    fd = np.zeros_like(J)
    for b in range(kernel.NX):
        if b in (2, 5):
            continue
        e = 1e-6 * max(1.0, abs(x[b]))
        hi, lo = x.copy(), x.copy()
        hi[b] += e
        lo[b] -= e
        fh, fl = np.empty(kernel.NX), np.empty(kernel.NX)
        tk.field(t, hi, Pm, tk.RESTING, breaks, coefs, fh)
        tk.field(t, lo, Pm, tk.RESTING, breaks, coefs, fl)
        fd[:, b] = (fh - fl) / (2 * e)
    fd[[2, 5], :] = 0.0
    scale = np.maximum(np.abs(fd), 1.0)
    assert np.max(np.abs(J - fd) / scale) < 1e-5
    assert np.all(J[[2, 5], :] == 0.0) and np.all(J[:, [2, 5]] == 0.0)
