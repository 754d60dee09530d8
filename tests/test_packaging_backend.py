"""The build backend's parts (build_backend/scarasim_build.py, issue 15), fast: the cache files
added to a wheel and its RECORD, the plain wheel where numba is missing or precompiling is off,
the kernels a tree lends to the build, and which cache files are fresh enough to ship.  The whole
path (build, install into a fresh venv, a first run that compiles nothing) is in
tests/test_packaging.py; benchmarks/first_run.py measures it from an empty cache."""

from __future__ import annotations

import base64
import csv
import hashlib
import io
import shutil
import sys
import zipfile
from pathlib import Path

import pytest

from scarasim.common import jit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "build_backend"))
backend = pytest.importorskip("scarasim_build")


@pytest.fixture(autouse=True)
def no_terminal(tmp_path, monkeypatch):
    """The backend's lines go to no terminal of the one running the tests."""
    monkeypatch.setattr(backend, "TERMINAL", str(tmp_path / "no-terminal" / "tty"))


def _wheel(path: Path) -> Path:
    """A small wheel as setuptools lays it out: the package, then .dist-info with RECORD last."""
    files = {"scarasim/__init__.py": b"", "scarasim/sim/kernel.py": b"x = 1\n",
             "scarasim-1.0.dist-info/METADATA": b"Name: scarasim\n",
             "scarasim-1.0.dist-info/WHEEL": b"Wheel-Version: 1.0\nGenerator: setuptools\n"
                                             b"Root-Is-Purelib: true\nTag: py3-none-any\n"}
    record = "".join(backend._record_line(n, d) + "\n" for n, d in files.items())
    with zipfile.ZipFile(path, "w") as whl:
        for name, data in files.items():
            whl.writestr(name, data)
        whl.writestr("scarasim-1.0.dist-info/RECORD", record + "scarasim-1.0.dist-info/RECORD,,\n")
    return path


def test_kernel_files_join_the_wheel_and_its_record(tmp_path):
    wheel = _wheel(tmp_path / "scarasim-1.0-py3-none-any.whl")
    cache = tmp_path / "tree" / "scarasim" / "sim" / "__pycache__"
    cache.mkdir(parents=True)
    index, kernel = cache / "kernel.f-3.py311.nbi", cache / "kernel.f-3.py311.1.nbc"
    index.write_bytes(b"index")
    kernel.write_bytes(b"\x00machine code" * 100)
    backend._append_to_wheel(wheel, tmp_path / "tree", [index, kernel])
    with zipfile.ZipFile(wheel) as whl:
        names = whl.namelist()
        rows = list(csv.reader(io.StringIO(whl.read("scarasim-1.0.dist-info/RECORD").decode())))
        assert whl.read("scarasim/sim/__pycache__/kernel.f-3.py311.1.nbc") == kernel.read_bytes()
        assert whl.read("scarasim/sim/kernel.py") == b"x = 1\n"
    assert names[-1] == "scarasim-1.0.dist-info/RECORD"
    assert names.index("scarasim/sim/__pycache__/kernel.f-3.py311.nbi") < names.index(
        "scarasim-1.0.dist-info/METADATA")  # the package's files before its .dist-info
    assert rows[-1] == ["scarasim-1.0.dist-info/RECORD", "", ""]
    listed = {row[0]: row for row in rows}
    assert len(listed) == len(rows) == 7
    digest = base64.urlsafe_b64encode(hashlib.sha256(kernel.read_bytes()).digest()).rstrip(b"=")
    assert listed["scarasim/sim/__pycache__/kernel.f-3.py311.1.nbc"][1:] == [
        "sha256=" + digest.decode(), "1300"]
    assert not list(tmp_path.glob("*.part"))  # written aside, then renamed


