"""Design studies (issue 9): study files, plans, runs, failures, streaming results, resume.

Independent checks: the quill's steady droop by hand (-R m3 g / (k3 eta KT kp3)), a direct
``simulate`` of the same modified robot, brute-force Pareto dominance, and a study killed with
SIGKILL part-way and resumed.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scarasim import cli, load_robot
from scarasim.motion import scenarios
from scarasim.sim import simulation
from scarasim.jobs import sweep
from scarasim.jobs.sweep import StudyError, store

SCARASIM = str(Path(sys.executable).parent / "scarasim")

PAPER_STUDY = """
[study]
name = "small"
metrics = ["max_path_deviation_mm", "peak_current_a.1", "final_error_d3_m"]
[scenario]
kind = "paper"
case = "paper-3"
dt_out = 5e-3
[[parameter]]
key = "drives.1.gear_ratio"
values = [60, 120]
[[parameter]]
key = "controller.kp.1"
values = [300, 1200]
"""


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def cli_run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------- plans


def test_grid_plan_order_values_and_ids(tmp_path):
    path = write(tmp_path, PAPER_STUDY.replace("values = [300, 1200]",
                                               "range = [100, 10000]\nnum = 3\nscale = 'log'"))
    study = sweep.load_study(path)
    runs = sweep.plan_runs(study)
    # every combination, the last parameter fastest; log spacing by hand: 100, 1000, 10000
    assert [r.as_dict() for r in runs] == [
        {"drives.1.gear_ratio": g, "controller.kp.1": k}
        for g in (60.0, 120.0) for k in (100.0, 1000.0, 10000.0)]
    assert [r.index for r in runs] == list(range(6))
    assert len({r.run_id for r in runs}) == 6
    again = sweep.plan_runs(sweep.load_study(path))
    assert [r.run_id for r in again] == [r.run_id for r in runs]  # stable across loads
    assert runs[0].run_id == sweep.run_id({"controller.kp.1": 100, "drives.1.gear_ratio": 60})
    assert study.metrics == ("max_path_deviation_mm", "peak_current_a.1", "final_error_d3_m")


def test_linear_range_list_and_metric_expansion(tmp_path):
    text = PAPER_STUDY.replace("values = [300, 1200]", "range = [1, 2]\nnum = 5")
    runs = sweep.plan_runs(sweep.load_study(write(tmp_path, text)))
    assert [r.as_dict()["controller.kp.1"] for r in runs[:5]] == [1.0, 1.25, 1.5, 1.75, 2.0]
    text = PAPER_STUDY.replace('name = "small"', 'name = "l"\nmethod = "list"').replace(
        '"peak_current_a.1"', '"peak_current_a"')
    study = sweep.load_study(write(tmp_path, text))
    assert [r.as_dict() for r in sweep.plan_runs(study)] == [
        {"drives.1.gear_ratio": 60.0, "controller.kp.1": 300.0},
        {"drives.1.gear_ratio": 120.0, "controller.kp.1": 1200.0}]
    assert study.metrics == ("max_path_deviation_mm", "peak_current_a.1", "peak_current_a.2",
                             "peak_current_a.3", "final_error_d3_m")


def test_random_plan_is_seeded_and_inside_the_range(tmp_path):
    text = """
[study]
method = "random"
samples = 50
seed = {seed}
[scenario]
case = "paper-1"
[[parameter]]
key = "links.quill.mass"
range = [0.2, 0.8]
[[parameter]]
key = "controller.kd.1"
range = [1, 100]
scale = "log"
"""
    a = sweep.plan_runs(sweep.load_study(write(tmp_path, text.format(seed=7))))
    b = sweep.plan_runs(sweep.load_study(write(tmp_path, text.format(seed=7))))
    c = sweep.plan_runs(sweep.load_study(write(tmp_path, text.format(seed=8))))
    assert len(a) == 50 and [r.values for r in a] == [r.values for r in b]
    assert [r.values for r in a] != [r.values for r in c]
    m = np.array([r.as_dict()["links.quill.mass"] for r in a])
    kd = np.array([r.as_dict()["controller.kd.1"] for r in a])
    assert np.all((0.2 <= m) & (m <= 0.8)) and np.all((1 <= kd) & (kd <= 100))
    # log-uniform: about half the draws below the geometric middle sqrt(1 * 100) = 10
    assert 15 <= np.sum(kd < 10.0) <= 35
    # the same uniforms as numpy's generator seeded 7, mapped by hand
    u = np.random.default_rng(7).uniform(size=(50, 2))
    assert np.allclose(m, 0.2 + 0.6 * u[:, 0], rtol=0, atol=1e-15)
    assert np.allclose(kd, np.exp(u[:, 1] * math.log(100.0)), rtol=1e-14)


# --------------------------------------------------------------------------- runs


def test_values_reach_the_robot_quill_droop_by_hand(tmp_path):
    """At rest the quill's drive holds m3 g: i = m3 g / (k3 eta KT) and V = R i = kp3 e3, so
    the final d3 error is -R m3 g / (k3 eta KT kp3) (k3 = 2 / D, eta3 = 1)."""
    text = """
