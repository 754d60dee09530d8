"""Output (issue 15): the CSV formatting of a run against np.savetxt (the peer: what
to_csv_text used before), Parquet writing, and the peak memory of a long run written out.

Rates are MB of CSV text per second, min over equal repeats, interleaved.  The long run
(``--long-s``, default 600 s of paper-3's hold) runs in a child process: its peak RSS.
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import scarasim
from scarasim.motion import scenarios
from scarasim.sim import frames
from scarasim.sim.simulation import COLUMNS, simulate

from _machine import machine_line

LONG_RUN = """
import resource, sys, tempfile, time
import scarasim
from scarasim.motion import scenarios
from scarasim.sim.simulation import simulate
robot = scarasim.load_robot("paper")
ref = scenarios.paper_reference(robot, "paper-3")
res = simulate(robot, ref, t_end=float(sys.argv[1]))
with tempfile.TemporaryDirectory() as d:
    res.to_parquet(d + "/run.parquet") if sys.argv[2] == "parquet" else \\
        open(d + "/run.csv", "w").write(res.to_csv_text())
print(len(res.t), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def savetxt(data) -> str:
    buf = io.StringIO()
    buf.write(",".join(COLUMNS) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.12g")
    return buf.getvalue()


def peak_rss_mb(code: str, *args) -> tuple[float, str]:
    """The child's own peak RSS (it prints its sample count and ru_maxrss)."""
    rows, mb = subprocess.run([sys.executable, "-c", code, *args], check=True,
                              capture_output=True, text=True).stdout.split()
    return float(mb), rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--t-end", type=float, default=20.0, help="run formatted (s)")
    ap.add_argument("--long-s", type=float, default=600.0, help="long run (s); 0: skip")
    args = ap.parse_args(argv)
    print(machine_line())
    robot = scarasim.load_robot("paper")
    res = simulate(robot, scenarios.paper_reference(robot, "paper-3"), t_end=args.t_end)
    data = res.array(COLUMNS)
    fns = {"csv_text (chunked %)": lambda: frames.csv_text(COLUMNS, res.columns),
           "np.savetxt (the peer, before)": lambda: savetxt(data)}
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(args.repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            text = fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    size = len(text) / 1e6
    assert fns["csv_text (chunked %)"]() == text, "the CSV text changed"
    print(f"CSV of a {args.t_end:g} s run ({len(res.t)} rows, {size:.1f} MB), min of "
          f"{args.repeats}; identical text")
    for name, t in best.items():
        print(f"  {name:<32}{size / t:8.1f} MB/s")
    print(f"  ratio {best['np.savetxt (the peer, before)'] / best['csv_text (chunked %)']:.2f}x")
    try:
        with tempfile.TemporaryDirectory() as d:
            t = min(_timed(lambda: res.to_parquet(Path(d) / "r.parquet"))
                    for _ in range(args.repeats))
            print(f"  Parquet (pyarrow): {size / t:.1f} MB of CSV-equivalent per s, "
                  f"{(Path(d) / 'r.parquet').stat().st_size / 1e6:.1f} MB file, exact float64")
    except frames.MissingExtra as exc:
        print(f"  Parquet: {exc}")
    if args.long_s > 0:
        for fmt in ("csv", "parquet"):
            mb, rows = peak_rss_mb(LONG_RUN, str(args.long_s), fmt)
            print(f"long run {args.long_s:g} s ({rows} samples) written as {fmt}: peak RSS "
                  f"{mb:.0f} MB")
    print("targets: CSV >= 50 MB/s; a 600 s run within 200 MB peak")
    return 0


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    sys.exit(main())