def test_a_failed_rewrite_leaves_the_plain_wheel_and_no_part_file(tmp_path):
    """A kernel file that cannot be read (a full disk, a file gone) while the wheel is
    rewritten: the plain wheel stays, under its own name, with nothing beside it."""
    wheel = _wheel(tmp_path / "scarasim-1.0-py3-none-any.whl")
    plain = wheel.read_bytes()
    with pytest.raises(FileNotFoundError):
        backend._append_to_wheel(wheel, tmp_path, [tmp_path / "gone.nbc"],
                                 backend._interpreter_tag())
    assert sorted(p.name for p in tmp_path.iterdir()) == [wheel.name]
    assert wheel.read_bytes() == plain


def test_the_builds_lines_reach_the_terminal_pip_hides_them_from(tmp_path, monkeypatch, capsys):
    terminal = tmp_path / "tty"
    terminal.write_text("")
    monkeypatch.setattr(backend, "TERMINAL", str(terminal))
    backend._say("compiling")  # (stderr captured, as pip does)
    assert capsys.readouterr().err == "scarasim build: compiling\n"
    assert terminal.read_text() == "scarasim build: compiling\n"
    monkeypatch.setattr(backend, "TERMINAL", str(tmp_path / "none" / "tty"))
    backend._say("no terminal")  # (CI: none to write to)
    assert capsys.readouterr().err == "scarasim build: no terminal\n"


def test_the_builds_requirements_are_the_projects_but_matplotlib():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert backend.KERNEL_REQUIRES == [d for d in project["dependencies"]
                                       if not d.startswith("matplotlib")]


def test_a_wheel_with_kernels_is_tagged_for_this_python_and_platform(tmp_path):
    from packaging.tags import sys_tags
    from packaging.utils import parse_wheel_filename

    wheel = _wheel(tmp_path / "scarasim-1.0-py3-none-any.whl")
    with zipfile.ZipFile(wheel) as whl:
        before = {i.filename: whl.read(i) for i in whl.infolist()}
    tag = backend._interpreter_tag()
    tagged = backend._append_to_wheel(wheel, tmp_path, [], tag)
    assert tagged.name == f"scarasim-1.0-{tag}.whl" and not wheel.exists()
    assert not list(tmp_path.glob("*.part"))
    assert set(parse_wheel_filename(tagged.name)[3]) <= set(sys_tags())  # pip installs it here
    assert tag.startswith(f"cp{sys.version_info[0]}{sys.version_info[1]}-none-")
    with zipfile.ZipFile(tagged) as whl:
        after = {i.filename: whl.read(i) for i in whl.infolist()}
    assert list(after) == list(before)
    info = after["scarasim-1.0.dist-info/WHEEL"].decode()
    assert info.splitlines() == ["Wheel-Version: 1.0", "Generator: setuptools",
                                 "Root-Is-Purelib: true", f"Tag: {tag}"]
    rows = {r[0]: r for r in csv.reader(io.StringIO(after["scarasim-1.0.dist-info/RECORD"]
                                                      .decode()))}
    digest = base64.urlsafe_b64encode(hashlib.sha256(info.encode()).digest()).rstrip(b"=")
    assert rows["scarasim-1.0.dist-info/WHEEL"][1:] == ["sha256=" + digest.decode(),
                                                         str(len(info))]
    unchanged = [n for n in before if not n.endswith(("/WHEEL", "/RECORD"))]
    assert all(after[n] == before[n] for n in unchanged)


def test_without_numba_or_with_precompiling_off_the_wheel_is_plain(monkeypatch, capsys, tmp_path):
    import importlib.util
    import types

    # setuptools' own answer stood in for (this venv's setuptools may predate pyproject's)
    monkeypatch.setattr(backend, "_setuptools", types.SimpleNamespace(
        get_requires_for_build_wheel=lambda settings: ["wheel"],
        get_requires_for_build_editable=lambda settings: ["wheel"]))
    monkeypatch.setenv("SCARASIM_PRECOMPILE", "0")
    assert backend.get_requires_for_build_wheel() == ["wheel"]
    monkeypatch.delenv("SCARASIM_PRECOMPILE")
    assert backend.get_requires_for_build_wheel() == ["wheel", *backend.KERNEL_REQUIRES]
    assert backend.get_requires_for_build_editable() == ["wheel", *backend.KERNEL_REQUIRES]
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    assert backend._numba_importable() is False
    assert capsys.readouterr().err == ("scarasim build: numba is not importable here: no compiled "
                                       "kernels in the wheel (its first run compiles them)\n")


