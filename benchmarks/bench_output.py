"""Output (issue 15): the CSV formatting of a run (the compiled %.12g) against np.savetxt
and the chunked ``%`` formatting it replaced (same text), Parquet writing, and the peak
memory of a long run written out.

Rates are MB of CSV text per second, min over equal repeats, interleaved.  The long run
(``--long-s``, default 600 s of paper-3's hold) runs in a child process, its summary read and
written: integrated and written a chunk of rows at a time (``sim.streamed.simulate_to_csv``:
"csv streamed", the target), as CSV by ``Result.write_csv`` of the whole run (its rows
streamed), as ``simulate --out`` writes the closed-loop
and the kinematic run (each ``to_csv_text`` handed to one ``write_text``: "csv text", or their
``csv_pieces`` streamed by ``write_text``: "csv pieces"), and as Parquet: its peak RSS (VmHWM),
the same process's RSS before the run (interpreter, numpy, numba and the loaded kernels), and
the peak of Python's allocations during the run, its summary and the writing (tracemalloc).
Then ``scarasim simulate paper-3 --t-end 600 --no-figures --out DIR`` in a child (streamed:
the target too).  The floor: a process that has only numba load one trivial compiled function,
and the run's states (N x 12 float64) and times that a Result of the run holds.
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
from scarasim.sim import frames, run_columns
from scarasim.sim.simulation import COLUMNS, simulate

from _machine import machine_line

LONG_RUN = """
import hashlib, resource, sys, tempfile, time, tracemalloc
def peak_mb():  # this process image's own peak (ru_maxrss keeps a forking parent's peak)
    try:
        with open("/proc/self/status") as f:
            return next(int(l.split()[1]) for l in f if l.startswith("VmHWM")) / 1024
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
import scarasim
from scarasim.motion import scenarios
from scarasim.common.fileio import write_text
from scarasim.sim.simulation import simulate
robot = scarasim.load_robot("paper")
ref = scenarios.paper_reference(robot, "paper-3")
from scarasim.sim.simulation import kinematic_run
def write(res, d):
    fmt = sys.argv[2]
    if fmt == "csv streamed":  # integrated and written a chunk at a time: no Result held
        return dict(res.summary)
    if fmt == "parquet":
        res.to_parquet(d + "/run.parquet")
    elif fmt == "csv":
        res.write_csv(d + "/run.csv")  # streamed
    else:  # as simulate --out writes its two files: whole texts, or streamed pieces
        kin = kinematic_run(robot, ref, t_end=float(res.t[-1]))
        for name, r in (("/run.csv", res), ("/kin.csv", kin)):
            write_text(d + name, r.to_csv_text() if fmt == "csv text" else r.csv_pieces())
    return dict(res.summary)
with tempfile.TemporaryDirectory() as d:
    run = simulate
    if sys.argv[2] == "csv streamed":
        from scarasim.sim.streamed import simulate_to_csv
        run = lambda robot, ref, t_end: simulate_to_csv(robot, ref, d + "/run.csv", t_end=t_end)
    write(run(robot, ref, t_end=0.1), d)  # kernels loaded, every code path warm
    base = peak_mb()
    tracemalloc.start()
    began = time.perf_counter()
    res = run(robot, ref, t_end=float(sys.argv[1]))
    write(res, d)
    wall = time.perf_counter() - began
    traced = tracemalloc.get_traced_memory()[1] / 1e6
    sha = hashlib.sha256()
    if sys.argv[2] in ("csv", "csv streamed"):
        with open(d + "/run.csv", "rb") as f:
            for piece in iter(lambda: f.read(1 << 20), b""):
                sha.update(piece)
print(getattr(res, "n_samples", None) or len(res.t), peak_mb(), base, traced, wall,
      sha.hexdigest()[:16])
"""


CLI_RUN = """
import sys, tempfile, time
from scarasim import cli
with tempfile.TemporaryDirectory() as d:
    began = time.perf_counter()
    assert cli.main(["simulate", "paper-3", "--t-end", sys.argv[1], "--no-figures", "--out",
                     d + "/run", "--json"]) == 0
    wall = time.perf_counter() - began
with open("/proc/self/status") as f:
    peak = next(int(l.split()[1]) for l in f if l.startswith("VmHWM")) / 1024
print("rows", peak, 0.0, 0.0, wall, "-", file=sys.stderr)
"""


NUMBA_FLOOR = """
import numba
@numba.njit
def one(x):
    return x + 1.0
one(1.0)
with open("/proc/self/status") as f:
    print(next(int(l.split()[1]) for l in f if l.startswith("VmHWM")) / 1024)
"""


def savetxt(data) -> str:
    buf = io.StringIO()
    buf.write(",".join(COLUMNS) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.12g")
    return buf.getvalue()


def peak_rss_mb(code: str, *args, out: str = "stdout") -> tuple[str, float, float, float]:
    """The child's sample count, peak RSS, RSS before the run and traced peak (MB), wall
    time of the run and its writing (s), and the CSV's sha256 (16 digits, "" if none)."""
    done = subprocess.run([sys.executable, "-c", code, *args], check=True,
                          capture_output=True, text=True)
    rows, mb, base, traced, wall, *sha = getattr(done, out).split()[-6:]
    return rows, float(mb), float(base), float(traced), float(wall), "".join(sha)


