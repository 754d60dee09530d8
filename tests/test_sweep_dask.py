"""Design studies on a real Dask cluster (issue 9): a LocalCluster on loopback, started and
stopped here, gives the same results table as the local run."""

from __future__ import annotations

import math

import pytest

from scarasim import cli
from scarasim.jobs import sweep
from scarasim.jobs.sweep import execute

distributed = pytest.importorskip("distributed")

STUDY = """
[study]
name = "dask"
metrics = ["max_path_deviation_mm", "peak_current_a", "supply_energy_j", "settling_time_s"]
[scenario]
kind = "paper"
case = "paper-2"
dt_out = 5e-3
[[parameter]]
key = "drives.2.gear_ratio"
values = [110, 220]
[[parameter]]
key = "controller.kd.1"
values = [5, 20]
[[parameter]]
key = "drives.1.R"
values = [3.5, 0.0]
"""

TIMING = ("wall_time_s", "computed_at", "worker")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as c:
        yield c


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float)
                      and math.isnan(a) and math.isnan(b))


def test_dask_gives_the_local_table(tmp_path, cluster, capsys):
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    local = sweep.run_study(sweep.load_study(path), tmp_path / "local", workers=1,
                            progress=False)
    code = cli.main(["sweep", str(path), "--out", str(tmp_path / "dask"), "--dask",
                     cluster.scheduler_address, "--quiet"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert f"computed 8 runs on Dask scheduler {cluster.scheduler_address}" in out
    a = sweep.read_results(tmp_path / "local")
    b = sweep.read_results(tmp_path / "dask")
    assert len(a) == len(b) == 8 and local.computed == 8
    assert list(a[0]) == list(b[0])  # same columns, same order
    for ra, rb in zip(a, b):
        for k in ra:
            if k not in TIMING:
                assert _same(ra[k], rb[k]), (k, ra[k], rb[k])
    # R = 0 is refused by the robot's validation, on the workers as locally
    failed = [r for r in b if r["status"] == "failed"]
    assert len(failed) == 4 and all(r["drives.1.R"] == 0.0 for r in failed)
    assert all("[drives.1] R = 0.0: must be > 0 ohm" in r["error"] for r in failed)
    # computed on the cluster's worker processes, not here
    workers = {r["worker"] for r in b}
    local_worker = {r["worker"] for r in a}
    assert workers.isdisjoint(local_worker) and 1 <= len(workers) <= 2
    # resuming through Dask computes nothing
    code = cli.main(["sweep", str(path), "--out", str(tmp_path / "dask"), "--dask",
                     cluster.scheduler_address, "--quiet", "--resume"])
    out, err = capsys.readouterr()
    assert code == 0 and "computed 0 runs" in out and "8 from before" in out


def test_unreachable_scheduler_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(execute, "DASK_CONNECT_TIMEOUT_S", 1.0)
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    code = cli.main(["sweep", str(path), "--out", str(tmp_path / "o"), "--dask",
                     "tcp://127.0.0.1:9", "--quiet"])
    out, err = capsys.readouterr()
    assert code == 2
    assert err.startswith("scarasim sweep: error: cannot reach the Dask scheduler at "
                          "tcp://127.0.0.1:9") and err.count("\n") == 1
    assert not (tmp_path / "o" / "results.parquet").exists()


BATCHED = {"study": {"name": "dask-batched",
                     "metrics": ["max_path_deviation_mm", "peak_current_a", "n_steps"]},
           "scenario": {"kind": "paper", "case": "paper-2", "dt_out": 5e-3},
           "parameter": [{"key": "controller.kp.1", "range": [300.0, 1200.0], "num": 16},
                         {"key": "drives.1.R", "values": [3.5, 0.0]}]}


def test_dask_runs_one_batched_task_per_chunk(tmp_path, cluster):
    """32 runs in two chunks of 16 on the cluster: each chunk's 8 accepted runs in one batch
    (they share its start time and worker), the refused R = 0 runs recorded as failed, and
    every row equal to the one-by-one run's (run_one, through simulate)."""
    study = sweep.study_from_dict(BATCHED)
    outcome = sweep.run_study(study, tmp_path / "dask", dask_address=cluster.scheduler_address,
                              chunk_size=16, progress=False)
    assert (outcome.computed, outcome.failed) == (32, 16)
    rows = sweep.read_results(tmp_path / "dask")
    chunks = [rows[:16], rows[16:]]
    for chunk in chunks:
        ok = [r for r in chunk if r["status"] == "ok"]
        assert len(ok) == 8 and len({(r["computed_at"], r["worker"]) for r in ok}) == 1
    assert len({r["worker"] for r in rows}) <= 2
    assert all("[drives.1] R = 0.0: must be > 0 ohm" in r["error"] for r in rows
               if r["drives.1.R"] == 0.0)
    for run, row in zip(sweep.plan_runs(study), rows):
        one = sweep.run_one(study.setup, run)
        for k in one:
            if k not in TIMING:
                assert _same(row[k], one[k]), (run.index, k, row[k], one[k])
