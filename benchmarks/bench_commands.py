"""Commands that write figures, as fresh processes: `simulate paper-3 --out`, `demo`,
`animate` of paper-3 (issue 15's targets: 1.0 s, 4 s, 3 s on an idle machine).

Each command runs N times, alternating with its peer (the same work done the plain matplotlib
way in one process: pyplot figures, tight_layout, loc="best" legends, savefig at the default
PNG compression, a full redraw and a fresh palette per animation frame); the minimum of each
is printed with the ratio.  `simulate` and `demo` also run with SCARASIM_FIGURE_WORKERS=0
(figures drawn in the command's own process) to show what the worker processes add.

    python benchmarks/bench_commands.py [--repeats N] [--before SRC] [--workers N]
                                        [--only simulate|demo|animate ...]

With --before SRC (a source tree of an older scarasim, e.g. from `git archive 682908d src`), the
same commands run from it too (PYTHONPATH=SRC), alternating with the others: before and after
under the same load.  With --workers N, SCARASIM_FIGURE_WORKERS=N for scarasim and the older
one (by default the command decides: no workers on a machine whose load leaves no core free).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# the peer of simulate/demo: simulate through the API, write the CSV files and draw the same
# five figures per run with pyplot's defaults
_PEER_CASES = r'''
import sys, json
from pathlib import Path
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import scarasim
from scarasim.motion import scenarios
from scarasim.sim.simulation import kinematic_run, simulate
out, runs = Path(sys.argv[1]), json.loads(sys.argv[2])
robot = scarasim.load_robot("paper")
for case, mode in runs:
    ref = scenarios.paper_reference(robot, case, mode=mode)
    c = simulate(robot, ref, dt_out=1e-3)
    k = kinematic_run(robot, ref, t_end=c.t[-1], dt_out=1e-3)
    d = out / f"{case}-{mode}"
    d.mkdir(parents=True, exist_ok=True)
    (d / "timeseries.csv").write_text(c.to_csv_text())
    (d / "kinematic.csv").write_text(k.to_csv_text())
    def fig(rows, cols_):
        f, axes = plt.subplots(rows, 1, figsize=(7, 6), sharex=True)
        axes = np.atleast_1d(axes)
        for ax, names in zip(axes, cols_):
            for n in names:
                ax.plot(k.t, k[n], "k--")
                ax.plot(c.t, c[n], label=n)
            ax.legend(loc="best"); ax.grid(True)
        f.suptitle(case); f.tight_layout()
        return f
    for name, spec in (("joint_angles", (2, [("q1", "q2"), ("q3",)])),
                       ("tool_xy_time", (1, [("x", "y")])),
                       ("drives", (2, [("i1", "i2", "i3"), ("v1", "v2", "v3")])),
                       ("tracking_error", (3, [("q1", "q2"), ("q3",), ("q3",)]))):
        f = fig(*spec); f.savefig(d / f"{name}.png", dpi=110); plt.close(f)
    f, ax = plt.subplots(figsize=(6, 6.6))
    ax.plot(k["x"], k["y"], "k--", label="reference"); ax.plot(c["x"], c["y"], label="closed")
    ax.set_aspect("equal", adjustable="datalim"); ax.legend(loc="best"); f.tight_layout()
    f.savefig(d / "tool_path.png", dpi=110); plt.close(f)
'''

# the peer of animate: the same figure, drawn whole every frame, a palette per frame
_PEER_ANIMATE = r'''
import sys
import numpy as np
from PIL import Image
import scarasim
from scarasim.views import animation
cols, summary = animation.read_run(sys.argv[1])
anim = animation.RobotAnimation(scarasim.load_robot("paper"), cols, view="both")
text = anim.fig.text(0.56, 0.93, "", family="monospace", fontsize=8.5, va="top")
frames = []
for k in range(anim.n_frames):
    anim.draw(k)
    text.set_text(anim._text.text)
    anim.fig.canvas.draw()
    rgb = np.asarray(anim.fig.canvas.buffer_rgba())[..., :3]
    frames.append(Image.fromarray(rgb).quantize(colors=255, method=Image.MEDIANCUT))
frames[0].save(sys.argv[2], format="GIF", save_all=True, append_images=frames[1:],
               duration=50, loop=0, optimize=False, disposal=1)
'''


def _run(cmd, env=None) -> tuple[float, float]:
    """(wall time, CPU time of the process and its children: user + system), s."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _before_path(arg: str, tmp: Path) -> str:
    """A path under tmp renamed for the older scarasim (x.gif -> x_before.gif)."""
    if not arg.startswith(str(tmp)):
        return arg
    p = Path(arg)
    return str(p.with_name(f"{p.stem}_before{p.suffix}"))


