"""Batch kinematics on one core: closed-form IK and FK to 4x4 for 10^6 poses.

scarasim's compiled kernels against plain numpy (the same formulas, vectorized), the Robotics
Toolbox's numerical ik_LM (C++) and Pinocchio's FK called in a loop; throughput and peak memory
(tracemalloc, which sees numpy's buffers) relative to the input plus output arrays.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # one core, as the targets say

import numpy as np  # noqa: E402

import scarasim  # noqa: E402
from scarasim.model import fastkin, kinematics  # noqa: E402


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=10 ** 6)
    args = ap.parse_args(argv)
    robot = scarasim.load_robot("paper")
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
