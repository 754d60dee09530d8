"""What a user gets: the example files (`scarasim examples`), the sdist and the wheel built from
this tree, the wheel installed in a fresh venv and run from another folder, the dependency lower
bounds on the oldest and newest Python here, and the optional shell completion."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

from scarasim import cli

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SHIPPED = ("drill_job.toml", "my_path.csv", "my_robot.toml", "part_bracket.nc",
           "part_bracket_job.toml", "pcb_board.drl", "pcb_board_job.toml", "study.toml",
           "study_gear_vs_gain.toml")


def _run(capsys, *args) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------- scarasim examples


def test_examples_are_one_set_of_files_in_the_package():
    # in the repository examples/ links to the package's folder; an sdist holds copies
    package = ROOT / "src" / "scarasim" / "examples"
    assert sorted(p.name for p in EXAMPLES.iterdir()) == sorted(SHIPPED)
    for name in SHIPPED:
        assert (EXAMPLES / name).read_bytes() == (package / name).read_bytes()


def test_examples_command_copies_lists_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "ex"
    code, stdout, err = _run(capsys, "examples", out)
    assert code == 0 and err == ""
    for name in SHIPPED:
        assert (out / name).read_bytes() == (EXAMPLES / name).read_bytes()
        assert f"wrote {out / name}" in stdout
    (out / "study.toml").write_text("mine\n")
    code, stdout, err = _run(capsys, "examples", out)
    assert code == 2 and stdout == "" and err.count("\n") == 1
    assert "already has drill_job.toml" in err and "--force" in err
    assert (out / "study.toml").read_text() == "mine\n"  # nothing written
    code, _, _ = _run(capsys, "examples", out, "--force")
    assert code == 0 and (out / "study.toml").read_bytes() == (EXAMPLES / "study.toml").read_bytes()
    code, _, err = _run(capsys, "examples", out / "study.toml")
    assert code == 2 and "is not a folder" in err


def test_readme_commands_name_shipped_files(tmp_path, capsys, monkeypatch):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    named = set(re.findall(r"examples/([\w.]+\.(?:toml|csv))", readme))
    assert {"my_path.csv", "my_robot.toml", "study.toml"} <= named
    assert named <= set(SHIPPED)
    # the quick-start commands on the files, as written (from the repository's root)
    monkeypatch.chdir(ROOT)
    assert _run(capsys, "robot", "check", "examples/my_robot.toml")[0] == 0
    code, stdout, err = _run(capsys, "sweep", "examples/study.toml", "--dry-run")
    assert code == 0 and "9 runs" in stdout, err
    code, stdout, err = _run(capsys, "simulate", "--reference", "examples/my_path.csv",
                             "--robot", "examples/my_robot.toml", "--out", tmp_path / "run",
                             "--no-figures")
    assert code == 0, err


def test_my_robot_is_not_a_preset_and_loads_whole():
    import scarasim

    robot = scarasim.load_robot(EXAMPLES / "my_robot.toml")
    assert robot.name not in ("paper", "cobra600")
    robot.require_controller()  # dynamics, drives and controller: simulate works with it


# --------------------------------------------------------------------------- completion


def _complete(tmp_path, line: str) -> list[str]:
    """What the shell's hook gets for ``line``: the program run as bash's completion runs it
    (in a process of its own: argcomplete takes over file descriptors 8 and 9)."""
    answer = tmp_path / "completions"
    env = dict(os.environ, _ARGCOMPLETE="1", COMP_LINE=line, COMP_POINT=str(len(line)),
               _ARGCOMPLETE_IFS="\n", _ARGCOMPLETE_STDOUT_FILENAME=str(answer))
    p = subprocess.run([sys.executable, "-c", "from scarasim.cli import completion; "
                        "completion.main()"], env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return answer.read_text().split()


def test_shell_completion_completes_commands_and_options(tmp_path):
    pytest.importorskip("argcomplete")
    assert _complete(tmp_path, "scarasim exa") == ["examples"]
    assert _complete(tmp_path, "scarasim examples out --fo") == ["--force"]
    assert "--modes" in _complete(tmp_path, "scarasim demo --")


def test_without_argcomplete_the_command_line_works(monkeypatch, capsys):
    from scarasim.cli import completion

    monkeypatch.setitem(sys.modules, "argcomplete", None)  # import fails as if not installed
    monkeypatch.setenv("_ARGCOMPLETE", "1")
    assert completion.main(["fk", "0", "0", "0", "0"]) == 0
    assert "x = 0.4" in capsys.readouterr().out  # L1 + L2 of the paper robot


# --------------------------------------------------------------------------- sdist, wheel, venv


def _clean_env(**extra) -> dict[str, str]:
    """The environment without this checkout on the path: the venv's own scarasim runs."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    pytest.importorskip("build")
    out = tmp_path_factory.mktemp("dist")
    # sdist first, then the wheel from the unpacked sdist: the sdist is shown to build.  The
    # wheel's kernels are this checkout's (filled by `scarasim warmup`), lent to the build,
    # which loads them: a cold compile took 100-250 s on two busy cores
    # (benchmarks/bench_first_install.py measures that path)
    # (a session of its own: no controlling terminal for the backend's lines to go to)
    p = subprocess.run([sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)],
                       capture_output=True, text=True, start_new_session=True,
                       env=_clean_env(SCARASIM_PRECOMPILE="1",
                                      SCARASIM_KERNEL_SEED=str(ROOT / "src" / "scarasim")))
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return out


