"""Sweeps (issue 15): a study of N paper-3 runs (random kp.1, kd.1) through `run_study`, on
local processes and on a 2-worker Dask LocalCluster, against `simulate_batch` of the same
variants (the peer); and `sweep --dry-run` as a fresh process against the bare interpreter.

Each figure is the min over equal repeats; the ratio is sweep / simulate_batch.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import scarasim
from scarasim.jobs import sweep
from scarasim.motion import scenarios

from _machine import machine_line

STUDY = Path(scarasim.__file__).parent / "examples" / "study.toml"


def random_study(n: int):
    return sweep.study_from_dict({
        "study": {"name": "bench", "robot": "paper", "method": "random", "samples": n,
                  "seed": 1, "metrics": ["max_path_deviation_mm", "peak_current_a.1"]},
        "scenario": {"kind": "paper", "case": "paper-3"},
        "parameter": [{"key": "controller.kp.1", "range": [300.0, 900.0]},
                      {"key": "controller.kd.1", "range": [5.0, 20.0]}]})


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def run_sweep(study, **where) -> None:
    with tempfile.TemporaryDirectory() as d:
        outcome = sweep.run_study(study, Path(d) / "s", progress=False, **where)
        assert outcome.computed == len(sweep.plan_runs(study)), outcome


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000, help="runs of the study")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args(argv)
    print(machine_line())
    study = random_study(args.n)
    runs = sweep.plan_runs(study)
    table = {k: np.array([dict(r.values)[k] for r in runs]) for k in study.keys}
    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-3")
    scarasim.simulate_batch(robot, ref, {k: v[:2] for k, v in table.items()})  # compiled
    peer = min(timed(lambda: scarasim.simulate_batch(robot, ref, table, keep="metrics"))
               for _ in range(args.repeats))
    print(f"{args.n} runs of paper-3, min of {args.repeats}: simulate_batch (the peer) "
          f"{peer:.2f} s")
    local = min(timed(lambda: run_sweep(study, workers=2)) for _ in range(args.repeats))
    print(f"  sweep on 2 local processes {local:8.2f} s  ({local / peer:.2f}x the peer)")
    if not args.no_dask:
        from dask.distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
            dask = min(timed(lambda: run_sweep(study, dask_address=cluster.scheduler_address))
                       for _ in range(args.repeats))
        print(f"  sweep on a 2-worker Dask LocalCluster {dask:8.2f} s  ({dask / peer:.2f}x)")
    exe = str(Path(sys.executable).parent / "scarasim")
    dry = min(timed(lambda: subprocess.run([exe, "sweep", str(STUDY), "--dry-run"], check=True,
                                           capture_output=True)) for _ in range(5))
    bare = min(timed(lambda: subprocess.run([sys.executable, "-c", "pass"], check=True))
               for _ in range(5))
    print(f"sweep --dry-run, min of 5: {dry:.3f} s (the bare interpreter {bare:.3f} s)")
    print("targets: a sweep within 1.3x simulate_batch of the same runs (local and Dask); "
          "--dry-run <= 0.5 s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