def test_a_failed_warm_up_leaves_the_wheel_plain_with_a_line(tmp_path, capsys):
    root = tmp_path / "tree"
    (root / "scarasim").mkdir(parents=True)
    (root / "scarasim" / "__init__.py").write_text("raise ImportError('broken on purpose')\n")
    assert backend._warm_up(root, root / "scarasim", tmp_path / "files.json") == []
    err = capsys.readouterr().err
    assert err.startswith("scarasim build: the kernels did not compile (ImportError: broken on "
                          "purpose): none in the wheel") and err.count("\n") == 1


def test_the_tree_lends_its_kernels_to_the_built_package(tmp_path, monkeypatch):
    seed = tmp_path / "seed"
    (seed / "sim" / "__pycache__").mkdir(parents=True)
    (seed / "gone" / "__pycache__").mkdir(parents=True)
    (seed / "sim" / "__pycache__" / "kernel.f-3.py311.nbi").write_bytes(b"i")
    (seed / "sim" / "__pycache__" / "kernel.cpython-311.pyc").write_bytes(b"p")  # not a kernel
    (seed / "gone" / "__pycache__" / "old.f-1.py311.nbi").write_bytes(b"o")  # no such folder
    built = tmp_path / "built"
    (built / "sim").mkdir(parents=True)
    monkeypatch.setenv("SCARASIM_KERNEL_SEED", str(seed))
    assert backend._borrow_kernels(built) == 1
    assert sorted(p.relative_to(built).as_posix() for p in built.rglob("*.*")) == [
        "sim/__pycache__/kernel.f-3.py311.nbi"]


@pytest.mark.skipif(not jit.COMPILED, reason="needs numba")
def test_only_fresh_cache_files_are_shipped(tmp_path, monkeypatch):
    import numba

    from scarasim.cli.warmup import kernel_cache_files

    monkeypatch.setattr(jit, "_PACKAGE_ROOT", str(tmp_path))
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    source = tmp_path / "kernels.py"

    def compiled(text: str, *args):
        source.write_text(text)
        jit._content_hash.cache_clear()
        namespace = {"__name__": "_ship_probe"}
        exec(compile(text, str(source), "exec"), namespace)
        kernel = jit.jit(namespace["f"])
        for x in args:
            kernel(x)
        return kernel  # (alive: the files shipped are those of the kernels in use)

    used = [compiled("def f(x):\n    return x + 1\n", 1.0, 1)]  # two signatures: two files
    cache = tmp_path / "__pycache__"
    index = next(cache.glob("kernels.f-1.*.nbi"))
    # the same files for another module that no kernel in this process uses: not shipped
    shutil.copyfile(source, tmp_path / "unused.py")
    for f in cache.glob("kernels.*"):
        shutil.copyfile(f, cache / f.name.replace("kernels.", "unused."))
    assert [p.name for p in kernel_cache_files(tmp_path)] == [
        index.name, index.name[:-4] + ".1.nbc", index.name[:-4] + ".2.nbc"]
    (cache / (index.name[:-4] + ".7.nbc")).write_bytes(b"named by no index")
    used.append(compiled("def f(x):\n    return x + 2\n", 1.0))  # one signature: 2 and 7 stale
    assert [p.name for p in kernel_cache_files(tmp_path)][1:] == [index.name[:-4] + ".1.nbc"]
    source.write_text("def f(x):\n    return x + 3\n")  # edited since: the index is stale
    jit._content_hash.cache_clear()
    assert kernel_cache_files(tmp_path) == []
