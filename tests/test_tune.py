"""`scarasim tune` (issue 9): the bounded optimiser on functions with known minima, the
simulation budget, and gains tuned on a paper case checked against independent runs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from scarasim import cli, load_robot
from scarasim.motion import scenarios
from scarasim.sim import simulation
from scarasim.jobs import tune
from scarasim.common.errors import InputError
from scarasim.jobs.sweep import Scenario, StudyError


def bowl(v):
    """Minimum 0 at (0.3, 2.0): quadratic in x and in log y."""
    return (v[0] - 0.3) ** 2 + (math.log(v[1]) - math.log(2.0)) ** 2


@pytest.mark.parametrize("method, budget, tol_x, tol_y", [
    ("powell", 80, 1e-4, 1e-4), ("nelder-mead", 120, 1e-3, 1e-3),
    ("l-bfgs-b", 80, 1e-2, 1e-2), ("de", 200, 0.1, 0.1)])
def test_minimize_bounded_finds_a_known_minimum(method, budget, tol_x, tol_y):
    calls = []

    def counted(v):
        calls.append(tuple(v))
        assert 0.0 <= v[0] <= 1.0 and 1.0 <= v[1] <= 10.0  # never outside the bounds
        return bowl(v)

    x, f, n = tune.minimize_bounded(counted, [0.9, 8.0], [(0.0, 1.0), (1.0, 10.0)],
                                    method=method, budget=budget, seed=3)
    assert abs(x[0] - 0.3) < tol_x and abs(x[1] / 2.0 - 1.0) < tol_y, (x, f)
    assert f == pytest.approx(bowl(x)) and n == len(calls) <= budget
    assert calls[0] == (0.9, 8.0)  # the start itself first


def test_de_is_reproducible_with_its_seed():
    a = tune.minimize_bounded(bowl, [0.9, 8.0], [(0.0, 1.0), (1.0, 10.0)], method="de",
                              budget=60, seed=5)
    b = tune.minimize_bounded(bowl, [0.9, 8.0], [(0.0, 1.0), (1.0, 10.0)], method="de",
                              budget=60, seed=5)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]


@pytest.mark.parametrize("method", tune.METHODS)
def test_the_budget_is_exact(method):
    calls = []

    def f(v):
        calls.append(1)
        return float(np.sum((v - 0.7) ** 2))

    tune.minimize_bounded(f, [0.1, 0.1, 0.1], [(0, 1)] * 3, method=method, budget=7)
    assert len(calls) == 7
    calls.clear()
    x, fx, n = tune.minimize_bounded(f, [5.0, 0.1, 0.1], [(0, 1)] * 3, method=method, budget=1)
    assert n == 1 and x.tolist() == [1.0, 0.1, 0.1]  # the start, clipped into the bounds


def test_failed_evaluations_never_win():
    def f(v):  # the minimum at 0.8 lies where the "simulation" fails
        return math.nan if v[0] > 0.5 else (v[0] - 0.8) ** 2

    x, fx, _ = tune.minimize_bounded(f, [0.1], [(0.0, 1.0)], method="powell", budget=60)
    assert x[0] <= 0.5 and fx == pytest.approx((x[0] - 0.8) ** 2) and fx < 0.1


def test_unit_box_maps_log_and_linear_bounds():
    box = tune._UnitBox([(100.0, 10000.0), (-1.0, 1.0)])
    assert box.to_values([0.5, 0.5]).tolist() == pytest.approx([1000.0, 0.0])  # geometric
    assert box.to_values([1.0, 0.0]).tolist() == pytest.approx([10000.0, -1.0])
    u = box.to_unit([316.2277660168379, 0.5])
    assert u.tolist() == pytest.approx([0.25, 0.75])


def test_bounds_parsing_and_resolution(paper):
    assert tune.parse_bounds(["controller.kp=100:5000", "controller.kp.1=10:20,"
                              "controller.kd=1:9"]) == {
        "controller.kp": (100.0, 5000.0), "controller.kp.1": (10.0, 20.0),
        "controller.kd": (1.0, 9.0)}
    keys = tune.expand_keys(paper, ["controller.kp", "controller.kd.2"])
    assert keys == ["controller.kp.1", "controller.kp.2", "controller.kp.3", "controller.kd.2"]
    spans = tune.resolve_bounds(paper, keys, {"controller.kp": (100.0, 5000.0),
                                              "controller.kp.1": (10.0, 20.0)})
    # the more specific key wins; kd.2 (30 V s/rad in the file) defaults to 30/4 .. 30*4
    assert spans == [(10.0, 20.0), (100.0, 5000.0), (100.0, 5000.0), (7.5, 120.0)]
    for text, message in (("controller.kp=5", "expected KEY=LOW:HIGH"),
                          ("controller.kp=a:b", "expected KEY=LOW:HIGH"),
                          ("controller.kp=9:1", "empty range"),
                          ("=1:2", "expected KEY=LOW:HIGH")):
        with pytest.raises(InputError, match=message):
            tune.parse_bounds([text])
    with pytest.raises(InputError, match="not among --params"):
        tune.resolve_bounds(paper, keys, {"drives.1.L": (1e-3, 2e-3)})
    with pytest.raises(InputError, match="'drives.1.B' is 0 in the robot file: give --bounds"):
        tune.resolve_bounds(load_robot("paper").with_values({"drives.1.B": 0.0}),
                            ["drives.1.B"], {})
    with pytest.raises(StudyError, match="no 'kq' in controller"):
        tune.expand_keys(paper, ["controller.kq"])
    with pytest.raises(InputError, match="given twice"):
        tune.expand_keys(paper, ["controller.kp", "controller.kp.2"])


def _tracking_error(robot, kp1: float) -> float:
    r = robot.with_values({"controller.kp.1": kp1})
    res = simulation.simulate(r, scenarios.paper_reference(r, "paper-3"), dt_out=5e-3)
    return res.summary["max_tracking_error_theta1_rad"]


def test_tune_kp1_on_paper3_against_independent_runs(paper):
    """Within [300, 2400] V/rad the theta1 tracking error of paper-3 falls with kp1 (checked
    here by three independent runs), so the best lies at the upper bound."""
    samples = [_tracking_error(paper, k) for k in (300.0, 1200.0, 2400.0)]
    assert samples[0] > samples[1] > samples[2]
    scenario = Scenario(kind="paper", case="paper-3", dt_out=5e-3)
    result = tune.tune(paper, scenario, ["controller.kp.1"], "max_tracking_error_theta1_rad",
                       bounds={"controller.kp.1": (300.0, 2400.0)}, budget=12)
    assert result.x_start == (600.0,) and result.n_evaluations <= 13
    assert result.f_start == _tracking_error(paper, 600.0)
    assert result.f_best == _tracking_error(paper, result.x_best[0])  # re-simulated
    assert result.f_best <= 1.05 * samples[2] and result.x_best[0] > 1800.0
    assert result.improvement < -0.6
    worst = tune.tune(paper, scenario, ["controller.kp.1"], "max_tracking_error_theta1_rad",
                      bounds={"controller.kp.1": (300.0, 2400.0)}, budget=16, maximize=True)
    assert worst.f_best >= samples[0] * 0.98 and worst.x_best[0] < 320.0
    with pytest.raises(InputError, match="has 3 entries .* pick one: peak_current_a.1"):
        tune.tune(paper, scenario, ["controller.kp.1"], "peak_current_a")
    with pytest.raises(StudyError, match="unknown metric 'speed'"):
        tune.tune(paper, scenario, ["controller.kp.1"], "speed")


def test_tune_cli(capsys):
    args = ["tune", "paper-3", "--params", "controller.kp.1,controller.kd.1", "--objective",
            "max_tracking_error_theta1_rad", "--bounds", "controller.kp.1=300:2400",
            "controller.kd.1=2:40", "--budget", "6", "--dt-out", "5e-3"]
    assert cli.main(args + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["keys"] == ["controller.kp.1", "controller.kd.1"]
    assert out["before"] == {"controller.kp.1": 600.0, "controller.kd.1": 10.0}
    assert out["objective_best"] <= out["objective_before"] and out["evaluations"] <= 7
    assert out["bounds"] == [[300.0, 2400.0], [2.0, 40.0]]
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert "max_tracking_error_theta1_rad: 0.0" in text and "[controller]\nkp = [" in text
    for extra, message in (
            (["--objective", "nope"], "unknown metric 'nope'"),
            (["--params", "controller.zz"], "no 'zz' in controller"),
            (["--bounds", "controller.kp.1=9:1"], "empty range"),
            (["--budget", "0"], "--budget must be >= 1"),
            (["--dt-out", "-1"], "--dt-out must be a positive number")):
        code = cli.main(args + extra)
        err = capsys.readouterr().err
        assert code == 2 and message in err and err.count("\n") == 1, err
    code = cli.main(["tune", "paper-7", "--params", "controller.kp.1", "--objective",
                     "max_path_deviation_mm"])
    assert code == 2 and "a paper case (paper-1" in capsys.readouterr().err


def test_tune_a_study_scenario(tmp_path, capsys):
    """CASE can be a study file: its robot and scenario (here a motion between two poses)."""
    study = tmp_path / "motion.toml"
    study.write_text("""
