"""Hardening of the simulation (issue "no crash, no traceback, no silent nonsense"): durations
below the physical floor, NaN/inf references through the compiled kernels (in a subprocess,
so that a segfault fails the test instead of killing pytest), integrator settings, bad
numbers in the inputs, runs that cannot fit the step cap."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import scarasim
from scarasim.common.errors import InputError
from scarasim.motion import reference, scenarios, trajectory
from scarasim.sim.simulation import simulate

Q0 = [0.2, 1.0, 0.01, 0.0]
Q1 = [0.5, 1.3, 0.03, 0.2]


# --------------------------------------------------------------------------- duration floor


def test_the_floor_sits_below_the_drives_electrical_time_constant(paper):
    floor = reference.MIN_DURATION_S
    assert trajectory.MIN_DURATION_S == floor  # re-exported where the planners live
    # paper drives: L / R = 1.3e-3 / 3.5 = 3.714e-4 s
    assert min(d.L / d.R for d in paper.drives) == pytest.approx(3.714286e-4, rel=1e-6)
    assert floor == 1e-4


@pytest.mark.parametrize("build, name", [
    (lambda r, T: trajectory.quintic(r, Q0, Q1, T), "move time"),
    (lambda r, T: trajectory.quintic(r, Q0, Q1, 1.0, t_final=T), "end time"),
    (lambda r, T: trajectory.step(r, Q0, Q1, t_final=T), "end time"),
    (lambda r, T: trajectory.hold(r, Q0, T), "hold time"),
    (lambda r, T: trajectory.point_to_point(r, Q0, Q1, t_move=T), "move time"),
    (lambda r, T: trajectory.via_points(r, [Q0, Q1, Q0], durations=[1.0, T]), "durations"),
    (lambda r, T: scenarios.paper_reference(r, "paper-3", t_move=T), "move time"),
    (lambda r, T: scenarios.paper_reference(r, "paper-3", mode="step", t_end=T), "end time"),
])
@pytest.mark.parametrize("T", [1e-70, 5e-5])
def test_durations_below_the_floor_are_refused(paper, build, name, T):
    with pytest.raises(InputError, match=name) as info:
        build(paper, T)
    text = str(info.value)
    assert f"{T:g}" in text and "0.0001 s" in text, text


def test_a_duration_at_the_floor_is_accepted_and_finite(paper):
    ref = trajectory.quintic(paper, Q0, Q1, reference.MIN_DURATION_S, t_final=0.05)
    assert np.all(np.isfinite(ref.coefs))
    # mid-move: half way, at 15/8 of the mean speed (0.3 rad over 1e-4 s: 5625 rad/s)
    q, qd, _ = ref.evaluate(0.5e-4)
    assert q[0] == pytest.approx(0.35, abs=1e-12)
    assert qd[0] == pytest.approx(1.875 * 0.3 / 1e-4, rel=1e-12)


def test_the_fastest_planned_move_of_a_tiny_distance_lasts_the_floor(paper):
    """A displacement of 1e-12 rad has a fastest time far below the floor: the planners use
    the floor instead of refusing their own plan."""
    q1 = np.array(Q0) + [1e-12, 0.0, 0.0, 0.0]
    for profile in ("quintic", "trapezoidal"):
        ref = trajectory.point_to_point(paper, Q0, q1, profile=profile)
        assert ref.breaks[-1] == pytest.approx(reference.MIN_DURATION_S, rel=1e-12)
        np.testing.assert_allclose(ref.q_end, q1, rtol=0, atol=1e-15)


def test_cli_tiny_move_time_is_a_one_line_error(scarasim_exe, tmp_path):
    p = subprocess.run([str(scarasim_exe), "simulate", "paper-3", "--t-move", "1e-70", "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "1e-70" in lines[0] and "0.0001 s" in lines[0], p.stderr
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- NaN-safe kernels

_NAN_SCRIPT = r"""
import json, sys, warnings
import numpy as np
import scarasim
from scarasim.motion.reference import Reference
from scarasim.sim import kernel, metrics
from scarasim.sim.simulation import simulate

