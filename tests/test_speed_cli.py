"""Import only what a command uses (issue 15): the command module named on the command line
alone, no numba or matplotlib for `--help`, `fk`, `ik`, and a sweep's dry run without numba,
matplotlib, pandas or dask (and without a probe simulation)."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import scarasim
from scarasim.cli._common import _Parser
from scarasim.jobs.sweep import study as study_module

cli_main = importlib.import_module("scarasim.cli.main")  # scarasim.cli.main is also a function

STUDY = Path(scarasim.__file__).parent / "examples" / "study.toml"
HEAVY = ("numba", "matplotlib", "pandas", "dask", "pyarrow", "scipy")
PROBE = """
import json, sys
from scarasim.cli.main import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:  # --help
    code = exc.code
print(json.dumps([code, sorted(m for m in sys.modules if m.split('.')[0] in %r
                               or m.startswith('scarasim.cli.'))]), file=sys.stderr)
""" % (HEAVY,)


def _loaded(*args) -> tuple[int, list[str]]:
    p = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True,
                       timeout=300)
    code, modules = json.loads(p.stderr.strip().splitlines()[-1])
    return code, modules


def test_command_of_names_every_registered_command():
    registered = {}
    for module in cli_main.COMMAND_MODULES:
        sub = _Parser(prog="x").add_subparsers(dest="command", parser_class=_Parser)
        __import__(f"scarasim.cli.{module}", fromlist=["register"]).register(sub)
        registered.update(dict.fromkeys(sub.choices, module))
    assert cli_main.COMMAND_OF == registered


@pytest.mark.parametrize("args", [["fk", "0.3", "0.5", "0.01", "0.2"],
                                  ["ik", "0.25", "0.15", "-0.01", "0", "--json"]])
def test_fk_and_ik_load_their_module_only(args):
    code, modules = _loaded(*args)
    assert code == 0
    heavy = [m for m in modules if not m.startswith("scarasim.")]
    assert heavy == [], heavy
    assert [m for m in modules if m.startswith("scarasim.cli.")] == sorted([
        "scarasim.cli._common", "scarasim.cli.main", f"scarasim.cli.{args[0]}"])


def test_help_lists_every_command_without_heavy_imports():
    code, modules = _loaded("--help")
    assert code == 0
    assert not [m for m in modules if not m.startswith("scarasim.")]
    assert {f"scarasim.cli.{m}" for m in cli_main.COMMAND_MODULES} <= set(modules)


def test_sweep_dry_run_needs_no_numba_matplotlib_pandas_dask():
    code, modules = _loaded("sweep", str(STUDY), "--dry-run")
    assert code == 0
    assert not [m for m in modules if m.split(".")[0] in
                ("numba", "matplotlib", "pandas", "dask", "pyarrow")], modules


def test_an_unknown_command_still_lists_them_all(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main.main(["fkk"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'fkk'" in err and "'sweep-plot'" in err and "'warmup'" in err


def test_the_written_out_catalog_is_a_real_summary_s():
    """CLOSED_LOOP_CATALOG (a dry run needs no probe simulation) against simulate()'s summary."""
    from scarasim.motion import scenarios
    from scarasim.sim import checks, simulation

    paper = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(paper, "paper-1", t_move=0.005, t_end=0.01)
    summary = simulation.simulate(paper, ref, dt_out=1e-3).summary
    assert study_module.summary_catalog(summary) == study_module.CLOSED_LOOP_CATALOG
    assert study_module.MAX_OUTPUT_SAMPLES == checks.MAX_SAMPLES


def test_schema_job_needs_no_numba():
    """The job schema lives in jobs/drilling/job_file.py; reading it must not load the
    compiled ordering (jobs/drilling/ordering.py)."""
    code, modules = _loaded("schema", "job")
    assert code == 0
    assert not [m for m in modules if m.split(".")[0] in ("numba", "matplotlib")], modules


def test_simulate_loads_no_scipy_linalg_pandas_or_sweep_stack(tmp_path):
    """A closed-loop run needs numba, not scipy.linalg: numba's BLAS probe finds
    scipy.linalg.cython_blas loaded alone (common/jit.py), the 0.2 s package stays out."""
    code, modules = _loaded("simulate", "paper-1", "--t-move", "0.01", "--t-end", "0.02",
                            "--out", str(tmp_path / "r"), "--no-figures")
    assert code == 0
    assert "numba" in modules and "scipy.linalg.cython_blas" in modules
    roots = {m.split(".")[0] for m in modules}
    assert roots.isdisjoint({"matplotlib", "pandas", "dask", "pyarrow"}), roots
    scipy_linalg = [m for m in modules if m.startswith("scipy.linalg")]
    assert scipy_linalg == ["scipy.linalg.cython_blas"], scipy_linalg


