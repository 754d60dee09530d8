"""simulate() around its integration (issue 15): a whole call on paper-3 against the
integration alone (``kernel.integrate`` on the same packed inputs), interleaved, min of equal
repeats, and what the rest of the call spends (each stage timed alone, min of the repeats).
The summary's metrics are computed when it is first read: the call with its summary read is
timed too.

Target: the whole call <= 1.3x the integration.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import scarasim
from scarasim.motion import scenarios
from scarasim.sim import checks, kernel, simulation

from _machine import best_of, machine_line


def integration(robot, ref):
    """The integration alone, as simulate() calls it (settings and packing done before)."""
    run = checks.settings(ref, t_end=None, dt_out=1e-3, rtol=simulation.DEFAULT_RTOL,
                          atol=None, default_atol=simulation.DEFAULT_ATOL, h_max=None,
                          max_steps=5_000_000)
    P = kernel.pack(robot, rotor_coupling=True)
    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    args = (x0, run.t, P, np.ascontiguousarray(ref.breaks, dtype=float),
            np.ascontiguousarray(ref.coefs, dtype=float), run.rtol, run.atol, run.h_max,
            run.max_steps, simulation.STATE_BOUND)
    return lambda: kernel.integrate(*args), run, P


def stages(robot, ref, run, P, Y) -> dict:
    """Each piece of a call beside the integration, as a function of no arguments."""
    from scarasim.sim.run_columns import RunColumns

    cols = lambda: RunColumns(simulation.COLUMNS, robot, ref, run.t, Y, P)  # noqa: E731
    return {
        "settings + input checks": lambda: checks.settings(
            ref, t_end=None, dt_out=1e-3, rtol=simulation.DEFAULT_RTOL, atol=None,
            default_atol=simulation.DEFAULT_ATOL, h_max=None, max_steps=5_000_000),
        "pack": lambda: kernel.pack(robot, rotor_coupling=True),
        "step budget": lambda: checks.check_step_budget(run),
        "summary (columns it needs, metrics, path deviation)":
            lambda: simulation.summarize(robot, ref, cols(), P),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args(argv)
    print(machine_line())
    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-3")
    integrate, run, P = integration(robot, ref)
    fns = {"integration alone": integrate,
           "simulate() whole call": lambda: simulation.simulate(robot, ref),
           "simulate() + its summary read": lambda: dict(simulation.simulate(robot, ref).summary)}
    best = dict.fromkeys(fns, float("inf"))
    for fn in fns.values():
        fn()  # compiled and warm
    for _ in range(args.repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    print(f"paper-3, min of {args.repeats} interleaved calls each:")
    for name, t in best.items():
        print(f"  {name:<28}{t * 1e3:8.3f} ms")
    for name in list(fns)[1:]:
        print(f"  ratio {name}: {best[name] / best['integration alone']:.2f}x (target <= 1.3x)")
    Y = integrate()[0]
    print("beside the integration (each stage alone, min of the repeats):")
    for name, fn in stages(robot, ref, run, P, Y).items():
        t = best_of(fn, args.repeats)[0]
        print(f"  {name:<54}{t * 1e3:8.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