def _only(folder: Path, pattern: str) -> Path:
    found = sorted(folder.glob(pattern))
    assert len(found) == 1, found
    return found[0]


@pytest.mark.packaging
def test_sdist_carries_what_its_tests_need(dist):
    with tarfile.open(_only(dist, "scarasim-*.tar.gz")) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    need = {"tests/conftest.py", "tests/data/asym.toml", "tests/test_packaging.py",
            "docs/model.md", "docs/architecture.md", "LICENSE", "README.md", "Makefile",
            "pyproject.toml", "build_backend/scarasim_build.py",
            *(f"examples/{n}" for n in SHIPPED),
            *(f"src/scarasim/examples/{n}" for n in SHIPPED)}
    assert need <= names, sorted(need - names)
    assert not [n for n in names if "__pycache__" in n]


@pytest.mark.packaging
def test_wheel_carries_the_package_data(dist):
    with zipfile.ZipFile(_only(dist, "scarasim-*.whl")) as whl:
        names = set(whl.namelist())
        entry = next(n for n in names if n.endswith("entry_points.txt"))
        entry_points = whl.read(entry).decode()
    need = {"scarasim/py.typed", "scarasim/model/presets/paper.toml",
            "scarasim/model/presets/cobra600.toml", "scarasim/views/gui/static/index.html",
            "scarasim/views/gui/static/app.js", *(f"scarasim/examples/{n}" for n in SHIPPED)}
    assert need <= names, sorted(need - names)
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "scarasim = scarasim.cli.completion:main" in entry_points
    assert not [n for n in names if n.startswith("tests/")]


@pytest.mark.packaging
def test_wheel_carries_the_compiled_kernels(dist):
    """The build backend's warm-up: numba's cache files of the kernels, each in RECORD."""
    with zipfile.ZipFile(_only(dist, "scarasim-*.whl")) as whl:
        names = set(whl.namelist())
        record = whl.read(next(n for n in names if n.endswith(".dist-info/RECORD"))).decode()
    kernels = {n for n in names if re.search(r"/__pycache__/[^/]+\.nb[ic]$", n)}
    listed = {line.split(",", 1)[0] for line in record.splitlines()}
    assert kernels <= listed
    py = f"py{sys.version_info[0]}{sys.version_info[1]}"
    # the paper's paths, and those the warm-up's second process runs (sampled loops, plants)
    for stem in ("sim/__pycache__/kernel.integrate-", "sim/__pycache__/csv_format._format_rows-",
                 "model/__pycache__/fastkin.", "sim/__pycache__/servo.builtin_loop-",
                 "sim/__pycache__/plant_kernel.integrate-",
                 "sim/__pycache__/plant_servo.sampled_loop-",
                 "sim/__pycache__/plant_cascade.cascade_loop-",
                 "sim/__pycache__/plant_user_law.read_inputs-"):
        found = {n for n in kernels if n.startswith(f"scarasim/{stem}")}
        assert any(n.endswith(f".{py}.nbi") for n in found), stem
        assert any(n.endswith(".nbc") for n in found), stem
    assert not [n for n in names if n.endswith(".pyc")]
    tag = f"cp{sys.version_info[0]}{sys.version_info[1]}-none-"
    assert _only(dist, "scarasim-*.whl").name.split("-", 2)[2].startswith(tag)  # not py3-none-any


