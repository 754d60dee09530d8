"""The compiled kernels' cache (common/jit.py, issue 15): kernels still run where no cache folder
is writable, and one line says when a kernel really compiles.

The unwritable case is reproduced for real, also as root (who may write anywhere): a copy of the
package whose every ``__pycache__`` is a plain file (numba's in-tree locator cannot create its
folder) and HOME=/dev/null (the user-wide locator cannot either).  Before the fallback this
crashed with "cannot cache function 'sincos': no locator available".
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import scarasim
from scarasim.common import jit

pytestmark = pytest.mark.skipif(not jit.COMPILED, reason="needs numba")

SRC = Path(scarasim.__file__).parent
# a real kernel: fastkin's FK of 4096 poses (>= MIN_BATCH, so compiled) against the numpy path;
# importing sim.kernel decorates every simulation kernel (where the crash happened)
PROBE = """
import numpy as np, scarasim
from scarasim.common import jit
jit.announce_compilation(terminal_only=False)
import scarasim.sim.kernel
from scarasim.model import fastkin, kinematics
robot = scarasim.load_robot("paper")
q = np.random.default_rng(1).uniform(-1, 1, (4096, 4))
assert np.max(np.abs(fastkin.fk(robot, q) - kinematics._fk_numpy(robot, q))) < 1e-15
print("ok", scarasim.__file__)
"""


def _unwritable_copy(tmp_path: Path) -> Path:
    root = tmp_path / "site"
    shutil.copytree(SRC, root / "scarasim", ignore=shutil.ignore_patterns("__pycache__"))
    for folder in [p for p in (root / "scarasim").rglob("*") if p.is_dir()] + [root / "scarasim"]:
        (folder / "__pycache__").write_text("a file where numba wants a folder")
    for path in root.rglob("*"):
        path.chmod(path.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    return root


def _probe(root: Path, tmpdir: Path, **extra):
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONPATH")}
    env.update(HOME="/dev/null", PYTHONPATH=str(root), PYTHONDONTWRITEBYTECODE="1",
               TMPDIR=str(tmpdir), **extra)
    return subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                          env=env, cwd=tmpdir, timeout=600)


def test_kernels_run_without_a_writable_cache_folder(tmp_path):
    root = _unwritable_copy(tmp_path)
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    p = _probe(root, tmpdir)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stdout.startswith("ok " + str(root)), p.stdout  # the unwritable copy ran
    cache = tmpdir / f"scarasim-numba-{os.getuid()}"
    warning, compiling = p.stderr.strip().splitlines()
    assert warning == ("scarasim: warning: neither the package folder nor the user's cache "
                       "folder is writable for the compiled kernels; caching them in "
                       f"{cache} (set NUMBA_CACHE_DIR to choose)")
    assert compiling == jit.COMPILING_MESSAGE
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    assert list(cache.rglob("*.nbi")), "nothing cached"
    # a second process loads the kernels from there: the warning again, no compilation
    p = _probe(root, tmpdir)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stderr.strip().splitlines() == [warning]


def test_the_crash_it_replaces_is_real(tmp_path):
    """Plain numba on the same copy, without scarasim's fallback: the crash of the issue."""
    root = _unwritable_copy(tmp_path)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(HOME="/dev/null", PYTHONDONTWRITEBYTECODE="1")
    code = ("import sys, numba; sys.path.insert(0, %r)\n"
            "exec(compile('def sincos(x):\\n    return x', %r, 'exec'))\n"
            "numba.njit(cache=True)(sincos)") % (str(root), str(root / "scarasim/model/fastkin.py"))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=tmp_path, timeout=300)
    assert p.returncode != 0 and "cannot cache function 'sincos': no locator available" in p.stderr


def test_private_cache_dir_refuses_a_folder_others_can_write(tmp_path, monkeypatch):
    monkeypatch.setattr(jit.tempfile, "gettempdir", lambda: str(tmp_path))
    mine = Path(jit.private_cache_dir())
    assert mine == tmp_path / f"scarasim-numba-{os.getuid()}"
    assert stat.S_IMODE(mine.stat().st_mode) == 0o700
    mine.chmod(0o777)  # someone could plant kernels there: a fresh private folder instead
    other = Path(jit.private_cache_dir())
    assert other != mine and other.parent == tmp_path and other.name.startswith("scarasim-numba-")
    assert stat.S_IMODE(other.stat().st_mode) == 0o700


def test_private_cache_dir_none_where_nothing_can_be_created(monkeypatch):
    monkeypatch.setattr(jit.tempfile, "gettempdir", lambda: "/dev/null/tmp")
    assert jit.private_cache_dir() is None


def test_announce_only_on_a_terminal(tmp_path):
    with open(tmp_path / "log", "w") as f:
        assert jit.announce_compilation(f) is False  # a file: silent


def _on_a_terminal(code: str, cache: Path) -> str:
    """Run code with stderr on a pseudo-terminal; what it wrote there."""
    import pty

    master, slave = pty.openpty()
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    p = subprocess.run([sys.executable, "-c", code], stderr=slave, stdout=subprocess.PIPE,
                       env=env, timeout=600)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the terminal's other end is closed and drained
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert p.returncode == 0, p.stdout
    return b"".join(chunks).decode()


def test_the_command_line_announces_a_compilation_once(tmp_path):
    """As `scarasim` does (cli.main._announce_compilation before the command runs): the line on
    the terminal while a kernel compiles into a fresh cache; nothing once it is cached."""
    code = ("import sys, numpy as np, scarasim\n"
            "from scarasim.cli.main import _announce_compilation\n"
            "_announce_compilation()\n"
            "assert 'numba' not in sys.modules  # asked for before numba loads\n"
            "from scarasim.model import fastkin\n"
            "fastkin.fk(scarasim.load_robot('paper'), np.zeros((4096, 4)))\n"
            "fastkin.ik(scarasim.load_robot('paper'), np.full((4096, 4), 0.2))\n")
    first = _on_a_terminal(code, tmp_path)
    assert first.strip().splitlines() == [jit.COMPILING_MESSAGE]
    assert _on_a_terminal(code, tmp_path) == ""
