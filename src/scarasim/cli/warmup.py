"""`scarasim warmup`: compile the simulation kernels now and cache them (make's install step,
and the build backend's while it builds a wheel: build_backend/scarasim_build.py)."""

from __future__ import annotations

import time
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "warmup", help="compile and cache the simulation kernels now (run once after install)",
        description="Byte-compile scarasim's modules and compile the kernels (simulate, "
                    "simulate_batch, drilling, batch "
                    "kinematics, sampled controllers, real plants) and cache them on disk, so "
                    "the first real command does not wait for the compiler.  `pip install .` "
                    "does this while it builds the wheel, whose kernels then load; run it once "
                    "after an install whose wheel carries none (built on another machine, or "
                    "with SCARASIM_PRECOMPILE=0 as make's editable install).  A run with the "
                    "cache in place only loads it.")
    p.set_defaults(func=cmd_warmup)


def warm_up() -> list[Path]:
    """Run each compiled path once on a tiny problem (the signatures the commands use): the
    paper robot's paths here, the sampled loop's and a real plant's in a second process
    when there is a second core (each half compiles for about a minute).  Returns the cache
    indexes the second process used (for :func:`kernel_cache_files`)."""
    import json
    import multiprocessing
    import os
    import tempfile

    if (os.cpu_count() or 1) < 2:
        _paper_paths()
        _sampled_and_plant_paths()
        return []
    with tempfile.TemporaryDirectory(prefix="scarasim-warmup-") as tmp:
        used = Path(tmp, "used.json")
        child = multiprocessing.get_context("spawn").Process(target=_second_process,
                                                             args=(str(used),))
        child.start()
        try:
            _paper_paths()
        finally:
            child.join()
        if child.exitcode != 0:
            raise RuntimeError(f"the warm-up's second process failed (exit code "
                               f"{child.exitcode})")
        return [Path(p) for p in json.loads(used.read_text())]


def _second_process(used: str) -> None:
    """:func:`_sampled_and_plant_paths`, then the cache indexes they used written to ``used``."""
    import json

    _sampled_and_plant_paths()
    package = Path(__file__).resolve().parents[1]
    Path(used).write_text(json.dumps([str(p) for p in _used_indexes(package)]))


def _paper_paths() -> None:
    import numpy as np

    from ..jobs.drilling import ordering  # the hole order (drill, CAM programs)
    from ..model import fastkin
    from ..sim import metrics
    from ..sim.batch import simulate_batch
    from ..sim.simulation import kinematic_run, simulate

    robot, ref = _paper()
    _read_and_write(simulate(robot, ref, t_end=0.01))  # the summary and CSV kernels too
    _read_and_write(kinematic_run(robot, ref, t_end=0.01))
    _read_and_write(simulate(robot, ref, t_end=0.01, thrust=(0.05, 8.0, 200.0)))  # drilling
    simulate_batch(robot, ref, {"controller.kp.1": [400.0, 500.0]}, t_end=0.01)
    fastkin.fk(robot, np.zeros((fastkin.MIN_BATCH, 4)))
    fastkin.ik(robot, np.full((fastkin.MIN_BATCH, 4), 0.2))
    nodes = np.array([[0.0, 0.0], [0.1, 0.2], [0.3, 0.1], [0.2, 0.4]])
    ordering.order_route(ordering.rapid_time_matrix(nodes, [1.0, 1.0], [2.0, 2.0], "quintic"), 0)
    ordering.rapid_times_along(nodes, [0, 1, 2, 3], [1.0, 1.0], [2.0, 2.0], "trapezoidal")
    metrics.path_deviation(nodes, nodes[::-1])  # the figures' distance to the path


