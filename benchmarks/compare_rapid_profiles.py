"""The drilling example's rapid moves: today's trapezoid against jerk-limited (ruckig) moves.

Each rapid move between holes (at the job's safe height, with its velocity and acceleration
scales) is simulated in closed loop with the job's robot and controller, then held; printed per
profile: the planned time of all rapids, their settling time (the tool within 0.02 mm of the
hole's x-y for good), their sum, and the peak current of each motor.

    python benchmarks/compare_rapid_profiles.py [examples/drill_job.toml]
"""

from __future__ import annotations

import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

from scarasim.jobs.drilling.job_file import load_job
from scarasim.jobs.drilling.job_file import hole_xy_configuration
from scarasim.motion.optimal import jerk_limited
from scarasim.motion.reference import concatenate, hold
from scarasim.motion.trajectory import point_to_point
from scarasim.sim.simulation import simulate

BAND_M = 2e-5
HOLD_S = 0.4


def rapids(job):
    xy = [job.home or (job.holes[0].x, job.holes[0].y)] + [(h.x, h.y) for h in job.holes]
    if job.return_home:
        xy.append(xy[0])
    d3 = job.d3_at(job.safe_z)
    qs = [np.r_[hole_xy_configuration(job, x, y, what="hole"), d3, job.theta4] for x, y in xy]
    return list(zip(qs[:-1], qs[1:])), xy[1:]


def run(job, profile: str):
    v, a = np.asarray(job.rapid_velocity), np.asarray(job.rapid_acceleration)
    moves, targets = rapids(job)
    planned = settle = 0.0
    peak = np.zeros(3)
    for (q0, q1), (x, y) in zip(moves, targets):
        if np.allclose(q0, q1):
            continue
        if profile == "trapezoidal":
            ref = point_to_point(job.robot, q0, q1, profile="trapezoidal", velocity=v,
                                 acceleration=a)
        else:
            ref = jerk_limited(job.robot, q0, q1, velocity=v, acceleration=a)
        T = float(ref.breaks[-1])
        res = simulate(job.robot, concatenate([ref, hold(job.robot, q1, HOLD_S)]),
                       dt_out=2e-4, raise_on_failure=True)
        err = np.hypot(res["x"] - x, res["y"] - y)
        after = res.t >= T
        out = np.flatnonzero(err[after] > BAND_M)
        s = 0.0 if out.size == 0 else float(res.t[after][min(out[-1] + 1, after.sum() - 1)] - T)
        planned += T
        settle += s
        peak = np.maximum(peak, [np.max(np.abs(res[f"i{j}"])) for j in (1, 2, 3)])
    return planned, settle, peak


def main() -> int:
    path = Path(sys.argv[1] if len(sys.argv) > 1 else
                Path(__file__).resolve().parents[1] / "examples" / "drill_job.toml")
    job = load_job(path)
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                if line.startswith("model name")), platform.processor())
    print(f"{cpu}, {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.2f}; job {job.name}: {len(job.holes)} holes")
    print(f"{'profile':<14}{'rapids [s]':>12}{'settling [s]':>14}{'sum [s]':>10}"
          f"{'peak current per motor [A]':>32}")
    rows = {}
    for profile in ("trapezoidal", "jerk-limited"):
        planned, settle, peak = run(job, profile)
        rows[profile] = planned + settle
        print(f"{profile:<14}{planned:>12.4f}{settle:>14.4f}{planned + settle:>10.4f}"
              f"{'  '.join(f'{p:.3f}' for p in peak):>32}")
    print(f"jerk-limited / trapezoidal (rapids + settling): "
          f"{rows['jerk-limited'] / rows['trapezoidal']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