[study]
metrics = ["final_error_d3_m", "peak_current_a.3"]
[scenario]
case = "paper-1"
dt_out = 5e-3
[[parameter]]
key = "links.quill.mass"
values = [0.2, 0.8]
[[parameter]]
key = "controller.kp.3"
values = [1500, 3000]
"""
    study = sweep.load_study(write(tmp_path, text))
    outcome = sweep.run_study(study, tmp_path / "out", workers=1, progress=False)
    assert outcome.computed == 4 and outcome.failed == 0
    R, KT, D, g = 3.5, 0.047, 0.030, 9.81
    for row in sweep.read_results(tmp_path / "out"):
        m3, kp3 = row["links.quill.mass"], row["controller.kp.3"]
        droop = -R * m3 * g / ((2.0 / D) * 1.0 * KT * kp3)
        assert row["final_error_d3_m"] == pytest.approx(droop, rel=1e-6), row
        assert row["status"] == "ok" and row["error"] == ""
    # one row against a direct simulation of the same modified robot: identical numbers
    row = outcome.rows[3]
    robot = load_robot("paper").with_values({"links.quill.mass": 0.8, "controller.kp.3": 3000})
    res = simulation.simulate(robot, scenarios.paper_reference(robot, "paper-1"), dt_out=5e-3)
    assert row["final_error_d3_m"] == res.summary["final_error_d3_m"]
    assert row["peak_current_a.3"] == res.summary["peak_current_a"][2]


FAIL_STUDY = """
[study]
name = "failures"
method = "list"
metrics = ["max_path_deviation_mm", "peak_current_a.3"]
[scenario]
kind = "motion"
from_pose = [0.30, 0.10, 0.0, 0.0]
to_pose = [0.10, 0.30, 0.0, 0.0]
t_move = 1.0
dt_out = 5e-3
[[parameter]]
key = "geometry.L2"
values = [0.15, 0.05, 0.15, 0.15]
[[parameter]]
key = "drives.3.L"
values = [1.3e-3, 1.3e-3, 0.0, 2e-3]
"""


def test_failing_runs_are_recorded_and_the_rest_finish(tmp_path, monkeypatch):
    """L2 = 0.05 makes the start pose unreachable (r = 0.316 m > L1 + L2 = 0.30 m); L = 0 is
    refused by the robot's validation; a diverged simulation and an unexpected exception are
    recorded too."""
    real = simulation.simulate

    def flaky(robot, reference, **kw):
        if robot.drives[2].L == 2e-3:
            return dataclasses.replace(real(robot, reference, **kw), success=False,
                                       message="simulation diverged at t = 0.1 s")
        return real(robot, reference, **kw)

    monkeypatch.setattr(simulation, "simulate", flaky)
    study = sweep.load_study(write(tmp_path, FAIL_STUDY))
    outcome = sweep.run_study(study, tmp_path / "out", workers=1, progress=False)
    rows = sweep.read_results(tmp_path / "out")
    assert [r["status"] for r in rows] == ["ok", "failed", "failed", "failed"]
    assert outcome.failed == 3 and outcome.computed == 4
    assert rows[0]["error"] == "" and 0 < rows[0]["max_path_deviation_mm"] < 1.0
    assert rows[1]["error"].startswith("UnreachableError: ")
    assert "0.3 m" in rows[1]["error"]  # the outer radius L1 + L2 of the modified robot
    assert "[drives.3] L = 0.0: must be > 0 H" in rows[2]["error"]
    assert rows[3]["error"] == "simulation diverged at t = 0.1 s"
    for r in rows[1:]:
        assert math.isnan(r["max_path_deviation_mm"]) and math.isnan(r["peak_current_a.3"])

    def broken(robot, reference, **kw):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(simulation, "simulate", broken)
    row = sweep.run_one(study.setup, sweep.plan_runs(study)[0])
    assert row["status"] == "failed" and row["error"] == "unexpected ZeroDivisionError: a bug"


def test_folder_guard_and_resume_in_process(tmp_path):
    path = write(tmp_path, PAPER_STUDY.replace("values = [60, 120]", "values = [60]"))
    out = tmp_path / "out"
    first = sweep.run_study(sweep.load_study(path), out, progress=False)
    assert (first.computed, first.reused) == (2, 0)
    # by default the first runs are timed in-process: two short runs start no processes
    assert first.where.startswith("1 local worker (in-process: 2 runs of ")
    assert {r["worker"] for r in first.rows} == {f"{socket.gethostname()}:{os.getpid()}"}
    with pytest.raises(StudyError, match="already holds a study; pass --resume"):
        sweep.run_study(sweep.load_study(path), out, workers=1, progress=False)
    again = sweep.run_study(sweep.load_study(path), out, workers=1, resume=True, progress=False)
    assert (again.computed, again.reused) == (0, 2)
    assert [r["computed_at"] for r in again.rows] == [r["computed_at"] for r in first.rows]
    other = write(tmp_path, PAPER_STUDY.replace('"paper-3"', '"paper-2"'), "other.toml")
    with pytest.raises(StudyError, match="different study .*differs in: scenario"):
        sweep.run_study(sweep.load_study(other), out, workers=1, resume=True, progress=False)
    assert not list((out / "parts").glob("*.parquet"))  # folded into results.parquet


def test_read_results_merges_parts_once(tmp_path):
    """A kill between writing results.parquet and deleting the parts it holds leaves runs in
    both: each is read once, in plan order."""
    import pyarrow.parquet as pq

    schema = sweep.results_schema(["a"], ["m"])

    def row(i):
        return {"run_id": f"id{i}", "index": i, "a": float(i), "m": 10.0 * i, "status": "ok",
                "error": "", "wall_time_s": 0.1, "computed_at": 1.0, "worker": "w:1"}

    store._write_table(tmp_path / "results.parquet", [row(0), row(1)], schema)
    store._write_table(tmp_path / "parts" / "part-x-00001.parquet", [row(2), row(1)], schema)
    (tmp_path / "parts" / ".part-x-00002.parquet.tmp").write_bytes(b"half a file")
    rows = sweep.read_results(tmp_path)
    assert [r["run_id"] for r in rows] == ["id0", "id1", "id2"]
    assert [r["m"] for r in rows] == [0.0, 10.0, 20.0]
    assert pq.read_table(tmp_path / "results.parquet").schema.equals(schema)


# --------------------------------------------------------------------------- bad study files


BAD = [
    ("[study]\nnmae = 'x'\n", "unknown key 'nmae' in \\[study\\]; allowed: name"),
    ("[stduy]\n", "unknown key 'stduy' in the study file"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nvalues = []\n", "values = \\[\\]: must be a non-empty"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nrange = [5, 5]\nnum = 3\n", "empty range"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nrange = [500, 100]\nnum = 3\n", "empty range"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nrange = [100, 500]\nnum = 1\n",
     "num = 1: must be an integer >= 2"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nvalues = [100, 'fast']\n",
     "values: 'fast'\\): not a finite number|values: 'fast': not a finite number"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nvalues = [100, true]\n", "values: True: not a"),
    ("[[parameter]]\nkey = 'drives.4.L'\nvalues = [1e-3]\n",
     "no key 'drives.4.L': no '4' in drives; have: 1, 2, 3"),
    ("[[parameter]]\nkey = 'links.quill.colour'\nvalues = [1]\n",
     "no 'colour' in links.quill; have: mass, inertia"),
    ("[[parameter]]\nkey = 'controller.kp'\nvalues = [1]\n",
     "holds a list of 3 values; address one as controller.kp.1 .. controller.kp.3"),
    ("[[parameter]]\nkey = 'controller.kp.4'\nvalues = [1]\n", "'4' must be an index 1..3"),
    ("[[parameter]]\nkey = 'name'\nvalues = [1]\n", "'name' = 'paper' is not a number"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nvalues = [1, 1]\n", "1 given more than once"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nvalues = [1]\nscale = 'log'\n",
     "num and scale go with range"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nrange = [0, 10]\nnum = 3\nscale = 'log'\n",
     "scale 'log' needs low > 0"),
    ("[[parameter]]\nkey = 'controller.kp.1'\nvalue = [1]\n",
     "unknown key 'value' in \\[\\[parameter\\]\\] 2; allowed: key, values"),
    ("[study]\nmetrics = ['max_path_deviaton_mm']\n",
     "unknown metric 'max_path_deviaton_mm'; allowed: .*max_path_deviation_mm"),
    ("[study]\nmetrics = ['peak_current_a.4']\n",
     "'peak_current_a' has 3 entries .* peak_current_a.1 .. peak_current_a.3"),
    ("[study]\nmetrics = ['message']\n", "unknown metric 'message'"),
    ("[study]\nmethod = 'sobol'\n", "method = 'sobol': must be one of grid, list, random"),
    ("[study]\nmethod = 'random'\n", "samples missing: required: an integer >= 1"),
    ("[study]\nmethod = 'list'\n", "method 'list' takes values"),
    ("[study]\nrobot = 'nosuch.toml'\n", "robot = 'nosuch.toml': robot 'nosuch.toml': no such file"),
    ("[study]\nrobot = 'cobra600'\n", "no inertial data for dynamics"),
    ("[scenario]\ncase = 'paper-9'\n", "case = 'paper-9': must be one of paper-1"),
    ("[scenario]\nkind = 'teleport'\n", "kind = 'teleport': must be one of paper, motion"),
    ("[scenario]\nt_end = -1\n", "t_end = -1: must be > 0"),
    ("[scenario]\nspeed = 2\n", "unknown key 'speed' in \\[scenario\\] \\(kind 'paper'\\)"),
    ("[scenario]\nt_move = 3.0\n", "t_move = 3: longer than t_end = 2.5 s"),
    ("[scenario]\ndt_out = 3.0\n", "dt_out = 3: must be < t_end = 2.5 s"),
    ("[scenario]\nkind = 'motion'\nfrom = [0, 1, 0, 0]\n",
     "give exactly one of to \\(joint values\\) and to_pose"),
    ("[scenario]\nkind = 'motion'\nfrom = [0, 1, 0, 0]\nfrom_pose = [0.3, 0, 0, 0]\n"
     "to = [1, 1, 0, 0]\n", "give exactly one of from \\(joint values\\) and from_pose"),
    ("[scenario]\nkind = 'motion'\nfrom = [0, 1, 0]\nto = [1, 1, 0, 0]\n",
     "from = \\[0, 1, 0\\]: must be 4 finite numbers \\(theta1, theta2, d3, theta4\\)"),
    ("[scenario]\nkind = 'motion'\nfrom = [0, 1, 0, 0]\nto = [1, 1, 0, 0]\nelbow = 'up'\n",
     "elbow = 'up': must be one of pos, neg"),
    ("[scenario]\nkind = 'motion'\nfrom = [0, 1, 0, 0]\nto = [1, 1, 0, 0]\ncase = 'paper-1'\n",
     "unknown key 'case' in \\[scenario\\] \\(kind 'motion'\\)"),
    ("[scenario]\nkind = 'drilling'\n", "\\[scenario\\] job: missing"),
    ("[scenario]\nkind = 'drilling'\njob = 'nojob.toml'\n", "job = 'nojob.toml': "),
]


@pytest.mark.parametrize("extra, message", BAD)
def test_bad_study_files_fail_before_any_run(tmp_path, extra, message):
    base = {
        "study": "[study]\nname = 'bad'\n",
        "scenario": "[scenario]\ncase = 'paper-3'\n",
        "parameter": "[[parameter]]\nkey = 'drives.1.gear_ratio'\nvalues = [60, 90]\n",
    }
    head = extra.split("\n", 1)[0]
    text = extra
    if head == "[study]":
        text = extra + base["scenario"] + base["parameter"]
    elif head == "[scenario]":
        text = base["study"] + extra + base["parameter"]
    elif head.startswith("[[parameter"):
        text = base["study"] + base["scenario"] + base["parameter"] + extra
    else:
        text = base["study"] + base["scenario"] + base["parameter"] + extra
    if "method = 'list'" in extra:  # a range under method 'list'
        text += "[[parameter]]\nkey = 'controller.kp.1'\nrange = [1, 2]\nnum = 2\n"
    path = write(tmp_path, text)
    with pytest.raises(StudyError) as err:
        sweep.load_study(path)
    assert str(path) in str(err.value)
    assert err.value.args[0].count("\n") == 0
    import re

    assert re.search(message, str(err.value)), str(err.value)


def test_list_lengths_and_toml_errors(tmp_path):
    text = PAPER_STUDY.replace('name = "small"', 'method = "list"').replace(
        "values = [300, 1200]", "values = [300, 600, 1200]")
    with pytest.raises(StudyError, match="same number of values for every parameter; got "
                                         "drives.1.gear_ratio: 2, controller.kp.1: 3"):
        sweep.load_study(write(tmp_path, text))
    with pytest.raises(StudyError, match="not valid TOML"):
        sweep.load_study(write(tmp_path, "[study\nname = 1"))
    with pytest.raises(StudyError, match="cannot read the study file"):
        sweep.load_study(tmp_path / "missing.toml")


def test_cli_bad_study_exit_2_one_line_nothing_run(tmp_path, capsys):
    path = write(tmp_path, PAPER_STUDY.replace("values = [300, 1200]", "values = [300, 'x']"))
    out = tmp_path / "out"
    code, stdout, err = cli_run(capsys, "sweep", path, "--out", out)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("scarasim sweep: error: ") and "'x'" in err and str(path) in err
    assert not out.exists()
    code, _, err = cli_run(capsys, "sweep", path)
    assert code == 2 and "--out DIR is required" in err
    good = write(tmp_path, PAPER_STUDY, "good.toml")
    code, _, err = cli_run(capsys, "sweep", good, "--out", out, "--workers", "0")
    assert code == 2 and "--workers must be >= 1" in err
    code, _, err = cli_run(capsys, "sweep", good, "--out", out, "--workers", "2", "--dask",
                           "tcp://127.0.0.1:1")
    assert code == 2 and "not both" in err and not out.exists()


# --------------------------------------------------------------------------- CLI and figures


def test_cli_sweep_dry_run_and_plots(tmp_path, capsys):
    text = PAPER_STUDY + '[[parameter]]\nkey = "drives.1.L"\nvalues = [1.3e-3, 0.0]\n'
    path = write(tmp_path, text)
    code, stdout, _ = cli_run(capsys, "sweep", path, "--dry-run")
    assert code == 0 and "8 runs (grid over drives.1.gear_ratio (2) x controller.kp.1 (2) x " \
        "drives.1.L (2))" in stdout
    out = tmp_path / "out"
    code, stdout, err = cli_run(capsys, "sweep", path, "--out", out, "--workers", "1")
    assert code == 0, err
    assert "8 of 8 runs recorded: 4 ok, 4 failed" in stdout
    assert "8/8 runs, 4 failed" in err  # the progress line on stderr
    rows = sweep.read_results(out)
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) == 4 and all(r["drives.1.L"] == 1.3e-3 for r in ok)

    # the heatmap's cells are the best ok value over the third parameter; failed ones NaN
    from scarasim.views import sweep_plotting

    xs, ys, Z, n_failed, reduced = sweep_plotting.heatmap_grid(
        rows, "drives.1.gear_ratio", "controller.kp.1", "peak_current_a.1")
    assert xs == [60.0, 120.0] and ys == [300.0, 1200.0] and reduced
    for r in ok:
        assert Z[ys.index(r["controller.kp.1"]), xs.index(r["drives.1.gear_ratio"])] == \
            r["peak_current_a.1"]
    assert np.all(n_failed == 1)

    code, stdout, err = cli_run(capsys, "sweep-plot", out)
    assert code == 0, err
    pngs = sorted((out / "plots").glob("*.png"))
    assert [p.name for p in pngs] == ["heatmap_final_error_d3_m.png",
                                      "heatmap_max_path_deviation_mm.png",
                                      "heatmap_peak_current_a.1.png"]
    code, stdout, err = cli_run(capsys, "sweep-plot", out, "--pareto", "max_path_deviation_mm",
                                "peak_current_a.1", "--out", tmp_path / "front.png")
    assert code == 0, err
    code, stdout, err = cli_run(capsys, "sweep-plot", out, "--lines", "--x", "controller.kp.1",
                                "--metric", "peak_current_a.1", "--out", tmp_path / "l.png")
    assert code == 0, err
    import matplotlib.image

    for png in pngs + [tmp_path / "front.png", tmp_path / "l.png"]:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = matplotlib.image.imread(png)
        assert img.shape[0] > 400 and img.shape[1] > 600
        assert img[..., :3].std() > 0.05  # not blank
    for args, message in (
            (("--metric", "nope"), "not a metric of this study"),
            (("--x", "drives.2.L"), "not a parameter of this study"),
            (("--out", tmp_path / "one.png"), "--out names one file but 3 figures"),
            (("--pareto", "max_path_deviation_mm", "nope"), "--pareto nope")):
        code, _, err = cli_run(capsys, "sweep-plot", out, *args)
        assert code == 2 and message in err, err
    code, _, err = cli_run(capsys, "sweep-plot", tmp_path)
    assert code == 2 and "not a study folder" in err


def test_random_study_plots_as_points(tmp_path, capsys):
    """Random samples form no grid: the two-parameter figure is a scatter coloured by the
    metric (a heatmap would have a mostly empty cell per pair of sampled values)."""
    text = PAPER_STUDY.replace('name = "small"', 'method = "random"\nsamples = 40').replace(
        "values = [60, 120]", "range = [30, 200]").replace("values = [300, 1200]",
                                                           "range = [150, 2400]")
    out = tmp_path / "out"
    sweep.run_study(sweep.load_study(write(tmp_path, text)), out, workers=1, progress=False)
    rows = sweep.read_results(out)
    from matplotlib.collections import PathCollection, QuadMesh

    from scarasim.views import sweep_plotting

    ax = sweep_plotting.plot_heatmap(rows, "drives.1.gear_ratio", "controller.kp.1",
                                     "max_path_deviation_mm")
    assert not any(isinstance(c, QuadMesh) for c in ax.collections)
    points = [c for c in ax.collections if isinstance(c, PathCollection)]
    assert len(points) == 1 and len(points[0].get_offsets()) == 40
    assert np.allclose(points[0].get_array(), [r["max_path_deviation_mm"] for r in rows])
    code, _, err = cli_run(capsys, "sweep-plot", out, "--metric", "max_path_deviation_mm")
    assert code == 0, err
    assert (out / "plots" / "heatmap_max_path_deviation_mm.png").stat().st_size > 10_000


def test_progress_line_by_hand():
    stream = io.StringIO()
    bar = sweep.Progress(10, stream=stream)
    bar.start = 100.0
    bar.done, bar.failed = 4, 1
    # 4 runs in 2 s: 2 runs/s, 6 left: 3 s
    assert bar.line(now=102.0) == ("[#########...............] 4/10 runs, 1 failed, "
                                   "2.00 runs/s, ETA 0:03")
    bar.done = 10
    assert bar.line(now=175.0).endswith("took 1:15")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 20), st.integers(0, 20)), min_size=1, max_size=30))
def test_pareto_front_is_exactly_the_non_dominated_points(points):
    a = [p[0] for p in points]
    b = [p[1] for p in points]
    front = set(sweep.pareto_front(a, b))

    def dominated(i):
        return any(a[j] <= a[i] and b[j] <= b[i] and (a[j] < a[i] or b[j] < b[i])
                   for j in range(len(points)))

    non_dominated = {i for i in range(len(points)) if not dominated(i)}
    # duplicates of a front point: exactly one of them is listed
    assert front <= non_dominated
    assert {points[i] for i in front} == {points[i] for i in non_dominated}


# --------------------------------------------------------------------------- kill and resume


def test_killed_study_resumes_without_recomputing(tmp_path):
    """SIGKILL the study process after some runs; the folder stays readable, the workers go,
    and --resume computes exactly the missing runs."""
    # 600 runs of a few ms each; the kill follows the second finished chunk within
    # milliseconds, leaving most runs to the resumed study (with 30 or 90 runs a loaded
    # machine finished them all before the watcher saw two)
    text = PAPER_STUDY.replace('values = [60, 120]', 'values = [30, 60, 120]').replace(
        'values = [300, 1200]', 'range = [150, 2400]\nnum = 200').replace("5e-3", "1e-3")
    n_runs = 600
    path = write(tmp_path, text)
    out = tmp_path / "out"
    args = [SCARASIM, "sweep", str(path), "--out", str(out), "--workers", "2",
            "--chunk-size", "1"]
    import pyarrow.parquet  # noqa: F401  (loaded now: loading it in the watch took long
    # enough for a fast study to finish every run)
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        # count the part files (a fold every few seconds moves them into results.parquet)
        if len(list((out / "parts").glob("part-*.parquet"))) >= 2 or \
                ((out / "results.parquet").exists() and len(sweep.read_results(out)) >= 2):
            break
        time.sleep(0.003)
    assert proc.poll() is None, "the study finished before it could be killed: " + \
        proc.stderr.read().decode()
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    proc.stdout.close()
    proc.stderr.close()
    killed_at = time.time()
    survived = sweep.read_results(out)  # readable after the kill
    assert 2 <= len(survived) < n_runs
    by_id = {r["run_id"]: r for r in survived}
    assert len(by_id) == len(survived)
    # the worker processes stop once their parent is gone
    pids = {int(r["worker"].rsplit(":", 1)[1]) for r in survived}
    for _ in range(60):
        alive = [p for p in pids if _alive(p)]
        if not alive:
            break
        time.sleep(0.1)
    assert not alive, f"orphaned workers {alive}"

    # resumed in-process (--workers 1): no second pool start-up to wait for
    p = subprocess.run(args[:-4] + ["--workers", "1", "--resume"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert f"computed {n_runs - len(survived)} runs" in p.stdout
    assert f"; {len(survived)} from before" in p.stdout
    final = sweep.read_results(out)
    assert len(final) == n_runs and len({r["run_id"] for r in final}) == n_runs
    assert [r["index"] for r in final] == list(range(n_runs))
    assert {r["run_id"] for r in final} == {r.run_id for r in
                                            sweep.plan_runs(sweep.load_study(path))}
    for r in final:
        if r["run_id"] in by_id:  # kept, not recomputed
            assert r["computed_at"] == by_id[r["run_id"]]["computed_at"]
            assert r["worker"] == by_id[r["run_id"]]["worker"]
        else:
            assert r["computed_at"] >= killed_at - 1.0
    assert all(r["status"] == "ok" for r in final)
    assert not list((out / "parts").glob("*.parquet"))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not alive
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


# --------------------------------------------------------------------------- drilling jobs


@pytest.mark.skipif(not (Path(__file__).parents[1] / "examples" / "drill_job.toml").is_file(),
                    reason="no example drilling job")
def test_drilling_study_applies_a_swept_gain_the_job_also_sets(tmp_path):
    """The job sets ki.3 = 60000 (PID on the quill); a study sweeping ki.3 must win over it.
    With ki.3 = 0 the quill holds the dwell against gravity and the 8 N thrust with the PD
    droop R (m3 g - F0) / (k3 eta KT kp3) = 3.5 * (3.924 - 8) / (66.67 * 0.047 * 3000) m,
    1.518 mm short: outside the job's 0.1 mm, a failed run that keeps its metrics."""
    from scarasim.jobs import drilling

    job_file = Path(__file__).parents[1] / "examples" / "drill_job.toml"
    path = write(tmp_path, f"""
[study]
metrics = ["max_depth_error_mm", "cycle_time_s", "holes_ok"]
[scenario]
kind = "drilling"
job = "{job_file}"
[[parameter]]
key = "controller.ki.3"
values = [0, 60000]
""")
    study = sweep.load_study(path)
    assert study.robot.controller.type == "pid"  # the job's robot, the job's [controller]
    sweep.run_study(study, tmp_path / "out", workers=1, progress=False)
    pd, pid = sweep.read_results(tmp_path / "out")
    droop_mm = 3.5 * (0.4 * 9.81 - 8.0) / ((2 / 0.030) * 0.047 * 3000.0) * 1e3
    assert pd["status"] == "failed" and "depth error" in pd["error"]
    assert pd["max_depth_error_mm"] == pytest.approx(abs(droop_mm), rel=0.03)
    assert pd["holes_ok"] == 0
    direct = drilling.simulate_job(drilling.load_job(job_file)).summary
    assert pid["status"] == "ok"
    assert pid["max_depth_error_mm"] == direct["max_depth_error_mm"] < 0.1
    assert pid["cycle_time_s"] == direct["cycle_time_s"]
    with pytest.raises(StudyError, match="unknown metric 'max_path_deviation_mm'"):
        sweep.load_study(write(tmp_path, path.read_text().replace(
            '"holes_ok"', '"max_path_deviation_mm"')))


