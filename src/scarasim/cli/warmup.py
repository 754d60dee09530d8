"""`scarasim warmup`: compile the simulation kernels now and cache them (make's install step)."""

from __future__ import annotations

import time


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "warmup", help="compile and cache the simulation kernels now (run once after install)",
        description="Compile the compiled kernels (simulate, simulate_batch, drilling, batch "
                    "kinematics) and cache them on disk, so the first real command does not "
                    "wait for the compiler.  Run once after installing; a run with the cache "
                    "in place only loads it.")
    p.set_defaults(func=cmd_warmup)


def warm_up() -> None:
    """Run each compiled path once on a tiny problem (the signatures the commands use)."""
    import numpy as np

    from ..model import fastkin
    from ..model.robot import load_robot
    from ..motion import scenarios
    from ..sim.batch import simulate_batch
    from ..sim.simulation import simulate

    robot = load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-3")
    simulate(robot, ref, t_end=0.01)
    simulate_batch(robot, ref, {"controller.kp.1": [400.0, 500.0]}, t_end=0.01)
    q = np.zeros((fastkin.MIN_BATCH, 4))
    fastkin.fk(robot, q)
    fastkin.ik(robot, np.full((fastkin.MIN_BATCH, 4), 0.2))


def cmd_warmup(args) -> int:
    from ..common import jit

    if not jit.COMPILED:
        print("numba is not in use (not installed, or NUMBA_DISABLE_JIT=1): nothing to compile")
        return 0
    start = time.perf_counter()
    warm_up()
    print(f"the simulation kernels are compiled and cached ({time.perf_counter() - start:.1f} s)")
    return 0
