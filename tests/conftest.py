"""Shared fixtures.  Robots are immutable, so one instance per session is safe to share
(and session scope keeps them usable inside hypothesis tests)."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

import scarasim


@pytest.fixture(scope="session")
def paper() -> scarasim.Robot:
    """The paper's robot (MODEL.md "The paper robot"), with dynamics and controller data."""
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