@pytest.fixture(scope="module")
def venv(dist, tmp_path_factory):
    """A plain venv (no --system-site-packages) with the wheel and its dependencies from pip:
    the dependencies are installed, not borrowed."""
    venv = tmp_path_factory.mktemp("installed") / "venv"
    # this interpreter's pip installs into it (--python): bootstrapping a pip into the venv
    # took seconds and is no part of the wheel; no byte-compiling of the dependencies either
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    p = subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"),
                        "install", "-q", "--no-compile", str(_only(dist, "scarasim-*.whl"))],
                       capture_output=True, text=True, env=_clean_env())
    assert p.returncode == 0, p.stderr[-3000:]
    yield venv
    shutil.rmtree(venv, ignore_errors=True)  # ~0.5 GB


# `scarasim ARGS` with numba's compile events counted (a kernel loaded from the cache raises none)
COUNTING = """import sys
from numba.core import event
compiled = []
class Compiles(event.Listener):
    on_start = lambda self, ev: compiled.append(ev.data.get("dispatcher"))
    on_end = lambda self, ev: None
event.register("numba:compile", Compiles())
from scarasim.cli.main import main
code = main(sys.argv[1:])
print("compiled:", sorted({getattr(d, "__name__", "?") for d in compiled}), file=sys.stderr)
sys.exit(code)
"""


@pytest.mark.packaging
def test_the_first_simulate_after_installing_the_wheel_compiles_nothing(venv, tmp_path):
    """Issue 15: the kernels come with the wheel, though pip gave every file a new time."""
    env = {k: v for k, v in _clean_env().items() if k != "NUMBA_CACHE_DIR"}
    p = subprocess.run([str(venv / "bin" / "python"), "-c", COUNTING, "simulate", "paper-3",
                        "--no-figures", "--out", "run"], cwd=tmp_path, capture_output=True,
                       text=True, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stderr.splitlines()[-1] == "compiled: []", p.stderr[-3000:]
    assert (tmp_path / "run" / "timeseries.csv").is_file()
    # a real plant's first run (its kernels compiled in the warm-up's second process)
    p = subprocess.run([str(venv / "bin" / "python"), "-c", COUNTING, "simulate", "--robot",
                        "scara600", "--from", "0", "30", "0", "0", "--to", "10", "20", "0.02",
                        "30", "--deg", "--t-move", "0.1", "--no-figures", "--out", "plant"],
                       cwd=tmp_path, capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stderr.splitlines()[-1] == "compiled: []", p.stderr[-3000:]


@pytest.mark.packaging
def test_wheel_in_a_fresh_venv_runs_examples_and_demo_from_another_folder(venv, tmp_path):
    """The installed wheel, run from another folder; its demo compiles no kernel (numba says
    so on stdout with NUMBA_DEBUG_CACHE=1: "data saved" for each kernel it compiles)."""
    py, exe = venv / "bin" / "python", venv / "bin" / "scarasim"
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in _clean_env().items() if k != "NUMBA_CACHE_DIR"}
    where = subprocess.run([str(py), "-c", "import scarasim; print(scarasim.__file__)"],
                           cwd=work, capture_output=True, text=True, env=env, check=True)
    assert where.stdout.startswith(str(venv)), where.stdout  # not this checkout
    p = subprocess.run([str(exe), "examples", "ex"], cwd=work, capture_output=True,
                       text=True, env=env)
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in (work / "ex").iterdir()) == sorted(SHIPPED)
    p = subprocess.run([str(exe), "robot", "check", "ex/my_robot.toml"], cwd=work,
                       capture_output=True, text=True, env=env)
    assert p.returncode == 0 and "desk-scara" in p.stdout, p.stderr
    p = subprocess.run([str(exe), "demo", "--out", "out2"], cwd=work, capture_output=True,
                       text=True, env={**env, "NUMBA_DEBUG_CACHE": "1"})
    assert p.returncode == 0, p.stderr[-3000:]
    assert "[cache] data loaded" in p.stdout and "[cache] data saved" not in p.stdout
    assert p.stderr == ""  # no terminal: no progress bar
    summary = (work / "out2" / "summary.txt").read_text()
    for case in ("paper-1", "paper-2", "paper-3"):
        assert re.search(rf"^{case} ", summary, re.M), summary
        assert (work / "out2" / case / "summary.json").is_file()
    json.loads((work / "out2" / "summary.json").read_text())