warnings.simplefilter("ignore")
robot = scarasim.load_robot("paper")
out = {}
# 1. the path-deviation grid with NaN / inf in the path and in the points
s = np.linspace(0.0, 1.0, 400)
path = np.column_stack([0.3 * np.cos(s), 0.3 * np.sin(s)])
pts = path[::7] + 1e-3
for name, bad in (("nan", np.nan), ("inf", np.inf), ("-inf", -np.inf), ("huge", 1e308)):
    p = path.copy(); p[200, 0] = bad
    q = pts.copy(); q[5, 1] = bad
    out["path_" + name] = metrics.path_deviation(p, pts).tolist()
    out["pts_" + name] = metrics.path_deviation(path, q).tolist()
out["all_nan"] = metrics.path_deviation(np.full((50, 2), np.nan), np.full((9, 2), np.nan)).tolist()
# 2. summary metrics of runs whose states are NaN, and of an empty run
t = np.linspace(0.0, 1.0, 11)
Y = np.full((1, 11, 12), np.nan)
m = metrics.run_metrics(t, Y, np.zeros((11, 4)), np.full((1, 11, 3), np.nan),
                        np.array([[0.25, 0.15]]), np.array([[24.0, 24.0, 24.0]]), 1e-4)
out["metrics_nan"] = {k: np.asarray(v).tolist() for k, v in m.items()}
m = metrics.run_metrics(t[:0], Y[:, :0], np.zeros((0, 4)), np.zeros((1, 0, 3)),
                        np.array([[0.25, 0.15]]), np.array([[24.0, 24.0, 24.0]]), 1e-4)
out["metrics_empty"] = {k: np.asarray(v).tolist() for k, v in m.items()}
# 3. the compiled integrator itself on a NaN reference: a failure status, never a crash
for name, bad in (("nan", np.nan), ("inf", np.inf)):
    coefs = np.zeros((1, 6, 4)); coefs[0, 0] = [0.2, 1.0, 0.01, 0.0]; coefs[0, 5, 0] = bad
    breaks = np.array([0.0, 1e-70])
    P = kernel.pack(robot)
    x0 = np.zeros(12); x0[:3] = [0.2, 1.0, 0.01]
    Y, status, t_stop, x, na, nr = kernel.integrate(
        x0, np.linspace(0.0, 0.1, 11), P, breaks, coefs, 1e-7, np.full(12, 1e-8), 0.005,
        100000, 1e6)
    out["integrate_" + name] = [int(status), float(t_stop)]
    # 4. simulate() with such a reference, built by hand (bypassing the duration floor)
    ref = Reference(breaks=breaks, coefs=coefs, q_start=np.array([0.2, 1.0, 0.01, 0.0]),
                    kind="custom", t_final=0.1)
    try:
        res = simulate(robot, ref)
        out["simulate_" + name] = ["result", res.success, res.message]
    except scarasim.ScarasimError as exc:
        out["simulate_" + name] = ["error", type(exc).__name__, str(exc)]
