"""A 4-axis flexible plant (the scara-600 preset: harmonic drives, spline, payload, friction,
current limits) over 2.5 s simulated: scarasim's plant kernel against scipy on the same
right-hand side, in one run.

Printed: wall time and CPU time of the calling thread (each the min of equal repeat counts),
ratio to real time, steps (accepted + rejected), error against DOP853 at rtol = atol = 1e-12
(target 1e-6 rad on the joints, 1e-8 m on d3), ratio to scarasim, the CPU and the load; then
the issue's target line (simulate() >= 300x real time, and with its summary read) and the spread of the error when the
start is moved by 1e-15 rad steps (docs/model.md §12.7: the rattle in the backlash after the
move makes the error a draw from a spread, not one number).  The scipy peers call the plant
kernel's compiled rhs() from Python (the same equations; its evaluation is compiled, so the
peers' cost is their stepping), Radau with its finite-difference Jacobian.  Two compiled kernels
alone (no columns, no summary), at the plant's default tolerances: its DP5 loop, and RODAS4 with
a finite-difference Jacobian (_plant_rodas.py), the stiff alternative docs/model.md §12.7 weighs.
"""

from __future__ import annotations

import os
import time

import numpy as np

import _plant_rodas  # noqa: E402  (benchmarks/ is the script's folder)
from _machine import cpu_name  # noqa: E402
from scipy.integrate import solve_ivp

import scarasim
from scarasim.motion.trajectory import quintic
from scarasim.sim import plant_kernel as pk
from scarasim.sim.plant_run import PLANT_RTOL, default_atol, initial_state
from scarasim.sim.simulation import simulate

REPEATS = 20  # each contender, interleaved: a noisy minute then hits them all alike
T_END = 2.5
TARGET = 300.0  # x real time (issue #13)
SPREAD_RUNS, SPREAD_STEP = 16, 1e-15  # rad added to q1's start per run