def percent_chunks(names, columns) -> str:
    """The formatting before: the rows of a chunk through one Python ``%`` call."""
    parts = [",".join(names) + "\n"]
    for start in range(0, len(columns[names[0]]), frames.CSV_CHUNK_ROWS):
        parts.append(frames._percent_rows(run_columns.block_rows(
            columns, names, start, start + frames.CSV_CHUNK_ROWS)))
    return "".join(parts)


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
    fns = {"csv_text (compiled %.12g)": lambda: frames.csv_text(COLUMNS, res.columns),
           "chunked % (before)": lambda: percent_chunks(COLUMNS, res.columns),
           "np.savetxt (the peer)": lambda: savetxt(data)}
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(args.repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            text = fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    size = len(text) / 1e6
    assert all(fn() == text for fn in fns.values()), "the CSV text changed"
    print(f"CSV of a {args.t_end:g} s run ({len(res.t)} rows, {size:.1f} MB), min of "
          f"{args.repeats}; identical text")
    for name, t in best.items():
        print(f"  {name:<32}{size / t:8.1f} MB/s")
    for peer in list(fns)[1:]:
        print(f"  ratio to {peer}: {best[peer] / best['csv_text (compiled %.12g)']:.2f}x")
    try:
        with tempfile.TemporaryDirectory() as d:
            t = min(_timed(lambda: res.to_parquet(Path(d) / "r.parquet"))
                    for _ in range(args.repeats))
            print(f"  Parquet (pyarrow): {size / t:.1f} MB of CSV-equivalent per s, "
                  f"{(Path(d) / 'r.parquet').stat().st_size / 1e6:.1f} MB file, exact float64")
    except frames.MissingExtra as exc:
        print(f"  Parquet: {exc}")
    streamed_against_whole(robot, args.t_end * 3, args.repeats)
    if args.long_s > 0:
        long_run(args.long_s)
    return 0


def streamed_against_whole(robot, seconds: float, repeats: int) -> None:
    """Wall and CPU time of a run simulated, written to CSV and its summary read: streamed
    (simulate_to_csv) against the whole run's write_csv, interleaved, min of equal repeats;
    the same bytes."""
    from scarasim.sim.streamed import simulate_to_csv

    ref = scenarios.paper_reference(robot, "paper-3")
    def whole(path):
        res = simulate(robot, ref, t_end=seconds)
        res.write_csv(path)
        return dict(res.summary)  # the streamed run always has its summary

    ways = {"whole (simulate, write_csv)": whole,
            "streamed (simulate_to_csv)": lambda p: simulate_to_csv(robot, ref, p,
                                                                    t_end=seconds)}
    wall, cpu = dict.fromkeys(ways, float("inf")), dict.fromkeys(ways, float("inf"))
    with tempfile.TemporaryDirectory() as d:
        for _ in range(repeats):
            for name, fn in ways.items():
                w0, c0 = time.perf_counter(), time.thread_time()
                fn(Path(d) / f"{len(name)}.csv")
                wall[name] = min(wall[name], time.perf_counter() - w0)
                cpu[name] = min(cpu[name], time.thread_time() - c0)
        texts = [(Path(d) / f"{len(name)}.csv").read_bytes() for name in ways]
    same = "same bytes" if texts[0] == texts[1] else "DIFFERENT bytes"
    print(f"a {seconds:g} s run simulated and written as CSV, min of {repeats}, {same}:")
    for name in ways:
        print(f"  {name:<32}{wall[name]:8.3f} s wall {cpu[name]:8.3f} s CPU")
    a, b = ways
    print(f"  ratio streamed / whole: {wall[b] / wall[a]:.2f}x wall, {cpu[b] / cpu[a]:.2f}x CPU")


def long_run(seconds: float, target_mb: float = 200.0) -> None:
    """Peak RSS of a child running a long run and writing it, each way; the floor."""
    peaks, shas = {}, {}
    for fmt in ("csv streamed", "csv", "csv pieces", "csv text", "parquet"):
        rows, mb, base, traced, wall, shas[fmt] = peak_rss_mb(LONG_RUN, str(seconds), fmt)
        peaks[fmt] = mb
        print(f"long run {seconds:g} s ({rows} samples), summary read, written as {fmt}: peak "
              f"RSS {mb:.0f} MB (before the run {base:.0f} MB), Python's allocations "
              f"{traced:.0f} MB at most, {wall:.2f} s wall")
    same = "identical" if shas["csv streamed"] == shas["csv"] else "DIFFERENT"
    print(f"CSV of the streamed run and of the whole run's write_csv (sha256): {same}")
    _, mb, _, _, wall, _ = peak_rss_mb(CLI_RUN, str(seconds), out="stderr")
    peaks["simulate --out --no-figures"] = mb
    print(f"scarasim simulate paper-3 --t-end {seconds:g} --no-figures --out DIR: peak RSS "
          f"{mb:.0f} MB, {wall:.2f} s wall")
    floor = float(subprocess.run([sys.executable, "-c", NUMBA_FLOOR], check=True,
                                 capture_output=True, text=True).stdout)
    states = (int(rows) * 13 * 8) / 1e6
    print(f"floor: numba with one trivial compiled function {floor:.0f} MB; the run's states and "
          f"times {states:.0f} MB, which a Result holds (together {floor + states:.0f} MB); a "
          f"streamed run holds its times ({states / 13:.0f} MB) and one chunk")
    for fmt in ("csv streamed", "simulate --out --no-figures"):
        verdict = "met" if peaks[fmt] <= target_mb else "NOT met"
        print(f"target: a {seconds:g} s run within {target_mb:.0f} MB peak, written as {fmt}: "
              f"{peaks[fmt]:.0f} MB, {verdict}")


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    sys.exit(main())
