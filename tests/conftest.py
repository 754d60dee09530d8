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
