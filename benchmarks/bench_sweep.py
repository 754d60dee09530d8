"""Sweeps (issue 15): a study of N paper-3 runs (random kp.1, kd.1) through `run_study`,
in-process (the default), on 2 local processes and on a 2-worker Dask LocalCluster (loopback,
1 thread each), against `simulate_batch` of the same variants (the peer); and `sweep
--dry-run` as a fresh process against the bare interpreter.

Each figure is the min over equal repeats, taken in rounds; the ratio is sweep / simulate_batch.
The sweep also computes the study's path deviation, which the peer's metrics lack.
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


#: The peer's metrics (simulate_batch computes them too) and, second, with the path deviation,
#: which simulate_batch's metrics lack: its pass over each run's tool path is extra work.
METRICS = {"the peer's metrics": ["max_tool_error_mm", "peak_current_a.1", "supply_energy_j"],
           "+ path deviation": ["max_path_deviation_mm", "peak_current_a.1"]}


def random_study(n: int, metrics=METRICS["+ path deviation"]):
    return sweep.study_from_dict({
        "study": {"name": "bench", "robot": "paper", "method": "random", "samples": n,
                  "seed": 1, "metrics": metrics},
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
        assert outcome.failed == 0, outcome


def contenders(n: int, dask_address):
    """name -> a call computing the study's runs; simulate_batch (the peer) first."""
    study = random_study(n)
    runs = sweep.plan_runs(study)
    table = {k: np.array([dict(r.values)[k] for r in runs]) for k in study.keys}
    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-3")
    calls = {"simulate_batch (the peer)":
             lambda: scarasim.simulate_batch(robot, ref, table, keep="metrics")}
    for label, metrics in METRICS.items():
        same_runs = random_study(n, metrics)
        calls[f"sweep, in-process (default), {label}"] = \
            lambda s=same_runs: run_sweep(s)
        if dask_address:
            calls[f"sweep, 2-worker Dask LocalCluster, {label}"] = \
                lambda s=same_runs: run_sweep(s, dask_address=dask_address)
    calls["sweep, 2 local processes (--workers 2), + path deviation"] = \
        lambda: run_sweep(study, workers=2)
    return calls


def compare(n: int, repeats: int, dask_address: str | None) -> None:
    """Each contender once per round (so that a change of load hits them alike), after a
    warm-up round of a small study (the kernels loaded here and on the Dask workers)."""
    for fn in contenders(16, dask_address).values():
        fn()
    calls = contenders(n, dask_address)
    best = dict.fromkeys(calls, float("inf"))
    cpu = dict.fromkeys(calls, float("inf"))  # this process's CPU seconds (all its threads)
    for _ in range(repeats):
        for name, fn in calls.items():
            c0 = time.process_time()
            best[name] = min(best[name], timed(fn))
            cpu[name] = min(cpu[name], time.process_time() - c0)
    peer, peer_cpu = best.pop("simulate_batch (the peer)"), cpu.pop("simulate_batch (the peer)")
    print(f"{n} random runs of paper-3, min of {repeats} rounds: simulate_batch "
          f"keep='metrics' (the peer) {peer:.2f} s (CPU {peer_cpu:.2f} s)")
    for name, seconds in best.items():
        here = (f"; CPU {cpu[name]:.2f} s, {cpu[name] / peer_cpu:.2f}x"
                if "in-process" in name else "")
        print(f"  {name:62s} {seconds:6.2f} s  ({seconds / peer:.2f}x the peer{here})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000, help="runs of the study")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args(argv)
    print(machine_line())
    if args.no_dask:
        compare(args.n, args.repeats, None)
    else:
        from dask.distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None, host="127.0.0.1") as cluster:
            compare(args.n, args.repeats, cluster.scheduler_address)
    print(machine_line().replace("machine:", "after:  "))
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