def _sampled_and_plant_paths() -> None:
    """The sampled loop (cascade, sampled PD) and a real plant's kernels (scara600)."""
    from ..model.robot import load_robot
    from ..motion.trajectory import quintic
    from ..sim.simulation import simulate

    robot, ref = _paper()
    _read_and_write(simulate(_with_controller(robot, {"type": "cascade"}), ref, t_end=0.01))
    plant = load_robot("scara600")
    move = quintic(plant, [0.0, 0.5, 0.0, 0.0], [0.2, 0.4, 0.01, 0.1], 0.01, t_final=0.01)
    for controller in (None, {**plant.to_dict()["controller"], "sample_rate": 1000.0},
                       {"type": "cascade"}):
        _read_and_write(simulate(plant if controller is None else
                                 _with_controller(plant, controller), move))
    # a user's law on a plant: its inputs' block and the interval called from Python
    _read_and_write(simulate(plant, move, t_end=0.002, controller=lambda *a: [0.0] * 4))


def _paper():
    from ..model.robot import load_robot
    from ..motion import scenarios

    robot = load_robot("paper")
    return robot, scenarios.paper_reference(robot, "paper-3")


def _read_and_write(result) -> None:
    """Read a run's summary and format its CSV (kernels of their own)."""
    dict(result.summary)
    for _ in result.csv_pieces():
        pass


def _with_controller(robot, controller: dict):
    from ..model.robot import robot_from_dict

    data = robot.to_dict()
    data["controller"] = controller
    return robot_from_dict(data, source=f"{robot.name} (warm-up)")


def kernel_cache_files(package: Path, also_used=()) -> list[Path]:
    """The cache files under ``package`` of the kernels this process used (compiled or loaded),
    or whose indexes ``also_used`` names (:func:`warm_up`'s second process), that this numba
    would load: each one's index (``__pycache__/*.nbi``) where it carries this
    numba version and its source's content stamp, and the kernels (``*.nbc``) it names.  Stale
    files (an older source, another numba) and the kernels of other uses are left out: the
    build backend ships these in the wheel after :func:`warm_up`."""
    import numba

    from ..common import jit

    files = []
    for index in _used_indexes(package, also_used):
        source = index.parent.parent / (index.name.split(".", 1)[0] + ".py")
        read = jit.read_index(index)
        if read is None or read[0] != numba.__version__:
            continue
        _, stamp, overloads = read
        if source.is_file() and stamp == jit.source_stamp(str(source)):
            kernels = [index.parent / name for name in sorted(set(overloads.values()))]
            files += [index, *[k for k in kernels if k.is_file()]]
    return files


def _used_indexes(package: Path, also_used=()) -> list[Path]:
    """The cache index files under package of the dispatchers holding a compiled kernel, and
    those of ``also_used``."""
    import gc

    from numba.core.dispatcher import Dispatcher

    root = package.resolve()
    found = {p for p in map(Path.resolve, map(Path, also_used))
             if p.is_file() and root in p.parents}
    for obj in gc.get_objects():
        if issubclass(type(obj), Dispatcher) and obj.overloads:  # (type: no weak proxies)
            cache_file = getattr(getattr(obj, "_cache", None), "_cache_file", None)
            index = Path(getattr(cache_file, "_index_path", "")).resolve()
            if index.is_file() and root in index.parents:
                found.add(index)
    return sorted(found)


def byte_compile(package: Path | None = None) -> bool:
    """Write the .pyc files of the package's modules (``package``: scarasim's folder), whether
    they were written; nothing is said where the folder is read-only.  Python writes them as it
    imports, except with PYTHONDONTWRITEBYTECODE set (as on some CI machines) into an editable
    install, where every command then compiled scarasim's modules again: about 0.1 s."""
    import compileall

    package = Path(__file__).resolve().parents[1] if package is None else package
    return bool(compileall.compile_dir(str(package), quiet=2))


def cmd_warmup(args) -> int:
    from ..common import jit

    byte_compile()
    if not jit.COMPILED:
        print("numba is not in use (not installed, or NUMBA_DISABLE_JIT=1): nothing to compile")
        return 0
    start = time.perf_counter()
    warm_up()
    print(f"the simulation kernels are compiled and cached ({time.perf_counter() - start:.1f} s)")
    return 0
