"""Stiff-aware integration: the kernel's RODAS4 (kernel.integrate) against the explicit DP5 it
replaced (kernel.integrate_dp5) and scipy's Radau on a plain numpy right-hand side of the same loop,
in one run, each given the same number of repeats (the best of them is printed).

Cases: paper-3 (2.5 s), a 250 s hold (paper-3 extended), and the drilling example's cycle
(examples/drill_job.toml, 23.6 s with the thrust at the plate; kernel.integrate hands a run with a
thrust to DP5, so only its time is printed there).  Also: the right-hand side's cost
per evaluation (evaluations counted, time divided), and simulate()'s whole call against its
integration alone.  Prints the CPU and the load (os.getloadavg) before and after.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from _machine import best_of as best, cpu_name  # noqa: E402  (benchmarks/ is the script's folder)

import scarasim
from scarasim.motion import scenarios
from scarasim.sim import kernel
from scarasim.sim.simulation import DEFAULT_ATOL, DEFAULT_RTOL, STATE_BOUND, simulate

sys.path.insert(0, str(Path(__file__).parent))
from bench_closed_loop import numpy_rhs  # noqa: E402  (the peer's right-hand side)

ROOT = Path(__file__).resolve().parents[1]


class Run:
    """One integration problem: robot, reference, output times, parameter vector, tolerances."""

    def __init__(self, robot, ref, t, P, atol=DEFAULT_ATOL, rtol=DEFAULT_RTOL):
        self.robot, self.ref, self.t, self.P = robot, ref, t, P
        self.atol, self.rtol = np.asarray(atol, float), rtol
        self.x0 = np.zeros(kernel.NX)
        self.x0[:3] = ref.q_start[:3]
        self.breaks = np.ascontiguousarray(ref.breaks, float)
        self.coefs = np.ascontiguousarray(ref.coefs, float)
        self.h_max = scarasim.sim.checks.default_h_max(t)  # simulate's

    def call(self, integrator):
        return integrator(self.x0, self.t, self.P, self.breaks, self.coefs, self.rtol,
                          self.atol, self.h_max, 10 ** 9, STATE_BOUND)


def radau(run: Run, rtol=1e-6):
    """scipy Radau on the numpy right-hand side of tests/benchmarks (rotor coupling on)."""
    from scipy.integrate import solve_ivp

    f = numpy_rhs(run.robot, run.ref)
    x0 = run.x0[:9]
    sol = solve_ivp(f, (run.t[0], run.t[-1]), x0, method="Radau", rtol=rtol, atol=rtol * 1e-2,
                    t_eval=run.t)
    return sol


def drill(run: Run, repeats):
    w, out = best(lambda: run.call(kernel.integrate), repeats)
    print(f"\ndrilling example (examples/drill_job.toml): {run.t[-1]:g} s simulated")
    print(f"  kernel.integrate (DP5 with a thrust) {w * 1e3:10.3f} ms  {out[4]:>7} steps "
          f"{out[5]:>7} redone")


def compare(name, run: Run, repeats, peer_repeats, with_radau=True):
    w_new, out_new = best(lambda: run.call(kernel.integrate), repeats)
    w_old, out_old = best(lambda: run.call(kernel.integrate_dp5), repeats)
    dev = np.max(np.abs(out_new[0][:, :3] - out_old[0][:, :3]), axis=0)
    print(f"\n{name}: {run.t[-1]:g} s simulated")
    print(f"  RODAS4 (kernel.integrate)   {w_new * 1e3:10.3f} ms  {out_new[4]:>7} steps "
          f"{out_new[5]:>7} redone")
    print(f"  DP5 (kernel.integrate_dp5)     {w_old * 1e3:10.3f} ms  {out_old[4]:>7} steps "
          f"{out_old[5]:>7} redone   DP5 / RODAS4 = {w_old / w_new:.1f}x")
    print(f"  largest |RODAS4 - DP5| q1, q2 [rad], d3 [m]: {dev[0]:.2e} {dev[1]:.2e} "
          f"{dev[2]:.2e}")
    if with_radau:
        n = peer_repeats
        w_r, sol = best(lambda: radau(run), n)
        print(f"  scipy Radau rtol 1e-6 (numpy rhs, {n} repeats) {w_r * 1e3:10.1f} ms "
              f"{sol.nfev:>7} evaluations   Radau / RODAS4 = {w_r / w_new:.0f}x")
    return w_new


def rhs_cost(run: Run, repeats):
    """ns per right-hand-side evaluation, kernel.rhs and the lean peer (the same equations
    written out as one function), interleaved in one compiled loop each over the states a run
    visits; they must agree bit for bit.  Returns (kernel ns, peer ns)."""
    Y = run.call(kernel.integrate)[0]
    T = np.ascontiguousarray(run.t)
    args = (T, Y, run.P, run.breaks, run.coefs)
    assert not _rhs_loops[2](*args), "kernel.rhs and its lean peer differ"
    for loop in _rhs_loops[:2]:
        loop(*args, 1)  # compile / warm
    times = [np.inf, np.inf]
    for _ in range(3 * repeats):  # this thread's CPU time: a shared machine's waits left out
        for k, loop in enumerate(_rhs_loops[:2]):
            t0 = time.thread_time()
            loop(*args, 20)
            times[k] = min(times[k], time.thread_time() - t0)
    return [w / (20 * len(T)) * 1e9 for w in times]


def _make_rhs_loops():
    import numba  # compiled here, not cached: no cache files beside the benchmark

    from scarasim.model.fastkin import sincos
    from scarasim.sim.loop import P_DRIVE as O, P_STRIDE as STRIDE

    @numba.njit(inline="always")
    def lean_rhs(t, x, P, breaks, coefs, dx):
        """The paper loop with the helpers written out (PD/PID, clamp, motor, M qdd = r)."""
        k, tau, hold = kernel.ref_piece(t, breaks)
        f_thrust = kernel.thrust_force(x, P)
        Q0 = Q1 = Q2 = 0.0
        for j in range(3):
            o = O + j * STRIDE
            p = dp = 0.0
            for n in range(5, 0, -1):
                p = p * tau + coefs[k, n, j]
                dp = dp * tau + n * coefs[k, n, j]
            p = p * tau + coefs[k, 0, j]
            dp = 0.0 if hold else dp
            v_ff = P[o + kernel.D_VFF] - P[kernel.P_FFT] * (j == 2) * P[o + kernel.D_RFF] * f_thrust
            e, z, ki = p - x[j], x[9 + j], P[o + kernel.D_KI]
            u = P[o + kernel.D_KP] * e + P[o + kernel.D_KD] * (dp - x[3 + j]) + ki * z + v_ff
            v = min(max(u, -P[o + kernel.D_VS]), P[o + kernel.D_VS])
            dx[9 + j] = e
            if v != u and ki > 0.0 and P[o + kernel.D_AW] == kernel.AW_CLAMPING and e * u > 0:
                dx[9 + j] = 0.0
            elif v != u and ki > 0.0 and P[o + kernel.D_AW] == kernel.AW_BACKCALC:
                dx[9 + j] = e + P[o + kernel.D_KB] * (v - u) / ki
            w, i = x[3 + j], x[6 + j]
            dx[6 + j] = (v - P[o + kernel.D_R] * i - P[o + kernel.D_KEK] * w) * P[o + kernel.D_INVL]
            q = P[o + kernel.D_KETAKT] * i - P[o + kernel.D_BK2] * w + P[o + kernel.D_FEXT]
            Q0, Q1, Q2 = (q, Q1, Q2) if j == 0 else ((Q0, q, Q2) if j == 1 else (Q0, Q1, q))
        s2, c2 = sincos(x[1])
        h, w1, w2 = P[kernel.P_H] * s2, x[3], x[4]
        r = (Q0 + 2.0 * h * w1 * w2 + h * w2 * w2, Q1 - h * w1 * w1,
             Q2 + f_thrust + P[kernel.P_G3])
        a = P[kernel.P_M11_0] + P[kernel.P_M11_C] * c2
        b = P[kernel.P_M12_0] + P[kernel.P_H] * c2
        c, d, f = P[kernel.P_M13], P[kernel.P_M22], P[kernel.P_M33]
        m = (d * f - c * c, c * c - b * f, b * c - c * d, a * f - c * c, b * c - a * c,
             a * d - b * b)
        inv = 1.0 / (a * m[0] + b * m[1] + c * m[2])
        dx[0], dx[1], dx[2] = w1, w2, x[5]
        dx[3] = (m[0] * r[0] + m[1] * r[1] + m[2] * r[2]) * inv
        dx[4] = (m[1] * r[0] + m[3] * r[1] + m[4] * r[2]) * inv
        dx[5] = (m[2] * r[0] + m[4] * r[1] + m[5] * r[2]) * inv

    def make(fn):
        @numba.njit
        def loop(T, Y, P, breaks, coefs, rounds):
            dx = np.empty(kernel.NX)
            acc = 0.0
            for _ in range(rounds):
                for n in range(T.shape[0]):
                    fn(T[n], Y[n], P, breaks, coefs, dx)
                    acc += dx[3]
            return acc
        return loop

    @numba.njit
    def differ(T, Y, P, breaks, coefs):
        """Whether kernel.rhs and the peer differ in any bit at any of the states."""
        a, b = np.empty(kernel.NX), np.empty(kernel.NX)
        for n in range(T.shape[0]):
            kernel.rhs(T[n], Y[n], P, breaks, coefs, a)
            lean_rhs(T[n], Y[n], P, breaks, coefs, b)
            for m in range(kernel.NX):
                if a[m] != b[m]:
                    return True
        return False

    return make(kernel.rhs), make(lean_rhs), differ


_rhs_loops = _make_rhs_loops()


def drill_run():
    from scarasim.jobs import drilling
    from scarasim.jobs.drilling.plan import plan_cycle
    from scarasim.jobs.drilling.run import CYCLE_ATOL_SCALE, CYCLE_RTOL

    job = drilling.load_job(ROOT / "examples" / "drill_job.toml")
    plan = plan_cycle(job, order=None)
    P = kernel.pack(job.robot, thrust=(job.d3_surface, job.thrust_force, job.thrust_per_feed))
    t = scarasim.sim.checks.time_grid(plan.reference.t_final, job.dt_out)
    return Run(job.robot, plan.reference, t, P, atol=DEFAULT_ATOL * CYCLE_ATOL_SCALE,
               rtol=CYCLE_RTOL)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-drill", action="store_true")
    args = ap.parse_args(argv)
    print(f"CPU {cpu_name()}, {os.cpu_count()} cores; load {os.getloadavg()}")
    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-3")
    P = kernel.pack(robot)
    p3 = Run(robot, ref, simulate(robot, ref).t, P)  # the first simulate compiles or loads
    n = args.repeats
    w_p3 = compare("paper-3", p3, n, n)
    hold = Run(robot, ref, np.linspace(0.0, 250.0, 2501), P)
    compare("250 s hold (paper-3 then at rest, output every 0.1 s)", hold, n, n)
    if not args.skip_drill:
        drill(drill_run(), max(1, n // 2))
    ns, lean = rhs_cost(p3, n)
    print(f"\nright-hand side: {ns:.0f} ns an evaluation (paper-3's output states, "
          f"{len(p3.t)} evaluations x 20, CPU time); the lean peer (the same equations as one "
          f"function, the same bits) {lean:.0f} ns: kernel / peer = {ns / lean:.2f}")
    w_sim, _ = best(lambda: simulate(robot, ref), n)
    print(f"simulate() on paper-3: {w_sim * 1e3:.3f} ms, its integration {w_p3 * 1e3:.3f} ms: "
          f"{w_sim / w_p3:.2f}x")
    print(f"load {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
