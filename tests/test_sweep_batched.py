"""Sweeps through the batch (issue 15): a chunk's runs that share a reference are integrated
together, and each row equals its one-by-one run (``run_one``, through ``simulate``) bit for
bit; failures, small groups and robots the compiled paper loop cannot run go one by one as
before; a batched study killed with SIGKILL resumes without computing its saved chunks again.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import scarasim

from scarasim.common.errors import InputError
from scarasim.jobs import sweep
from scarasim.jobs.sweep import batched, plan
from scarasim.jobs.sweep.study import CLOSED_LOOP_CATALOG
from scarasim.sim import batch, kernel, simulation

SCARASIM = str(Path(sys.executable).parent / "scarasim")

#: every numeric summary key a study can collect, but the run's wall time
ALL_METRICS = [m for m in CLOSED_LOOP_CATALOG if m != "wall_time_s"]


def study_of(tmp_path: Path, scenario: str, parameters: str, metrics=ALL_METRICS,
             method: str = "list", robot: str = "paper") -> sweep.Study:
    path = tmp_path / "study.toml"
    path.write_text(f'[study]\nrobot = "{robot}"\nmethod = "{method}"\n'
                    f"metrics = {list(metrics)!r}\n"
                    f"[scenario]\n{scenario}\n{parameters}".replace("'", '"'))
    return sweep.load_study(path)


def same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float)
                      and math.isnan(a) and math.isnan(b))


def assert_rows_equal_one_by_one(study, rows) -> None:
    """Every column but the timing ones equals the run's own ``run_one`` row."""
    runs = sweep.plan_runs(study)
    assert [r["index"] for r in rows] == [r.index for r in runs]
    for run, row in zip(runs, rows):
        one = sweep.run_one(study.setup, run)
        for key in one:
            if key not in ("wall_time_s", "computed_at"):
                assert same(row[key], one[key]), (run.index, key, row[key], one[key])


@pytest.fixture
def simulate_calls(monkeypatch):
    """The runs that went through simulate() (the one-by-one path), by kp.1."""
    calls, real = [], simulation.simulate

    def counted(robot, reference, **kw):
        calls.append(robot.controller.kp[0])
        return real(robot, reference, **kw)

    monkeypatch.setattr(simulation, "simulate", counted)
    return calls


PAPER_1 = 'kind = "paper"\ncase = "paper-1"\ndt_out = 5e-3'
KP = [300.0, 400.0, 500.0, 600.0, 700.0, 800.0, 900.0, 1000.0, 1100.0, 1200.0]


def test_a_batched_chunk_gives_the_one_by_one_rows_bit_for_bit(tmp_path, simulate_calls):
    """Gains, an arm length (another tool path: the paper case's joint reference stays) and a
    resistance the robot file refuses, in one chunk: the nine accepted runs in one batch, the
    refused one recorded as failed, every number equal to the one-by-one run's."""
    l2 = [0.15, 0.13, 0.15, 0.17, 0.15, 0.15, 0.14, 0.15, 0.15, 0.15]
    r1 = [3.5] * 5 + [0.0] + [3.5] * 4
    study = study_of(tmp_path, PAPER_1, "".join(
        f'[[parameter]]\nkey = "{k}"\nvalues = {v}\n'
        for k, v in (("controller.kp.1", KP), ("geometry.L2", l2), ("drives.1.R", r1))))
    rows = sweep.run_chunk(sweep.plan_runs(study), study.setup)
    assert simulate_calls == []  # nothing went one by one (the refused run fails before)
    assert [r["status"] for r in rows] == ["ok"] * 5 + ["failed"] + ["ok"] * 4
    assert "[drives.1] R = 0.0: must be > 0 ohm" in rows[5]["error"]
    assert len({r["computed_at"] for i, r in enumerate(rows) if i != 5}) == 1  # one batch
    # the variants really differ (a batch that ran one robot nine times would not)
    assert len({r["max_path_deviation_mm"] for r in rows if r["status"] == "ok"}) == 9
    assert_rows_equal_one_by_one(study, rows)


