"""A law of one's own on a real plant (sim/plant_user_law.py) against the robot file's sampled
PD it reproduces bit for bit: scara-600 at 8 kHz, a 0.25 s quintic (2,000 instants), CPU time,
min of equal interleaved repeats, and the cost per instant.  The user's loop over the instants
runs in Python around the compiled plant; the file's PD runs compiled throughout."""

from __future__ import annotations

import argparse
import sys
import time

import numba
import numpy as np

import scarasim
from scarasim.model.robot import robot_from_dict
from scarasim.motion.trajectory import quintic
from scarasim.sim import plant_kernel as pk

from _machine import machine_line


@numba.njit
def pd_law(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
    for j in range(4):
        v[j] = S[j] * (r[j] - q[j]) + S[4 + j] * (rd[j] - qd[j]) + S[8 + j]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    print(machine_line())
    data = scarasim.load_robot("scara600").to_dict()
    data["controller"] = {**data["controller"], "sample_rate": 8000.0}
    robot = robot_from_dict(data, source="<bench>")
    ref = quintic(robot, [0.0, 0.5, 0.0, 0.0], [0.6, -0.3, 0.05, 1.0], 0.15, t_final=0.25)
    P = pk.pack(robot)
    o = [pk.P_DRIVE + j * pk.P_STRIDE for j in range(4)]
    S = np.array([P[k + key] for key in (pk.D_KP, pk.D_KD, pk.D_VFF) for k in o])

    def python_law(t, q, qd, i, refs):
        r, rd, _ = refs
        return [S[j] * (r[j] - q[j]) + S[4 + j] * (rd[j] - qd[j]) + S[8 + j] for j in range(4)]

    runs = {"the file's sampled PD": lambda: scarasim.simulate(robot, ref),
            "a numba law": lambda: scarasim.simulate(robot, ref, controller=pd_law,
                                                     controller_params=S),
            "a Python law": lambda: scarasim.simulate(robot, ref, controller=python_law)}
    first = {name: run() for name, run in runs.items()}  # compiled and warm
    same = all(np.array_equal(r["q1"], first["the file's sampled PD"]["q1"])
               for r in first.values())
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(args.repeats):
        for name, run in runs.items():
            t0 = time.process_time()
            run()
            best[name] = min(best[name], time.process_time() - t0)
    instants = 0.25 * 8000
    base = best["the file's sampled PD"]
    print(f"scara-600, 8 kHz, 0.25 s; CPU time, min of {args.repeats} interleaved repeats; "
          f"q1 the same bits in all three: {same}")
    for name, t in best.items():
        print(f"  {name:<24}{t * 1e3:8.1f} ms  {t / base:5.2f}x  {t / instants * 1e6:6.1f} us an "
              "instant")
    return 0


if __name__ == "__main__":
    sys.exit(main())