def _cpu() -> str:
    try:
        return next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                    if line.startswith("model name"))
    except (OSError, StopIteration):
        return platform.processor() or "unknown CPU"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--before", metavar="SRC", help="an older scarasim's src folder")
    ap.add_argument("--workers", metavar="N", help="SCARASIM_FIGURE_WORKERS for scarasim")
    ap.add_argument("--only", nargs="+", choices=("simulate", "demo", "animate"),
                    help="run only these commands' rows")
    args = ap.parse_args(argv)
    py = sys.executable
    env0 = {**os.environ, "SCARASIM_FIGURE_WORKERS": "0"}
    mine = {**os.environ, "SCARASIM_FIGURE_WORKERS": args.workers} if args.workers else None
    print(f"machine: {_cpu()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"load before: {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        run3 = tmp / "run3"
        warm = [py, "-m", "scarasim", "simulate", "paper-3", "--out", str(run3)]
        subprocess.run(warm, check=True, capture_output=True)  # compiled kernels cached
        all_cases = [[c, m] for m in ("quintic", "step")
                     for c in ("paper-1", "paper-2", "paper-3")]
        import json

        rows = {  # name: (target s, [(label, cmd, env)])
            "simulate paper-3 --out": (1.0, [
                ("scarasim", warm, mine),
                ("scarasim, figures in-process", warm, env0),
                ("peer: plain pyplot", [py, "-c", _PEER_CASES, str(tmp / "p"),
                                        json.dumps([["paper-3", "quintic"]])], None)]),
            "demo --out": (4.0, [
                ("scarasim", [py, "-m", "scarasim", "demo", "--quiet", "--out",
                              str(tmp / "demo")], mine),
                ("scarasim, figures in-process", [py, "-m", "scarasim", "demo", "--quiet",
                                                  "--out", str(tmp / "demo")], env0),
                ("peer: plain pyplot", [py, "-c", _PEER_CASES, str(tmp / "pd"),
                                        json.dumps(all_cases)], None)]),
            "animate paper-3 (51 frames)": (3.0, [
                ("scarasim", [py, "-m", "scarasim", "animate", str(run3), "--quiet", "--out",
                              str(tmp / "a.gif")], None),
                ("peer: full redraw per frame", [py, "-c", _PEER_ANIMATE, str(run3),
                                                 str(tmp / "b.gif")], None)]),
        }
        print(f"{'command':<28}{'contender':<30}{'wall [s]':>9}{'/ scarasim':>11}"
              f"{'CPU [s]':>9}{'/ scarasim':>11}{'target':>8}{'load':>6}")
        if args.before:
            old = {**(mine or os.environ), "PYTHONPATH": str(Path(args.before).resolve())}
            for _, contenders in rows.values():  # its own folders: it knows fewer run files
                cmd = [_before_path(a, tmp) for a in contenders[0][1]]
                contenders.append(("scarasim before (--before)", cmd, old))
            subprocess.run([_before_path(a, tmp) for a in warm], check=True,
                           capture_output=True, env=old)
        verdicts = []
        for name, (target, contenders) in rows.items():
            if args.only and name.split()[0] not in args.only:
                continue
            times = {label: [] for label, _, _ in contenders}
            for _ in range(args.repeats):  # alternate: each sees the same load over time
                for label, cmd, env in contenders:
                    times[label].append(_run(cmd, env))
            wall0 = min(w for w, _ in times["scarasim"])
            cpu0 = min(c for _, c in times["scarasim"])
            for label, _, _ in contenders:
                wall = min(w for w, _ in times[label])
                cpu = min(c for _, c in times[label])
                print(f"{name:<28}{label:<30}{wall:>9.3f}{wall / wall0:>10.2f}x{cpu:>9.3f}"
                      f"{cpu / cpu0:>10.2f}x{target:>7.1f}s{os.getloadavg()[0]:>6.2f}")
            verdicts.append(f"target: {name} <= {target:.1f} s wall: scarasim {wall0:.3f} s, "
                            f"{'met' if wall0 <= target else 'NOT met'} "
                            f"({wall0 / target:.0%} of it; load {os.getloadavg()[0]:.2f})")
    print("\n".join(verdicts))
    print(f"each contender: min of {args.repeats} runs, alternating; CPU = user + system time "
          "of the command and its worker processes (on a busy machine the steadier figure: "
          "wall time waits for other jobs); load = os.getloadavg()[0] after the row")
    return 0


if __name__ == "__main__":
    sys.exit(main())
