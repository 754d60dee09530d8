"""Batch kinematics on one core: closed-form IK and FK to 4x4 for 10^6 poses; single calls.

Single calls (``--single``): ``robot.fk(q)`` and ``robot.ik(p)`` of one pose against a plain
Python version (math module, lists out) and the numpy path they took before (issue 15), all
interleaved, min over equal repeat counts.

scarasim's compiled kernels against plain numpy (the same formulas, vectorized), the Robotics
Toolbox's numerical ik_LM (C++) and Pinocchio's FK called in a loop; throughput and peak memory
(tracemalloc, which sees numpy's buffers) relative to the input plus output arrays.
"""

from __future__ import annotations

import argparse
import math
import os
import timeit
import sys
import time
import tracemalloc

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # one core, as the targets say

import numpy as np  # noqa: E402

import scarasim  # noqa: E402
from scarasim.model import fastkin, kinematics  # noqa: E402

from _machine import machine_line  # noqa: E402  (benchmarks/ is the script's folder)


def rate(fn, n, repeats=5):
    fn()
    best = min(_timed(fn) for _ in range(repeats))
    return n / best, best


def _timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def peak_memory(fn) -> int:
    tracemalloc.start()
    tracemalloc.reset_peak()
    out = fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    del out
    return peak


def rtb_ik_rate(robot, poses, n=300):
    """Robotics Toolbox ik_LM (numerical, C++) on a D-H model of the same arm."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    g = robot.geometry
    # eq. 5 with the flip in the D-H (alpha2 = pi, as the Toolbox's Cobra600): theta4 turns
    # the other way and d3 enters positive; the pose is the same
    arm = rtb.DHRobot([rtb.RevoluteDH(d=g.d1, a=g.L1), rtb.RevoluteDH(a=g.L2, alpha=np.pi),
                       rtb.PrismaticDH(qlim=[0, 0.075]), rtb.RevoluteDH(d=g.d4)])
    Ts = [SE3(kinematics.fk(robot, q)) for q in poses[:n]]
    errs = []
    t0 = time.perf_counter()
    sols = [arm.ik_LM(T, q0=[0.1, 0.5, 0.01, 0.0]) for T in Ts]
    wall = time.perf_counter() - t0
    for T, s in zip(Ts, sols):
        errs.append(np.max(np.abs(arm.fkine(s[0]).A - T.A)))
    return n / wall, float(np.median(errs))


def pinocchio_fk_rate(robot, q, n=20000):
    import pinocchio as pin

    from scarasim.engines import export

    model = pin.buildModelFromXML(export.urdf(robot))
    data = model.createData()
    tool = model.getFrameId("tool")
    qq = q[:n]
    t0 = time.perf_counter()
    for x in qq:
        pin.framesForwardKinematics(model, data, x)
        data.oMf[tool].homogeneous
    return n / (time.perf_counter() - t0)


def plain_fk(g, q):
    """The peer: eq. 5 in plain Python, a nested list out."""
    t1, t2, d3, t4 = q
    c, s = math.cos(t1 + t2 + t4), math.sin(t1 + t2 + t4)
    return [[c, s, 0.0, g.L1 * math.cos(t1) + g.L2 * math.cos(t1 + t2)],
            [s, -c, 0.0, g.L1 * math.sin(t1) + g.L2 * math.sin(t1 + t2)],
            [0.0, 0.0, -1.0, g.d1 - d3 - g.d4], [0.0, 0.0, 0.0, 1.0]]


def plain_ik(g, p):
    """The peer: eq. 12-27 in plain Python for both branches (no limits, no wrapping)."""
    x, y, z, phi = p
    c2 = (x * x + y * y - g.L1 ** 2 - g.L2 ** 2) / (2.0 * g.L1 * g.L2)
    out = []
    for sign in (1.0, -1.0):
        s2 = sign * math.sqrt(1.0 - c2 * c2)
        a = g.L1 + g.L2 * c2
        t1 = math.atan2(a * y - g.L2 * s2 * x, a * x + g.L2 * s2 * y)
        t2 = math.atan2(s2, c2)
        out.append((t1, t2, g.d1 - z - g.d4, phi - t1 - t2))
    return out


def _per_call_us(fns: dict, number=20000, repeats=9) -> dict:
    """Min per-call time of each function in µs; repeats interleaved so load hits all alike."""
    best = dict.fromkeys(fns, math.inf)
    for _ in range(repeats):
        for name, fn in fns.items():
            best[name] = min(best[name], timeit.timeit(fn, number=number) / number * 1e6)
    return best


def single_calls(robot) -> None:
    g = robot.geometry
    q, p = [0.3, 0.5, 0.01, 0.2], [0.25, 0.15, -0.01, 0.0]
    one = np.array([p])
    fns = {"robot.fk(q)": lambda: robot.fk(q),
           "plain Python fk": lambda: plain_fk(g, q),
           "numpy path fk (before)": lambda: kinematics._fk_numpy(robot, kinematics._as_q(q)),
           "robot.ik(p)": lambda: robot.ik(p),
           "plain Python ik": lambda: plain_ik(g, p),
           "numpy path ik (before)": lambda: kinematics._ik_single_numpy(robot, p, ("pos", "neg")),
           "batch of one ik(p[None])": lambda: robot.ik(one)}
    t = _per_call_us(fns)
    print(machine_line())
    print("single calls: min of 9 interleaved repeats of 20000 calls each")
    for what in ("fk", "ik"):
        ours = t[f"robot.{what}({'q' if what == 'fk' else 'p'})"]
        print(f"  robot.{what}: {ours:6.2f} µs   plain Python {t[f'plain Python {what}']:6.2f} µs "
              f"(ratio {ours / t[f'plain Python {what}']:.2f})   numpy path "
              f"{t[f'numpy path {what} (before)']:6.2f} µs (speed-up "
              f"{t[f'numpy path {what} (before)'] / ours:.1f}x)")
    print(f"  ik of a batch of one (numpy): {t['batch of one ik(p[None])']:.2f} µs")
    print("targets: robot.fk <= 3 µs, robot.ik <= 10 µs")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=10 ** 6)
    ap.add_argument("--single", action="store_true", help="only the single-call figures")
    args = ap.parse_args(argv)
    robot = scarasim.load_robot("paper")
    single_calls(robot)
    if args.single:
        return 0
    rng = np.random.default_rng(0)
    n = args.n
    lo, hi = np.array(robot.limits.lower), np.array(robot.limits.upper)
    q = lo + (hi - lo) * rng.random((n, 4))
    poses = kinematics.tool_pose(robot, q)
    in_q, in_p = q.nbytes, poses.nbytes
    rows = []
    r_fk, _ = rate(lambda: fastkin.fk(robot, q), n)
    r_fk_np, _ = rate(lambda: kinematics._fk_numpy(robot, q), n)
    m_fk = peak_memory(lambda: fastkin.fk(robot, q))
    io_fk = in_q + n * 128
    r_ik, _ = rate(lambda: fastkin.ik(robot, poses, elbow="pos"), n)
    r_ik_np, _ = rate(lambda: kinematics._ik_batch_numpy(robot, poses, "pos"), n)
    m_ik = peak_memory(lambda: fastkin.ik(robot, poses, elbow="pos"))
    io_ik = in_p + n * (32 + 2)
    rows.append(("FK to 4x4", r_fk, r_fk_np, "numpy (same formulas)", m_fk / io_fk))
    rows.append(("IK closed form, one branch", r_ik, r_ik_np, "numpy (same formulas)",
                 m_ik / io_ik))
    try:
        r_rtb, err = rtb_ik_rate(robot, q)
        rows.append(("IK (peer: Robotics Toolbox ik_LM)", r_ik, r_rtb,
                     f"rtb ik_LM, pose err {err:.0e}", np.nan))
    except ImportError:
        pass
    try:
        rows.append(("FK (peer: Pinocchio, loop)", r_fk, pinocchio_fk_rate(robot, q),
                     "pin.framesForwardKinematics", np.nan))
    except ImportError:
        pass
    print(f"{n:.0e} poses, one core (NUMBA_NUM_THREADS={os.environ['NUMBA_NUM_THREADS']})")
    print(f"{'operation':<36}{'scarasim [1/s]':>15}{'peer [1/s]':>13}{'ratio':>8}  "
          f"{'peer':<30}{'peak mem / (in+out)':>20}")
    for name, ours, peer, what, mem in rows:
        print(f"{name:<36}{ours:>15.3g}{peer:>13.3g}{ours / peer:>7.1f}x  {what:<30}"
              f"{mem:>20.2f}")
    print("targets: IK >= 3e7 /s, FK >= 2e7 /s, peak memory <= 3x input + output")
    return 0


if __name__ == "__main__":
    sys.exit(main())
