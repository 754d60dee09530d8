"""Drilling at scale: the drilling example's integration (the plate surface as a contact,
sim/thrust_kernel.py, against the explicit DP5 stepping through the thrust's switch, as
before: alternating, the same repeats, min of each), hole ordering (new compiled NN + 2-opt +
Or-opt against the old pure-Python NN + 2-opt) and a 2,000-hole Excellon job simulated end to
end (per-hole, threads over the cores).  Prints figures, ratios, the CPU and the load.

    PYTHONPATH=src python benchmarks/bench_drilling.py [--holes 2000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from _machine import cpu_name  # noqa: E402  (benchmarks/ is the script's folder)
from bench_stiff import drill_run  # noqa: E402  (the example's cycle, at the job's tolerances)

from scarasim.jobs import drilling
from scarasim.jobs.drilling import ordering
from scarasim.sim import kernel, thrust_kernel

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pcb_board_job.toml"


def best_of(fn, repeats: int) -> float:
    """The quickest of ``repeats`` single calls, s."""
    return min(timeit.repeat(fn, number=1, repeat=repeats))


def bench_integration(repeats: int) -> None:
    """The example's whole cycle (examples/drill_job.toml), both integrators alternating."""
    run = drill_run()
    contenders = {"contact (thrust_kernel, RODAS4)": thrust_kernel.integrate_thrust,
                  "DP5 through the switch (before)": kernel.integrate_dp5}
    outs = {name: run.call(fn) for name, fn in contenders.items()}  # compile or load
    times = {name: [] for name in contenders}
    for _ in range(repeats):
        for name, fn in contenders.items():
            t0 = time.perf_counter()
            run.call(fn)
            times[name].append(time.perf_counter() - t0)
    best = {name: (min(times[name]), outs[name]) for name in contenders}
    print(f"drilling example: {run.t[-1]:.1f} s simulated, rtol {run.rtol:g}, best of {repeats}")
    for name, (w, out) in best.items():
        print(f"  {name:32s} {w * 1e3:9.1f} ms {out[4]:>8} steps {out[5]:>8} redone "
              f"(status {out[1]})")
    (w_new, new), (w_old, old) = best.values()
    dev = np.max(np.abs(new[0][:, :3] - old[0][:, :3]), axis=0)
    print(f"  before / now = {w_old / w_new:.1f}x; largest |now - before| q1, q2 [rad], d3 [m]: "
          f"{dev[0]:.1e} {dev[1]:.1e} {dev[2]:.1e} (the bounces on the plate, now a contact)")


def bench_ordering(sizes, repeats: int, old_up_to: int) -> None:
    rng = np.random.default_rng(2009)
    ordering.order_route(ordering.rapid_time_matrix(rng.uniform(-1, 1, (20, 2)), [1, 1],
                                                    [2, 2], "trapezoidal"), 0)  # compile
    print(f"{'holes':>6} {'new [s]':>9} {'old [s]':>9} {'old/new':>8} {'given [s]':>10} "
          f"{'new route':>10} {'old route':>10}   (route: rapid time, s)")
    for n in sizes:
        q = rng.uniform([-1.2, 0.6], [0.2, 2.2], (n + 1, 2))
        cost = ordering.rapid_time_matrix(q, [2.0, 3.0], [4.0, 6.0], "trapezoidal")

        def new():
            c = ordering.rapid_time_matrix(q, [2.0, 3.0], [4.0, 6.0], "trapezoidal")
            return ordering.order_route(c, 0)

        t_new = best_of(new, repeats)
        route_new = ordering.path_cost(cost, [0] + new())
        given = ordering.path_cost(cost, range(n + 1))
        if n <= old_up_to:
            t_old = best_of(lambda: drilling.shortest_order(cost, start=0), repeats)
            old = drilling.route_cost(cost, drilling.shortest_order(cost, start=0), start=0)
            print(f"{n:>6} {t_new:>9.4f} {t_old:>9.3f} {t_old / t_new:>8.1f} {given:>10.1f} "
                  f"{route_new:>10.2f} {old:>10.2f}")
        else:
            print(f"{n:>6} {t_new:>9.4f} {'-':>9} {'-':>8} {given:>10.1f} {route_new:>10.2f} "
                  f"{'-':>10}   (old skipped: n^2 passes)")


def big_program(n: int) -> str:
    """An n-hole Excellon board (a 1.27 mm grid, two drills), METRIC,TZ with decimals."""
    side = int(np.ceil(np.sqrt(n)))
    lines = ["M48", "METRIC,TZ", "T01C0.3", "T02C0.8", "%", "G05"]
    for tool in (1, 2):
        lines.append(f"T{tool:02d}")
        for k in range((tool - 1) * n // 2, tool * n // 2):
            lines.append(f"X{1.27 * (k % side):.3f}Y{1.27 * (k // side):.3f}")
    return "\n".join(lines + ["M30"]) + "\n"


def bench_job(n: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "big.drl").write_text(big_program(n))
        text = EXAMPLE.read_text().replace('program = "pcb_board.drl"', 'program = "big.drl"')
        text = text.replace("tool = 3\ndepth", "tool = 1\ndepth").split("[[tools]]")[0]
        (tmp / "job.toml").write_text(text + "[[tools]]\ntool = 1\ndepth = 0.0018\n"
                                      "[[tools]]\ntool = 2\ndepth = 0.0018\n"
                                      "[controller]\ntype = \"pid\"\n")
        t0 = time.perf_counter()
        job = drilling.load_job(tmp / "job.toml")
        t1 = time.perf_counter()
        result = drilling.simulate_job(job)
        t2 = time.perf_counter()
    s = result.summary
    print(f"{n}-hole job: load + checks {t1 - t0:.2f} s, plan + simulate {t2 - t1:.2f} s "
          f"(integration and measuring {s['wall_time_s']:.2f} s on {s['workers']} threads), "
          f"total {t2 - t0:.2f} s for a {s['cycle_time_s']:.0f} s cycle; "
          f"{s['holes_ok']}/{s['n_holes']} holes ok, max x-y error "
          f"{s['max_position_error_mm']:.2e} mm, max depth error "
          f"{s['max_depth_error_mm']:.2e} mm, joins {s['max_join_error_mm']:.1e} mm x-y / "
          f"{s['max_join_depth_error_mm']:.1e} mm z, order gain {s['order_gain_s']:.1f} s of "
          f"rapid moves, {s['n_steps']} steps + {s['n_rejected']} rejected")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--holes", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-job", action="store_true")
    ap.add_argument("--integration-only", action="store_true")
    args = ap.parse_args()
    print(f"CPU: {cpu_name()}, {os.cpu_count()} cores, load {os.getloadavg()} at start")
    bench_integration(args.repeats)
    if args.integration_only:
        print(f"load {os.getloadavg()} at the end")
        return
    bench_ordering([100, 400, args.holes], args.repeats, old_up_to=400)
    if not args.skip_job:
        bench_job(args.holes)
    print(f"load {os.getloadavg()} at the end")


if __name__ == "__main__":
    main()