# --------------------------------------------------------------------------- Python versions


def _lower_bounds(python_version: str) -> list[str]:
    """The project's dependencies for that Python, each pinned at its lower bound."""
    from packaging.requirements import Requirement

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    pins = []
    for text in deps:
        req = Requirement(text)
        if req.marker is None or req.marker.evaluate({"python_version": python_version}):
            (low,) = [s.version for s in req.specifier if s.operator == ">="]
            pins.append(f"{req.name}=={low}")
    return pins


def _pythons() -> list[tuple[str, str]]:
    """(X.Y, interpreter) of every CPython 3.10 and newer found here (on the PATH or under
    pyenv's versions, which need not be on it), oldest first."""
    pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    found = {}
    for minor in range(10, 20):
        candidates = [shutil.which(f"python3.{minor}"),
                      *map(str, sorted(pyenv.glob(f"3.{minor}.*/bin/python3.{minor}")))]
        for exe in filter(None, candidates):
            p = subprocess.run([exe, "-c", "import sys; print(sys.version_info[:2])"],
                               capture_output=True, text=True, env=_clean_env())
            if p.returncode == 0 and p.stdout.strip() == f"(3, {minor})":
                found[f"3.{minor}"] = exe
                break
    return sorted(found.items(), key=lambda kv: int(kv[0].split(".")[1]))


def test_lower_bounds_follow_the_supported_range():
    assert _lower_bounds("3.10") == ["numpy==1.24", "scipy==1.10", "matplotlib==3.7",
                                     "numba==0.58", "tqdm==4.62", "tomli==2.0"]
    assert "numba==0.59" in _lower_bounds("3.12")
    assert _lower_bounds("3.13")[:4] == ["numpy==2.1", "scipy==1.14.1", "matplotlib==3.9.2",
                                         "numba==0.61"]


@pytest.mark.packaging
@pytest.mark.parametrize("end", ["oldest", "newest"])
def test_lower_bounds_resolve_to_wheels_on_the_oldest_and_newest_python(end, tmp_path):
    pythons = _pythons()
    if not pythons:
        pytest.skip("no python3.X interpreter on the PATH")
    version, exe = pythons[0] if end == "oldest" else pythons[-1]
    pins = _lower_bounds(version)
    report = tmp_path / "report.json"
    p = subprocess.run([exe, "-m", "pip", "install", "--dry-run", "--ignore-installed",
                        "--only-binary=:all:", "-q", "--report", str(report), *pins],
                       capture_output=True, text=True, env=_clean_env())
    if p.returncode != 0 and re.search(r"connection|network|resolve host", p.stderr, re.I):
        pytest.skip(f"no package index reachable: {p.stderr.strip().splitlines()[-1]}")
    assert p.returncode == 0, f"Python {version}: {p.stderr[-2000:]}"
    chosen = {item["metadata"]["name"].lower(): item["metadata"]["version"]
              for item in json.loads(report.read_text())["install"]}
    for pin in pins:
        name, low = pin.split("==")
        assert chosen[name].startswith(low), (version, name, chosen[name])