json.dump(out, sys.stdout, allow_nan=True)
"""


@pytest.fixture(scope="module")
def nan_run():
    p = subprocess.run([sys.executable, "-c", _NAN_SCRIPT], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, f"exit status {p.returncode} (139 = segfault): {p.stderr[-2000:]}"
    return json.loads(p.stdout)


def test_path_deviation_with_nan_or_inf_gives_nan_not_a_crash(nan_run):
    for name in ("nan", "inf", "-inf"):
        # a path with a non-finite point has no distance: every point NaN
        assert all(np.isnan(v) for v in nan_run["path_" + name]), name
        # a non-finite point has no distance; the others keep theirs: the points sit at
        # (1e-3, 1e-3) off the arc of radius 0.3 (angles 0 .. 1 rad), so |p| - 0.3 from it,
        # and the polyline's chords sag inside by at most 0.3 (1/399)^2 / 8 = 2.4e-7 m
        d = np.array(nan_run["pts_" + name])
        assert np.isnan(d[5]) and np.all(np.isfinite(np.delete(d, 5))), name
        phi = np.linspace(0.0, 1.0, 400)[::7]
        exact = np.hypot(0.3 * np.cos(phi) + 1e-3, 0.3 * np.sin(phi) + 1e-3) - 0.3
        np.testing.assert_allclose(np.delete(d, 5), np.delete(exact, 5), rtol=0, atol=2.5e-7)
    # a finite but huge coordinate: a huge distance (its square overflows to inf), the others
    # unchanged
    huge = np.array(nan_run["pts_huge"])
    assert huge[5] >= 1e307
    np.testing.assert_array_equal(np.delete(huge, 5), np.delete(nan_run["pts_nan"], 5))
    assert all(np.isnan(v) for v in nan_run["all_nan"])


def test_metrics_of_nan_and_empty_runs_are_nan(nan_run):
    for key in ("metrics_nan", "metrics_empty"):
        m = nan_run[key]
        for name in ("max_tracking_error", "final_error", "rms_current_a"):
            assert np.all(np.isnan(m[name])), (key, name, m[name])
        assert np.isnan(m["max_tool_error_mm"][0]), key


def test_compiled_integrator_on_a_nan_reference_reports_divergence(nan_run):
    from scarasim.sim import kernel

    for name in ("nan", "inf"):
        status, t_stop = nan_run["integrate_" + name]
        assert status == kernel.DIVERGED and t_stop == 0.0, (name, status, t_stop)


def test_simulate_refuses_a_nan_reference_by_name(nan_run):
    for name in ("nan", "inf"):
        kind, cls, text = nan_run["simulate_" + name]
        assert kind == "error" and cls == "InputError", nan_run["simulate_" + name]
        assert "reference" in text and "piece 1" in text and "NaN or infinite" in text, text


# --------------------------------------------------------------------------- integrator settings


@pytest.fixture(scope="module")
def paper3(paper):
    return scenarios.paper_reference(paper, "paper-3")


@pytest.mark.parametrize("options, match", [
    (dict(rtol=0.0, atol=0.0), "rtol = 0: allowed a relative tolerance 0 < rtol < 1"),
    (dict(rtol=float("nan")), "rtol = nan"),
    (dict(rtol=2.0), "rtol = 2"),
    (dict(atol=-1.0), r"atol = -1.0: allowed one positive finite number, or 12"),
    (dict(atol=0.0), "atol = 0.0"),
    (dict(atol=[1e-8] * 11), "or 12 \\(one per state"),
    (dict(atol=[1e-8] * 11 + [float("inf")]), "atol = "),
    (dict(atol="tight"), "atol must be numbers"),
    (dict(dt_out=float("nan")), "dt_out must be a positive number of seconds; got nan"),
    (dict(dt_out=-1e-3), "dt_out must be a positive"),
    (dict(dt_out=10.0), "output samples; allowed 1"),
    (dict(dt_out=1e-320), "t_end / dt_out = inf output samples"),
    (dict(t_end=float("inf")), "end time must be a positive number of seconds; got inf"),
    (dict(t_end=0.0), "end time must be a positive"),
    (dict(t_end=5e-5), "end time 5e-05 s is shorter than the floor"),
    (dict(h_max=0.0), "h_max = 0: allowed a positive largest step"),
    (dict(h_max=float("nan")), "h_max = nan"),
    (dict(max_steps=0), "max_steps = 0: allowed a whole number of steps >= 1"),
    (dict(max_steps=2.5), "max_steps = 2.5"),
    (dict(max_steps=float("inf")), "max_steps = inf"),
    (dict(max_steps=True), "max_steps = True"),
])
def test_bad_integrator_settings_are_refused_by_name(paper, paper3, options, match):
    with pytest.raises(InputError, match=match):
        simulate(paper, paper3, **options)
    with pytest.raises(InputError, match=match):
        scarasim.simulate_batch(paper, paper3, [{}], **options)


def test_good_integrator_settings_are_used(paper, paper3):
    """A scalar atol, a float max_steps with an integer value and an explicit h_max run; a
    smaller h_max makes at least t_end / h_max steps."""
    res = simulate(paper, paper3, atol=1e-8, max_steps=1e6, h_max=1e-4, dt_out=0.01)
    assert res.success
    assert res.summary["n_steps"] >= 2.5 / 1e-4  # 25 000 steps at most 0.1 ms long
    ref = simulate(paper, paper3, dt_out=0.01)
    assert ref.summary["n_steps"] < res.summary["n_steps"] / 5
    np.testing.assert_allclose(res["q1"], ref["q1"], rtol=0, atol=1e-6)


# --------------------------------------------------------------------------- bad numbers in


@pytest.mark.parametrize("options, name", [
    (dict(kp=[float("nan"), 1200.0, 3000.0]), "kp"),
    (dict(kd=[10.0, float("inf"), 60.0]), "kd"),
    (dict(ki=[0.0, 0.0, float("nan")]), "ki"),
    (dict(external_force=[0.0, float("nan"), 0.0]), "external_force"),
    (dict(external_force=[0.0, 0.0, -float("inf")]), "external_force"),
    (dict(thrust=(0.01, float("nan"), 100.0)), "thrust"),
])
def test_nan_in_gains_forces_or_thrust_is_named(paper, paper3, options, name):
    with pytest.raises(InputError, match=rf"^{name} = \[.*\] contains NaN or infinite values"):
        simulate(paper, paper3, **options)


@pytest.mark.parametrize("options, match", [
    (dict(kp=[500.0, 600.0]), "kp must be 3 numbers"),
    (dict(kd=[-1.0, 10.0, 10.0]), "gains must be >= 0"),
    (dict(external_force=5.0), "external_force must be 3 numbers"),
])
def test_misshapen_gains_and_forces_are_named(paper, paper3, options, match):
    with pytest.raises(InputError, match=match):
        simulate(paper, paper3, **options)


def test_nan_in_a_batch_override_or_the_start_is_named(paper, paper3):
    from dataclasses import replace

    with pytest.raises(scarasim.RobotFileError, match=r"\[controller\] kp = \[nan"):
        scarasim.simulate_batch(paper, paper3, {"controller.kp.1": [500.0, float("nan")]})
    bad_start = replace(paper3, q_start=np.array([0.2, np.nan, 0.0, 0.0]))
    for run in (simulate, lambda r, ref: scarasim.simulate_batch(r, ref, [{}])):
        with pytest.raises(InputError, match="q_start contains NaN"):
            run(paper, bad_start)


# --------------------------------------------------------------------------- step budget


def test_a_run_that_cannot_fit_the_step_cap_is_refused_at_once(paper, paper3):
    from scarasim.sim import kernel

    calls = []
    real = kernel.integrate

    def spy(*args):
        calls.append(1)
        return real(*args)

    kernel.integrate = spy
    try:
        with pytest.raises(InputError) as info:
            simulate(paper, paper3, t_end=1e3, dt_out=1.0, h_max=1e-4)
        with pytest.raises(InputError) as thrust:  # the same bound with a thrust
            simulate(paper, paper3, t_end=1e3, dt_out=1.0, h_max=1e-4,
                     thrust=(0.05, 8.0, 200.0))
    finally:
        kernel.integrate = real
    assert not calls  # refused before integrating
    text = str(info.value)
    # 1e3 s / 1e-4 s = 1e7 steps; the cap 5e6 steps covers 5e6 * 1e-4 s = 500 s
    assert "t_end = 1000 s needs about 1e+07 integrator steps (h_max = 0.0001 s)" in text, text
    assert "max_steps = 5000000" in text and "at most 500 s" in text, text
    assert str(thrust.value) == text
    with pytest.raises(InputError, match="needs about"):
        scarasim.simulate_batch(paper, paper3, [{}, {"drives.2.L": 2e-3}], t_end=1e3,
                                 dt_out=1.0, h_max=1e-4)
    # long runs fit now: 1e6 s at rest take some hundred steps; with a thrust too (its
    # contact modes are RODAS4 steps, not bounded by the electrical mode)
    res = simulate(paper, paper3, t_end=1e6, dt_out=1e3)
    assert res.success and res.summary["n_steps"] < 5000
    res = simulate(paper, paper3, t_end=1e4, dt_out=10.0, thrust=(0.05, 8.0, 200.0))
    assert res.success and res.summary["n_steps"] < 5000