def interleaved(fns: dict, repeats: int) -> dict:
    """name -> (min wall time, min CPU time of this thread, the last return value) of
    ``repeats`` calls of each function, taken in turns (the CPU time is what the machine's
    other load inflates least)."""
    best = {name: [float("inf"), float("inf"), None] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0, c0 = time.perf_counter(), time.thread_time()
            out = fn()
            c, w = time.thread_time() - c0, time.perf_counter() - t0
            b = best[name]
            b[0], b[1], b[2] = min(b[0], w), min(b[1], c), out
    return {name: tuple(b) for name, b in best.items()}


def main() -> None:
    robot = scarasim.load_robot("scara600")
    ref = quintic(robot, [0.0, 0.5, 0.0, 0.0], [1.2, -0.6, 0.1, 2.0], 1.5, t_final=T_END)
    P = pk.pack(robot)
    breaks, coefs = (np.ascontiguousarray(a, dtype=float) for a in (ref.breaks, ref.coefs))
    f = pk.python_rhs(P, breaks, coefs)

    x0 = initial_state(ref, P)
    paper = scarasim.load_robot("paper")
    paper_ref = quintic(paper, [0.0, 0.5, 0.0, 0.0], [1.2, -0.6, 0.05, 2.0], 1.5, t_final=T_END)
    t = simulate(robot, ref).t  # (compiled first)

    def kernel(integrate, x_start=x0):
        return integrate(x_start, t, P, breaks, coefs, PLANT_RTOL, default_atol(P), 1.0,
                         10_000_000, 1e6)

    def scipy(method, rtol):
        return lambda: solve_ivp(f, (0.0, T_END), x0, method=method, rtol=rtol,
                                 atol=rtol * 1e-2, t_eval=t)

    fns = {"scarasim simulate()": lambda: simulate(robot, ref),
           "simulate() + summary read": lambda: dict(simulate(robot, ref).summary),
           "kernel alone: DP5": lambda: kernel(pk.integrate),
           "kernel alone: RODAS4, FD J": lambda: kernel(_plant_rodas.integrate),
           "scipy DOP853 rtol=1e-09": scipy("DOP853", 1e-9),
           "scipy Radau rtol=1e-08": scipy("Radau", 1e-8),
           "paper": lambda: simulate(paper, paper_ref)}
    for fn in fns.values():
        fn()  # compiled, warm
    got = interleaved(fns, REPEATS)
    tight = solve_ivp(f, (0.0, T_END), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)

    def err(Y, Y_ref=tight.y[:4].T):
        e = np.max(np.abs(Y - Y_ref), axis=0)
        return max(e[0], e[1], e[3]), e[2]

    t_sim, c_sim, res = got["scarasim simulate()"]
    rows = [("scarasim simulate()", t_sim, c_sim,
             f"{res.summary['n_steps']}+{res.summary['n_rejected']}",
             err(np.column_stack([res[c] for c in ("q1", "q2", "q3", "q4")])))]
    wall, cpu, _ = got["simulate() + summary read"]
    rows.append(("simulate() + summary read", wall, cpu, rows[0][3], rows[0][4]))  # same run
    for name in ("kernel alone: DP5", "kernel alone: RODAS4, FD J"):
        wall, cpu, (Y, _, _, _, n_acc, n_rej) = got[name]
        rows.append((name, wall, cpu, f"{n_acc}+{n_rej}", err(Y[:, :4])))
    for name in ("scipy DOP853 rtol=1e-09", "scipy Radau rtol=1e-08"):
        wall, cpu, sol = got[name]
        rows.append((name, wall, cpu, f"{sol.nfev} f", err(sol.y[:4].T)))
    t_paper, c_paper, _ = got["paper"]
    print(f"scara-600, every plant option, {T_END} s simulated; CPU {cpu_name()}, "
          f"{os.cpu_count()} cores, load {', '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"min of {REPEATS} repeats each, interleaved")
    print(f"{'contender':<28}{'wall [s]':>10}{'x real':>8}{'cpu [s]':>10}{'x real':>8}"
          f"{'steps':>12}{'err [rad]':>11}{'err d3 [m]':>12}{'vs scarasim':>13}")
    for name, wall, cpu, steps, (e_rad, e_m) in rows:
        print(f"{name:<28}{wall:>10.4f}{T_END / wall:>8.0f}{cpu:>10.4f}{T_END / cpu:>8.0f}"
              f"{steps:>12}{e_rad:>11.2e}{e_m:>12.2e}{cpu / c_sim:>12.2f}x")
    print(f"{'(scale) paper kernel, rigid':<28}{t_paper:>10.4f}{T_END / t_paper:>8.0f}"
          f"{c_paper:>10.4f}{T_END / c_paper:>8.0f}{'':>35}{c_paper / c_sim:>12.2f}x")
    met = "met" if T_END / t_sim >= TARGET else "NOT met"
    print(f"TARGET simulate() >= {TARGET:.0f}x real time (<= {T_END / TARGET * 1e3:.2f} ms): "
          f"wall {t_sim * 1e3:.2f} ms = {T_END / t_sim:.0f}x ({met}), CPU {c_sim * 1e3:.2f} ms "
          f"= {T_END / c_sim:.0f}x")
    t_all = got["simulate() + summary read"][0]
    met = "met" if T_END / t_all >= TARGET else "NOT met"
    print(f"       with its summary read: wall {t_all * 1e3:.2f} ms = {T_END / t_all:.0f}x ({met})")
    spread(kernel, f, x0, t, err)


def spread(kernel, f, x0, t, err) -> None:
    """The DP5 kernel's error over runs whose start differs by SPREAD_STEP rad in q1 (the
    reference solution moves by far less: printed too)."""
    errors = []
    for k in range(SPREAD_RUNS):
        x = x0.copy()
        x[0] += k * SPREAD_STEP
        errors.append(err(kernel(pk.integrate, x)[0][:, :4])[0])
    x = x0.copy()
    x[0] += (SPREAD_RUNS - 1) * SPREAD_STEP
    moved = solve_ivp(f, (0.0, T_END), x, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    errors = np.array(errors)
    print(f"error spread, q1 start + k*{SPREAD_STEP:g} rad, k < {SPREAD_RUNS}: median "
          f"{np.median(errors):.1e} rad, max {errors.max():.1e} rad, {np.sum(errors > 1e-6)}/"
          f"{SPREAD_RUNS} runs over 1e-6 rad; the DOP853 reference itself moves by "
          f"{err(moved.y[:4].T)[0]:.1e} rad")


if __name__ == "__main__":
    main()