def test_ctrl_c_saves_what_finished_and_a_busy_folder_is_refused(tmp_path):
    """SIGINT: exit 130 with the number of saved runs; meanwhile a second study on the same
    folder is refused (the folder lock).  4,000 runs: with today's kernels 400 could all
    finish before the signal came."""
    text = PAPER_STUDY.replace('name = "small"', 'method = "random"\nsamples = 4000').replace(
        "values = [60, 120]", "range = [30, 200]").replace("values = [300, 1200]",
                                                           "range = [150, 2400]")
    path = write(tmp_path, text)
    out = tmp_path / "out"
    proc = subprocess.Popen([SCARASIM, "sweep", str(path), "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "parts").is_dir() and sweep.read_results(out):
            break
        time.sleep(0.005)
    with pytest.raises(StudyError, match="is in use by another scarasim sweep \\(pid "
                                         f"{proc.pid} on "):
        sweep.run_study(sweep.load_study(path), out, workers=1, resume=True, progress=False)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    saved = len(sweep.read_results(out))
    assert 1 <= saved < 4000
    assert err.rstrip().endswith(f"interrupted; {saved} of 4000 runs are saved in {out}; "
                                 "continue with --resume")
    assert "Traceback" not in err


def test_folder_and_plot_error_paths(tmp_path, capsys):
    path = write(tmp_path, PAPER_STUDY.replace("values = [60, 120]", "values = [60]"))
    orphan = tmp_path / "orphan"
    store._write_table(orphan / "results.parquet", [], sweep.results_schema(["a"], ["m"]))
    with pytest.raises(StudyError, match="holds results without study.json"):
        sweep.run_study(sweep.load_study(path), orphan, workers=1, progress=False)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "study.json").write_text("{not json")
    with pytest.raises(StudyError, match="study.json: unreadable"):
        sweep.run_study(sweep.load_study(path), broken, workers=1, resume=True, progress=False)
    code, _, err = cli_run(capsys, "sweep", path, "--out", tmp_path / "x", "--chunk-size", "0")
    assert code == 2 and "--chunk-size must be >= 1" in err
    out = tmp_path / "out"
    sweep.run_study(sweep.load_study(path), out, workers=1, progress=False)
    for args, message in ((("--lines", "--y", "controller.kp.1"), "--lines draws against --x"),
                          (("--x", "controller.kp.1", "--y", "controller.kp.1"), "both"),
                          (("--metric", "peak_current_a.1", "--out", tmp_path / "a.jpg"),
                           "must end in .png")):
        code, _, err = cli_run(capsys, "sweep-plot", out, *args)
        assert code == 2 and message in err, err
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "study.json").write_text((out / "study.json").read_text())
    code, _, err = cli_run(capsys, "sweep-plot", empty)
    assert code == 2 and "no finished runs yet" in err


def test_resume_removes_temporary_files_of_a_killed_writer(tmp_path):
    """A SIGKILL during a part's write leaves atomic_path's temporary file; resuming (under the
    folder lock) removes it and keeps the real parts."""
    schema = sweep.results_schema(["a"], ["m"])
    (tmp_path / "parts").mkdir()
    real = tmp_path / "parts" / "part-1-00001.parquet"
    store._write_table(real, [{"run_id": "id0", "index": 0, "status": "ok", "error": "",
                               "wall_time_s": 0.0, "computed_at": 0.0, "worker": "w",
                               "a": 1.0, "m": 2.0}], schema)
    stale = [tmp_path / "parts" / ".part-1-00002.parquet.x1y2.parquet",
             tmp_path / ".results.parquet.abc.parquet"]
    for f in stale:
        f.write_bytes(b"half a parquet file")
    s = store._ResultStore(tmp_path, schema)
    s.load_existing()
    assert not any(f.exists() for f in stale)
    assert real.exists() and list(s.rows) == ["id0"]
