"""Shared fixtures.  Robots are immutable, so one instance per session is safe to share
(and session scope keeps them usable inside hypothesis tests)."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest
from hypothesis import settings

import scarasim

# tests/ on the path, so test modules can import their helper modules (_lagrange) by name
# under pytest's importlib import mode
sys.path.insert(0, str(Path(__file__).parent))

# CI replays the same examples on every run (a failure there is reproducible); a developer's
# run explores new ones.  HYPOTHESIS_PROFILE=ci picks the CI behaviour locally.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


@pytest.fixture(scope="session")
def paper() -> scarasim.Robot:
    """The paper's robot (docs/model.md "The paper robot"), with dynamics and controller data."""
    return scarasim.load_robot("paper")


@pytest.fixture(scope="session")
def cobra() -> scarasim.Robot:
    """Adept Cobra 600, kinematics only (d1 = 0.387 m)."""
    return scarasim.load_robot("cobra600")


@pytest.fixture(scope="session")
def scarasim_exe() -> Path:
    """The installed `scarasim` console script of the running interpreter's environment."""
    exe = Path(sys.executable).parent / "scarasim"
    if not exe.is_file():
        found = shutil.which("scarasim")
        if found is None:
            pytest.skip("the scarasim console script is not installed")
        exe = Path(found)
    return exe


# --------------------------------------------------------------------------- pytest-xdist
# `make test` runs the suite on a worker a core (-n auto --dist loadgroup).  Tests of one group
# run one after the other on one worker.  Groups: what must not run twice at once (one Chromium,
# one Dask cluster, the sweeps that are killed while they run), and each module whose
# module-scoped fixtures are costly to build (a module split over two workers builds them twice).
_GROUPS = {  # nodeid prefix -> group, heaviest first: the workers take the groups in this order
    "tests/test_packaging.py": "packaging",  # a fresh venv, pip, the wheel's demo
    # sampled controllers: numba cannot cache the loop of a user's compiled law (the law is
    # its argument), so each process compiles it again (20 s idle, 1-3 min on a busy
    # machine): once, on one worker
    "tests/test_servo_loop.py": "sampled-loop",
    "tests/test_servo_cascade.py": "sampled-loop",
    "tests/test_plant_servo.py": "sampled-loop",
    "tests/test_loop_analysis.py": "sampled-loop",
    "tests/test_gui_browser.py": "chromium",
    "tests/test_gui_workbench.py": "chromium",
    "tests/test_sweep_dask.py": "dask",
    "docs/tutorials/04_dask_study.ipynb": "dask",
    "docs/tutorials/": "notebooks",
    "tests/test_sweep.py::test_killed_study": "sweep-processes",
    "tests/test_sweep.py::test_ctrl_c": "sweep-processes",
    "tests/test_sweep_batched.py::test_killed": "sweep-processes",
    "tests/test_gui_connections.py": "gui-timing",  # deadlines and slow readers
}


def _group(item) -> str | None:
    for prefix, group in _GROUPS.items():
        if item.nodeid.startswith(prefix):
            return group
    info = getattr(item, "_fixtureinfo", None)
    defs = info.name2fixturedefs.values() if info is not None else ()
    if any(d[-1].scope in ("module", "class") for d in defs if d):
        return item.nodeid.split("::", 1)[0]
    return None


def pytest_collection_modifyitems(config, items):
    if not getattr(config.option, "loadgroup", False):  # set on the workers of --dist loadgroup
        return  # a plain run keeps pytest's order
    rank = {group: n for n, group in enumerate(dict.fromkeys(_GROUPS.values()))}
    order = {}
    for item in items:
        group = _group(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
        order[item.nodeid] = rank.get(group, len(rank))
    items.sort(key=lambda item: order[item.nodeid])  # stable: the rest keep pytest's order
