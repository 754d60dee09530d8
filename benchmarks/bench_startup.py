"""Start-up and the first run (issue 15): fresh processes, each figure the min over equal repeats.

1. ``scarasim fk`` / ``ik`` / ``sweep --dry-run`` against the bare interpreter (``python -c pass``).
2. The first run after install: ``scarasim simulate paper-3`` with a fresh, empty
   ``NUMBA_CACHE_DIR`` (everything compiles) against the same command with the cache filled, and
   ``scarasim warmup`` (make's install step) cold; their difference is the compilation.
3. Loading the cached kernels in a later process: the first ``simulate()`` of a 10 ms run
   minus the second one in the same process (both in a fresh interpreter), wall and thread
   time; with ``--before SRC`` also from an older source tree, alternating.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import machine_line

EXE = str(Path(sys.executable).parent / "scarasim")
STUDY = str(Path(__file__).resolve().parents[1] / "src/scarasim/examples/study.toml")
LOAD_PROBE = """
import time
t0 = time.perf_counter()
import scarasim
from scarasim.motion import scenarios
from scarasim.sim.simulation import simulate
robot = scarasim.load_robot("paper")
ref = scenarios.paper_reference(robot, "paper-3")
c1 = time.thread_time(); t1 = time.perf_counter(); simulate(robot, ref, t_end=0.01)
c2 = time.thread_time(); t2 = time.perf_counter(); simulate(robot, ref, t_end=0.01)
c3 = time.thread_time(); t3 = time.perf_counter()
print(t1 - t0, (t2 - t1) - (t3 - t2), (c2 - c1) - (c3 - c2))
"""


def wall(cmd, env=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t0


def best(fn, repeats: int) -> float:
    return min(fn() for _ in range(repeats))


def fresh_cache_env() -> dict:
    return dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="bench-numba-"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="repeats of each warm figure")
    ap.add_argument("--cold-repeats", type=int, default=2, help="repeats of each cold figure (0: skip them)")
    ap.add_argument("--before", metavar="SRC",
                    help="an older scarasim's src folder: part 3 runs from it too")
    args = ap.parse_args(argv)
    print(machine_line())
    out = tempfile.mkdtemp(prefix="bench-out-")
    cmds = {"python -c pass (the peer)": [sys.executable, "-c", "pass"],
            "scarasim --help": [EXE, "--help"],
            "scarasim fk 0.3 0.5 0.01 0.2": [EXE, "fk", "0.3", "0.5", "0.01", "0.2"],
            "scarasim ik 0.25 0.15 -0.01 0 --json": [EXE, "ik", "0.25", "0.15", "-0.01", "0",
                                                    "--json"],
            "scarasim sweep study.toml --dry-run": [EXE, "sweep", STUDY, "--dry-run"]}
    print(f"1. fresh processes, min of {args.repeats}")
    base = None
    for name, cmd in cmds.items():
        t = best(lambda: wall(cmd), args.repeats)
        base = t if base is None else base
        print(f"  {name:<40}{t:8.3f} s  ({t / base:5.1f}x the bare interpreter)")
    sim = [EXE, "simulate", "paper-3", "--out", out, "--no-figures"]
    if args.cold_repeats > 0:  # (0: skipped)
        cold = best(lambda: wall(sim, fresh_cache_env()), args.cold_repeats)
        warm = best(lambda: wall(sim), args.cold_repeats)
        warmup = best(lambda: wall([EXE, "warmup"], fresh_cache_env()), args.cold_repeats)
        print(f"2. first run, min of {args.cold_repeats}: simulate paper-3 --no-figures with an "
              f"empty cache {cold:.2f} s, with the cache filled {warm:.2f} s: compilation "
              f"{cold - warm:.2f} s ({cold / warm:.1f}x); `scarasim warmup` from empty "
              f"{warmup:.2f} s")
    trees = {"": None}
    if args.before:
        trees["before (--before) "] = {**os.environ,
                                       "PYTHONPATH": str(Path(args.before).resolve())}
    loads = {name: [] for name in trees}
    for _ in range(args.repeats):  # alternating: both see the same load
        for name, env in trees.items():
            loads[name].append(subprocess.run([sys.executable, "-c", LOAD_PROBE], check=True,
                                              capture_output=True, text=True,
                                              env=env).stdout.split())
    for name, rows in loads.items():
        imp, load, load_cpu = (min(float(row[k]) for row in rows) for k in range(3))
        print(f"3. {name}a later process, min of {args.repeats}: import {imp:.3f} s; loading "
              f"the cached kernels (first 10 ms simulate() minus the second) {load:.3f} s wall, "
              f"{load_cpu:.3f} s CPU (thread time)")
    print("targets: compilation before the first result <= 3 s (after `make`'s warm-up: none); "
          "loading cached kernels <= 0.2 s; sweep --dry-run <= 0.5 s")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
