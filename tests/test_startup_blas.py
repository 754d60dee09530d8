"""The `scarasim` program runs numpy with one OpenBLAS thread (cli/main.py: its arrays are
small, and OpenBLAS's idle threads spin as numpy loads), unless the environment says
otherwise; the command line called in-process leaves the caller's environment alone."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

_PROBE = """
import os, sys
sys.argv = ["scarasim", "fk", "0", "0", "0", "0"]
import atexit
atexit.register(lambda: print("BLAS", os.environ.get("OPENBLAS_NUM_THREADS"), file=sys.stderr))
from scarasim.cli.main import main
main()
"""


@pytest.mark.parametrize("given, seen", [(None, "1"), ("3", "3")])
def test_the_program_sets_one_blas_thread_unless_told(given, seen):
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    p = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                       timeout=120, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stderr.strip().splitlines()[-1] == f"BLAS {seen}"


def test_main_called_in_process_leaves_the_environment(monkeypatch, capsys):
    from scarasim import cli

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    assert cli.main(["fk", "0", "0", "0", "0"]) == 0
    assert "OPENBLAS_NUM_THREADS" not in os.environ