def test_pose_targets_group_by_reference_and_small_groups_go_one_by_one(tmp_path,
                                                                         simulate_calls):
    """Pose targets are solved by IK on each variant: eight runs with L2 = 0.15 share a
    reference (one batch), three with L2 = 0.16 are too few to batch, L2 = 0.05 cannot
    reach the start pose."""
    l2 = [0.15] * 4 + [0.16, 0.05, 0.16] + [0.15] * 4 + [0.16]
    kp = KP + [1300.0, 1400.0]
    study = study_of(tmp_path, 'kind = "motion"\nfrom_pose = [0.30, 0.10, 0.0, 0.0]\n'
                     'to_pose = [0.10, 0.30, 0.0, 0.0]\nt_move = 1.0\ndt_out = 5e-3',
                     f'[[parameter]]\nkey = "controller.kp.1"\nvalues = {kp}\n'
                     f'[[parameter]]\nkey = "geometry.L2"\nvalues = {l2}\n',
                     metrics=["max_path_deviation_mm", "peak_current_a.1", "left_joint_limits"])
    rows = sweep.run_chunk(sweep.plan_runs(study), study.setup)
    assert sorted(simulate_calls) == [700.0, 900.0, 1400.0]  # the L2 = 0.16 runs
    assert rows[5]["status"] == "failed" and rows[5]["error"].startswith("UnreachableError")
    assert all(r["status"] == "ok" for i, r in enumerate(rows) if i != 5)
    assert_rows_equal_one_by_one(study, rows)


def test_sampled_controllers_and_drilling_go_one_by_one(tmp_path, monkeypatch):
    """A robot with a sampled controller is not the compiled paper loop's: its runs go
    through simulate() one by one, as before.  (Routing only: simulate() stands in with the
    continuous robot's run, since a sampled run compiles its loop for many seconds.)"""
    paper = Path(scarasim.__file__).parent / "model" / "presets" / "paper.toml"
    robot_file = tmp_path / "sampled.toml"
    robot_file.write_text(paper.read_text().replace("[controller]\n",
                                                    "[controller]\nsample_rate = 500.0\n"))
    continuous, real, calls = scarasim.load_robot("paper"), simulation.simulate, []

    def stand_in(robot, reference, **kw):
        calls.append((robot.controller.servo is not None, robot.controller.kp[0]))
        return real(continuous, reference, **kw)

    monkeypatch.setattr(simulation, "simulate", stand_in)
    study = study_of(tmp_path, PAPER_1, f'[[parameter]]\nkey = "controller.kp.1"\nvalues = '
                     f"{KP[:8]}\n", metrics=["max_path_deviation_mm"],
                     robot=str(robot_file))
    assert not batched.batchable(study.setup)
    rows = sweep.run_chunk(sweep.plan_runs(study), study.setup)
    assert calls == [(True, kp) for kp in KP[:8]] and all(r["status"] == "ok" for r in rows)
    drilling = sweep.RunSetup(robot=continuous, metrics=(),
                              scenario=sweep.Scenario(kind="drilling"))
    assert not batched.batchable(drilling)


def test_a_variant_failing_in_the_batch_is_recorded_and_its_chunk_goes_on(tmp_path,
                                                                          monkeypatch):
    """The kp.1 = 700 variant stops in the compiled loop (status DIVERGED, as a run past the
    state bound does, injected here in both paths): its row says what simulate() says, the
    nine others are computed."""
    real_batch, real_simulate = kernel.integrate_batch, simulation.simulate
    kp_slot = kernel.P_DRIVE + kernel.D_KP

    def diverging_batch(X0, t, Ps, *args):
        Y, status, *rest = real_batch(X0, t, Ps, *args)
        status[Ps[:, kp_slot] == 700.0] = kernel.DIVERGED
        return (Y, status, *rest)

    def diverging_simulate(robot, reference, **kw):
        res = real_simulate(robot, reference, **kw)
        if robot.controller.kp[0] == 700.0:
            return dataclasses.replace(res, success=False,
                                       message="simulation diverged at t = 0.1 s")
        return res

    monkeypatch.setattr(kernel, "integrate_batch", diverging_batch)
    monkeypatch.setattr(simulation, "simulate", diverging_simulate)
    study = study_of(tmp_path, PAPER_1, f'[[parameter]]\nkey = "controller.kp.1"\n'
                     f"values = {KP}\n", metrics=["max_path_deviation_mm", "n_steps"])
    outcome = sweep.run_study(study, tmp_path / "out", workers=1, progress=False)
    rows = sweep.read_results(tmp_path / "out")
    assert (outcome.computed, outcome.failed) == (10, 1)
    assert rows[4]["status"] == "failed"
    assert rows[4]["error"] == "simulation diverged at t = 0.1 s"
    assert math.isnan(rows[4]["max_path_deviation_mm"]) and math.isnan(rows[4]["n_steps"])
    assert all(r["status"] == "ok" and r["n_steps"] > 0 for i, r in enumerate(rows) if i != 4)
    assert_rows_equal_one_by_one(study, rows)


