"""1,000 variants of a paper case (gains, gear ratios, masses) in one simulate_batch call,
against running them one by one; checks that the two agree.  ``--memory N``: the peak RSS of
N variants with keep="metrics" against keep="all" of N / 10 (each in a fresh child process).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np

import scarasim
from scarasim.motion import scenarios
from scarasim.sim.simulation import simulate


MEMORY_RUN = """
import resource, sys, time
import numpy as np
import scarasim
from scarasim.motion import scenarios
robot = scarasim.load_robot("paper")
ref = scenarios.paper_reference(robot, "paper-3")
n, keep = int(sys.argv[1]), sys.argv[2]
kp = np.random.default_rng(0).uniform(300, 900, n)
t0 = time.perf_counter()
b = scarasim.simulate_batch(robot, ref, {"controller.kp.1": kp}, keep=keep)
print(time.perf_counter() - t0, int(b.success.sum()),
      resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def memory(n: int) -> int:
    from _machine import machine_line

    print(machine_line())
    for count, keep in ((max(n // 10, 1), "all"), (max(n // 10, 1), "metrics"), (n, "metrics")):
        out = subprocess.run([sys.executable, "-c", MEMORY_RUN, str(count), keep], check=True,
                             capture_output=True, text=True).stdout.split()
        wall, ok, rss = float(out[0]), int(out[1]), float(out[2])
        print(f"{count:>7} variants of paper-3, keep={keep!r:<10} {wall:8.1f} s, {ok} ok, "
              f"peak RSS {rss:8.0f} MB ({rss / count * 1e3:.1f} kB per variant)")
    print("target: 100,000 variants within 4 GB peak RSS with keep='metrics'")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--memory", type=int, metavar="N", help="only the memory figures")
    args = ap.parse_args(argv)
    if args.memory:
        return memory(args.memory)
    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-3")
    rng = np.random.default_rng(0)
    n = 1000
    table = {"controller.kp.1": rng.uniform(300, 900, n),
             "controller.kd.2": rng.uniform(10, 50, n),
             "drives.1.gear_ratio": rng.uniform(60, 120, n),
             "drives.2.gear_ratio": rng.uniform(150, 260, n),
             "links.quill.mass": rng.uniform(0.2, 0.8, n),
             "links.fore_arm.mass": rng.uniform(0.8, 1.6, n)}
    scarasim.simulate_batch(robot, ref, {k: v[:2] for k, v in table.items()})  # warm-up
    best = None
    for _ in range(3):
        t0 = time.perf_counter()
        b = scarasim.simulate_batch(robot, ref, table)
        wall = time.perf_counter() - t0
        best = wall if best is None else min(best, wall)
    sample = range(0, n, 50)
    t0 = time.perf_counter()
    worst = 0.0
    for k in sample:
        one = simulate(robot.with_values(b.overrides[k]), ref)
        worst = max(worst, float(np.max(np.abs(one.array(["q1", "q2", "q3", "i1", "i2", "i3"])
                                               - b.states[k][:, [0, 1, 2, 6, 7, 8]]))))
    one_by_one = (time.perf_counter() - t0) / len(sample) * n
    print(f"{n} variants of paper-3: simulate_batch {best:.3f} s (integration "
          f"{b.integration_time_s:.3f} s), all succeeded: {bool(b.success.all())}")
    print(f"one by one with simulate(): {one_by_one:.2f} s (extrapolated from {len(sample)}); "
          f"ratio {one_by_one / best:.1f}x")
    print(f"largest difference batch vs one-by-one over {len(sample)} variants: {worst:.1e} "
          "(goal <= 1e-12); target <= 1.5 s for the batch")
    return 0


if __name__ == "__main__":
    sys.exit(main())
