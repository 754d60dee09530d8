"""A 4-axis flexible plant (the scara-600 preset: harmonic drives, spline, payload, friction,
current limits) over 2.5 s simulated: scarasim's plant kernel against scipy on the same
right-hand side, in one run.

Printed: wall time (min of equal repeat counts), ratio to real time, steps (accepted +
rejected), error against DOP853 at rtol = atol = 1e-12 (target 1e-6 rad on the joints, 1e-8 m
on d3), ratio to scarasim, the CPU and the load.  The scipy peers call the plant kernel's
compiled rhs() from Python (the same equations; its evaluation is compiled, so the peers' cost
is their stepping), Radau with its finite-difference Jacobian.  Two compiled kernels alone (no
columns, no summary), at the plant's default tolerances: its DP5 loop, and RODAS4 with a
finite-difference Jacobian (_plant_rodas.py), the stiff alternative docs/model.md §12.7 weighs.
"""

from __future__ import annotations

import os

import numpy as np

import _plant_rodas  # noqa: E402  (benchmarks/ is the script's folder)
from _machine import best_of, cpu_name  # noqa: E402
from scipy.integrate import solve_ivp

import scarasim
from scarasim.motion.trajectory import quintic
from scarasim.sim import plant_kernel as pk
from scarasim.sim.plant_run import PLANT_RTOL, default_atol, initial_state
from scarasim.sim.simulation import simulate

REPEATS = 3
T_END = 2.5


def main() -> None:
    robot = scarasim.load_robot("scara600")
    ref = quintic(robot, [0.0, 0.5, 0.0, 0.0], [1.2, -0.6, 0.1, 2.0], 1.5, t_final=T_END)
    P = pk.pack(robot)
    breaks, coefs = (np.ascontiguousarray(a, dtype=float) for a in (ref.breaks, ref.coefs))
    scratch = (np.zeros((8, 8)), np.zeros(pk.NV), np.ones(pk.NSW))

    def f(t, x):
        dx = np.empty(pk.NX)
        pk.rhs(t, x, P, breaks, coefs, dx, *scratch)
        return dx

    simulate(robot, ref)  # compile
    t_sim, res = best_of(lambda: simulate(robot, ref), REPEATS)
    t = res.t
    x0 = initial_state(ref, P)
    tight = solve_ivp(f, (0.0, T_END), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)

    def err(Y):
        e = np.max(np.abs(Y - tight.y[:4].T), axis=0)
        return max(e[0], e[1], e[3]), e[2]

    n_sim = f"{res.summary['n_steps']}+{res.summary['n_rejected']}"
    rows = [("scarasim simulate()", t_sim, n_sim, err(np.column_stack(
        [res[c] for c in ("q1", "q2", "q3", "q4")])))]
    for name, integrate in (("kernel alone: DP5", pk.integrate),
                            ("kernel alone: RODAS4, FD J", _plant_rodas.integrate)):
        def run(integrate=integrate):
            return integrate(x0, t, P, breaks, coefs, PLANT_RTOL, default_atol(P), 1.0,
                             10_000_000, 1e6)
        run()  # compile
        wall, (Y, _, _, _, n_acc, n_rej) = best_of(run, REPEATS)
        rows.append((name, wall, f"{n_acc}+{n_rej}", err(Y[:, :4])))
    paper = scarasim.load_robot("paper")
    paper_ref = quintic(paper, [0.0, 0.5, 0.0, 0.0], [1.2, -0.6, 0.05, 2.0], 1.5, t_final=T_END)
    t_paper, _ = best_of(lambda: simulate(paper, paper_ref), REPEATS)
    for method, rtol in (("DOP853", 1e-9), ("Radau", 1e-8)):
        wall, sol = best_of(lambda: solve_ivp(f, (0.0, T_END), x0, method=method, rtol=rtol,
                                              atol=rtol * 1e-2, t_eval=t), REPEATS)
        rows.append((f"scipy {method} rtol={rtol:g}", wall, f"{sol.nfev} f", err(sol.y[:4].T)))
    print(f"scara-600, every plant option, {T_END} s simulated; CPU {cpu_name()}, "
          f"{os.cpu_count()} cores, load {', '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"min of {REPEATS} repeats each")
    print(f"{'contender':<28}{'wall [s]':>10}{'x real time':>13}{'steps':>12}{'err [rad]':>11}"
          f"{'err d3 [m]':>12}{'vs scarasim':>13}")
    for name, wall, steps, (e_rad, e_m) in rows:
        print(f"{name:<28}{wall:>10.4f}{T_END / wall:>13.1f}{steps:>12}{e_rad:>11.2e}"
              f"{e_m:>12.2e}{wall / t_sim:>12.2f}x")
    print(f"{'(scale) paper kernel, rigid':<28}{t_paper:>10.4f}{T_END / t_paper:>13.1f}"
          f"{'':>35}{t_paper / t_sim:>12.2f}x")


if __name__ == "__main__":
    main()