def test_batch_chunk_sizes_and_bad_tool_keys(tmp_path):
    assert plan.batch_chunk_size(10_000, 8) == plan.BATCH_CHUNK
    assert plan.batch_chunk_size(1, 1) == batched.MIN_BATCH
    assert plan.batch_chunk_size(100, 1) == 25
    study = study_of(tmp_path, PAPER_1, '[[parameter]]\nkey = "controller.kp.1"\n'
                     'values = [300.0]\n')
    ref = sweep.scenario_reference(study.robot, study.scenario)
    with pytest.raises(InputError, match=r"tool_keys \['peak_current_a'\]: allowed "
                                         "max_path_deviation_mm, final_depth_error_mm"):
        batch.simulate_summaries([study.robot], ref, tool_keys=["peak_current_a"])


def test_killed_batched_study_resumes_without_recomputing(tmp_path):
    """SIGKILL a batched study (chunks of 8) after a few chunks; --resume computes exactly the
    missing runs, keeps the saved ones, and every row equals its one-by-one run."""
    n_runs, size = 400, 8
    study_path = tmp_path / "study.toml"
    study_path.write_text('[study]\nmetrics = ["max_path_deviation_mm", "peak_current_a.1"]\n'
                          '[scenario]\nkind = "paper"\ncase = "paper-3"\n[[parameter]]\n'
                          f'key = "controller.kp.1"\nrange = [300, 900]\nnum = {n_runs}\n')
    out = tmp_path / "out"
    proc = subprocess.Popen([SCARASIM, "sweep", str(study_path), "--out", str(out),
                             "--workers", "1", "--chunk-size", str(size), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "parts").is_dir() and len(sweep.read_results(out)) >= 2 * size:
            break
        time.sleep(0.003)
    assert proc.poll() is None, "finished before the kill: " + proc.stderr.read().decode()
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    proc.stderr.close()
    survived = {r["run_id"]: r for r in sweep.read_results(out)}
    assert 2 * size <= len(survived) < n_runs and len(survived) % size == 0  # whole chunks

    study = sweep.load_study(study_path)
    again = sweep.run_study(study, out, resume=True, progress=False)
    assert (again.reused, again.computed) == (len(survived), n_runs - len(survived))
    assert again.where.startswith("1 local worker (in-process: the batched runs")
    final = sweep.read_results(out)
    assert [r["index"] for r in final] == list(range(n_runs))
    for r in final:
        if r["run_id"] in survived:  # kept, not recomputed
            assert r == survived[r["run_id"]]
    # a saved row, the first computed after the kill and the last, against their own runs
    runs = sweep.plan_runs(study)
    first_new = min(r["index"] for r in final if r["run_id"] not in survived)
    for i in (0, first_new, n_runs - 1):
        one = sweep.run_one(study.setup, runs[i])
        assert [final[i][m] for m in study.metrics] == [one[m] for m in study.metrics]


def test_the_study_runs_in_process_only_when_most_of_its_runs_batch(tmp_path):
    """mostly_batched decides from a sample of the planned runs: a gain sweep batches; an arm
    length swept under pose targets (a reference per run) goes one by one, so the study keeps
    its worker processes (a plant robot's runs: batchable says no already)."""
    gains = study_of(tmp_path, PAPER_1, f'[[parameter]]\nkey = "controller.kp.1"\n'
                     f"values = {KP}\n")
    assert batched.mostly_batched(gains.setup, sweep.plan_runs(gains))
    lengths = [0.13 + 0.002 * k for k in range(10)]
    arm = study_of(tmp_path, 'kind = "motion"\nfrom_pose = [0.30, 0.10, 0.0, 0.0]\n'
                   'to_pose = [0.10, 0.30, 0.0, 0.0]\nt_move = 1.0\ndt_out = 5e-3',
                   f'[[parameter]]\nkey = "geometry.L2"\nvalues = {lengths}\n')
    assert batched.batchable(arm.setup)  # the base robot alone would say yes
    assert not batched.mostly_batched(arm.setup, sweep.plan_runs(arm))
    assert not batched.mostly_batched(gains.setup, sweep.plan_runs(gains)[:batched.MIN_BATCH - 1])