[scenario]
kind = "motion"
from_pose = [0.30, 0.10, 0.0, 0.0]
to_pose = [0.10, 0.30, 0.0, 0.0]
t_move = 1.0
dt_out = 5e-3
[[parameter]]
key = "controller.kp.2"
values = [1200]
""")
    code = cli.main(["tune", str(study), "--params", "controller.kp.2", "--objective",
                     "max_tracking_error_theta2_rad", "--bounds", "controller.kp.2=300:4800",
                     "--budget", "10", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["scenario"].startswith("motion between two poses")
    assert out["objective_best"] < 0.5 * out["objective_before"]
    assert out["best"]["controller.kp.2"] > 2400.0
    code = cli.main(["tune", str(study), "--params", "controller.kp.2", "--objective",
                     "max_tracking_error_theta2_rad", "--robot", "cobra600"])
    assert code == 2 and "drop --robot" in capsys.readouterr().err


def test_tune_refuses_a_scenario_that_fails_at_the_start(paper):
    unreachable = Scenario(kind="motion", pose_from=(0.45, 0.0, 0.0, 0.0),
                           pose_to=(0.2, 0.2, 0.0, 0.0), t_move=1.0, t_end=2.0, dt_out=5e-3)
    with pytest.raises(tune.ScarasimError, match="nothing to start from: UnreachableError"):
        tune.tune(paper, unreachable, ["controller.kp.1"], "max_path_deviation_mm")
    with pytest.raises(InputError, match="method 'simplex': allowed powell"):
        tune.minimize_bounded(bowl, [0.5, 2.0], [(0, 1), (1, 10)], method="simplex")
    with pytest.raises(InputError, match="budget must be >= 1"):
        tune.minimize_bounded(bowl, [0.5, 2.0], [(0, 1), (1, 10)], budget=0)