def test_scipy_linalg_still_imports_whole_after_the_blas_preload():
    """After jit's preload, scipy.linalg is the real package and numba's BLAS works."""
    probe = """
import sys
import scarasim.common.jit
assert "scipy.linalg" not in sys.modules
import json, numpy as np, numba, scipy.linalg
from scipy.linalg import cython_blas
assert cython_blas is sys.modules["scipy.linalg.cython_blas"]
a = np.array([[4.0, 1.0], [2.0, 3.0]])
dot = numba.njit(cache=False)(lambda m: np.dot(m, m))
print(json.dumps([scipy.linalg.solve(a, [1.0, 2.0]).tolist(), dot(a).tolist()]))
"""
    p = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    # hand values: solve [[4, 1], [2, 3]] x = [1, 2] -> x = [0.1, 0.6]; a @ a
    x, aa = json.loads(p.stdout)
    assert x == pytest.approx([0.1, 0.6], abs=1e-15)
    assert aa == [[18.0, 7.0], [14.0, 11.0]]


@pytest.mark.parametrize("config_file", [False, True])
def test_numba_loads_without_yaml_unless_its_config_file_is_there(tmp_path, config_file):
    """common.jit holds PyYAML out of numba's import (numba's config imports it only to read
    .numba_config.yaml): yaml stays unloaded and imports afterwards; with that file in the
    working folder numba reads it as before (opt: 1 sets numba.config.OPT), and one written
    later is read at numba's next reload of its config, without a warning."""
    pytest.importorskip("yaml")
    if config_file:
        (tmp_path / ".numba_config.yaml").write_text("opt: '1'\n")
    probe = """
import json, sys, warnings
import scarasim.common.jit
import numba
loaded = "yaml" in sys.modules
opt = int(numba.config.OPT)
with open(".numba_config.yaml", "w") as f:  # written later: read at numba's next reload
    f.write("opt: '2'\\n")
with warnings.catch_warnings():
    warnings.simplefilter("error")
    numba.core.config.reload_config()
import yaml
print(json.dumps([loaded, opt, int(numba.config.OPT), yaml.safe_load("a: 1")]))
"""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_OPT"}
    p = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       timeout=300, cwd=tmp_path, env=env)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout) == [config_file, 1 if config_file else 3, 2, {"a": 1}]


def test_the_program_ends_with_its_status_and_all_its_output(tmp_path):
    """`python -m scarasim` ends the process itself (no interpreter teardown): the exit status,
    the whole output through a pipe and a user error's one line still come out."""
    run = [sys.executable, "-m", "scarasim"]
    ok = subprocess.run(run + ["simulate", "paper-1", "--t-move", "0.01", "--t-end", "0.02",
                               "--out", str(tmp_path / "r"), "--no-figures", "--json"],
                        capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    written = json.loads((tmp_path / "r" / "summary.json").read_text())["closed_loop"]
    assert json.loads(ok.stdout) == written  # the printed summary whole
    bad = subprocess.run(run + ["simulate", "paper-9", "--out", str(tmp_path / "s")],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "scarasim simulate: error: unknown case 'paper-9'; allowed: paper-1, paper-2, paper-3"]
    assert not (tmp_path / "s").exists()


def test_main_with_arguments_returns_to_its_caller(capsys):
    assert cli_main.main(["fk", "0", "0", "0", "0"]) == 0
    assert "x = 0.4 m" in capsys.readouterr().out


def test_warmup_byte_compiles_the_package_even_where_python_would_not(tmp_path, monkeypatch):
    """With PYTHONDONTWRITEBYTECODE set an editable install never gets .pyc files: warmup
    writes them (each command then skips compiling scarasim's modules); a read-only folder
    is no error."""
    import importlib.util
    import stat

    from scarasim.cli.warmup import byte_compile

    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    for name in ("__init__.py", "sub/__init__.py", "sub/mod.py"):
        (package / name).write_text("X = 1\n")
    assert byte_compile(package)
    for name in ("__init__.py", "sub/__init__.py", "sub/mod.py"):
        assert Path(importlib.util.cache_from_source(str(package / name))).is_file(), name
    frozen = tmp_path / "frozen"
    frozen.mkdir()
    (frozen / "m.py").write_text("X = 1\n")
    frozen.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        if os.geteuid() != 0:  # (root writes anyway)
            assert byte_compile(frozen) is False
    finally:
        frozen.chmod(stat.S_IRWXU)
