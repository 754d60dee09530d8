"""The cascade at 8 kHz on paper-3 (2.5 s simulated): ratio to real time (target >= 200x) and
against a peer in the same run: the same sampled loop (the same compiled control law and
plant right-hand side) with scipy's solve_ivp (RK45, the same tolerances) between the samples.
Both get the same number of repeats (min of each).  Also a user's compiled law (the loop that
keeps numba's reference counting, servo.sampled_loop_counted) and the cost per call of a user's
Python controller (the slow path) over the built-in law's loop.

Usage: python benchmarks/bench_servo.py [REPEATS]   (default 3)
"""

from __future__ import annotations

import os
import platform
import sys
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

import scarasim
from scarasim.model.robot import robot_from_dict
from scarasim.motion import scenarios
from scarasim.sim import kernel, servo, servo_run
from scarasim.sim.simulation import DEFAULT_ATOL, DEFAULT_RTOL, simulate


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _robot(controller):
    data = scarasim.load_robot("paper").to_dict()
    data["controller"] = controller
    return robot_from_dict(data, source="bench")


def scipy_peer(robot, ref, t_end):
    """The sampled cascade with the plant integrated by solve_ivp between the instants."""
    settings = robot.controller.servo
    P = kernel.pack(robot)
    Pp = servo.plant_parameters(P)
    S = servo_run.builtin_parameters(robot, P, settings, settings.sample_rate, True)
    mem = np.zeros(servo.NMEM)
    T = 1.0 / settings.sample_rate
    x = np.zeros(kernel.NX)
    x[:3] = ref.q_start[:3]
    r, rd, rdd, v = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)
    dx = np.empty(kernel.NX)
    atol = DEFAULT_ATOL

    def f(t, y):
        kernel.rhs(t, y, Pp, ref.breaks, ref.coefs, dx)
        return dx.copy()

    for k in range(int(round(t_end / T))):
        t = k * T
        servo.reference_at(t, ref.breaks, ref.coefs, r, rd, rdd)
        servo.builtin_law(t, True, x[:3].copy(), x[3:6].copy(), x[6:9].copy(), r, rd, rdd, S,
                          mem, v)
        for j in range(3):
            o = kernel.P_DRIVE + j * kernel.P_STRIDE
            Pp[o + kernel.D_VFF] = min(max(v[j], -Pp[o + kernel.D_VS]), Pp[o + kernel.D_VS])
        x = solve_ivp(f, (t, t + T), x, rtol=DEFAULT_RTOL, atol=atol).y[:, -1]
    return x


@numba.njit  # (not cached: no cache files under benchmarks/)
def user_pd(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
    """A user's compiled PD law (sim/servo.py LAW_DOC): S = kp (3), kd (3)."""
    for j in range(3):
        v[j] = S[j] * (r[j] - q[j]) + S[3 + j] * (rd[j] - qd[j])


def _best(fn, repeats, clock=time.perf_counter):
    best = np.inf
    out = None
    for _ in range(repeats):
        t0 = clock()
        out = fn()
        best = min(best, clock() - t0)
    return best, out


def main() -> int:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    robot = _robot({"type": "cascade"})
    ref = scenarios.paper_reference(robot, "paper-3")
    t_end = ref.t_final
    simulate(robot, ref)  # compile
    runs = []
    ours, res = _best(lambda: runs.append(simulate(robot, ref)) or runs[-1], repeats)
    # the compiled loop alone (simulate's integration time), the best of the same repeats
    loop = min(r.summary["wall_time_s"] for r in runs)
    # CPU time (this thread's): what a loaded machine's waiting for a core leaves out
    cpu, _ = _best(lambda: simulate(robot, ref), repeats, time.thread_time)
    peer, x_peer = _best(lambda: scipy_peer(robot, ref, t_end), repeats)
    paper = scarasim.load_robot("paper")
    continuous, cont = _best(lambda: simulate(paper, ref), repeats)
    n_samples = int(round(t_end * robot.controller.servo.sample_rate))
    print(f"CPU: {_cpu()}; load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores; "
          f"{repeats} repeats each (min)")
    met = "met" if t_end / ours >= 200.0 else "NOT met"
    print(f"TARGET cascade at 8 kHz on paper-3 ({t_end:g} s, {n_samples} samples, "
          f"{res.summary['n_steps']} plant steps): {ours * 1e3:.1f} ms = "
          f"{t_end / ours:.0f}x real time (target >= 200x: {met}; CPU time "
          f"{t_end / cpu:.0f}x); "
          f"{ours / n_samples * 1e6:.2f} us an interval, of which the compiled loop itself "
          f"{loop / n_samples * 1e6:.2f} us")
    print(f"  its CPU time {cpu * 1e3:.1f} ms = {t_end / cpu:.0f}x real time")
    print(f"peer, the same loop with solve_ivp between the samples: {peer:.2f} s; "
          f"ratio peer / scarasim {peer / ours:.0f}x; final q1 differs by "
          f"{abs(x_peer[0] - res['q1'][-1]):.1e} rad")
    print(f"for scale, the paper's continuous PD in the same run: {continuous * 1e3:.1f} ms, "
          f"{cont.summary['n_steps']} steps (cascade / continuous: {ours / continuous:.0f}x "
          f"the time, {res.summary['n_steps'] / cont.summary['n_steps']:.0f}x the steps)")
    pd = _robot({"kp": [600.0, 1200.0, 3000.0], "kd": [10.0, 30.0, 60.0], "sample_rate": 8000.0})
    kp, kd = np.array(pd.controller.kp), np.array(pd.controller.kd)

    def user(t, q, qd, i, ref_now):
        return kp * (ref_now[0] - q) + kd * (ref_now[1] - qd)

    gains = np.concatenate([kp, kd])
    simulate(pd, ref, controller=user_pd, controller_params=gains)  # compile
    compiled, _ = _best(lambda: simulate(pd, ref), repeats)
    own, _ = _best(lambda: simulate(pd, ref, controller=user_pd, controller_params=gains), repeats)
    python, _ = _best(lambda: simulate(pd, ref, controller=user), repeats)
    print(f"a user's compiled law (PD, numba) at 8 kHz: {own * 1e3:.1f} ms against "
          f"{compiled * 1e3:.1f} ms built in ({own / compiled:.1f}x: its loop keeps numba's "
          f"reference counting)")
    print(f"a user's Python controller (PD) at 8 kHz: {python:.2f} s against {compiled * 1e3:.1f}"
          f" ms built in: {(python - compiled) / n_samples * 1e6:.1f} us per call "
          f"({python / compiled:.0f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
