"""The first run after a plain ``pip install .`` (issue 15: <= 3 s of compilation before the
first result), measured on the whole path, once each (a first run happens once):

1. the source tree copied without any compiled kernels (a fresh clone: nothing to borrow);
2. ``pip install .`` of the copy into a fresh venv: the build backend compiles the kernels into
   the wheel (build_backend/scarasim_build.py); the install's wall time;
3. in that venv, the first ``scarasim simulate paper-3 --no-figures --out D``, then the first
   ``scarasim demo --out D`` and ``scarasim drill drill_job.toml --out D``: the seconds numba
   spends compiling scarasim's kernels (its "numba:compile" events, outermost only), the
   command's wall and CPU time;
4. the peer, with ``--peer``: the same with ``SCARASIM_PRECOMPILE=0`` (the plain wheel, what
   ``pip install .`` gave before): its install and its first run, which compiles instead.

    python benchmarks/bench_first_install.py [--peer]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import machine_line

ROOT = Path(__file__).resolve().parents[1]
# the command run as `scarasim` runs it, with numba's compile events of scarasim's kernels timed
PROBE = """
import json, sys, time
from numba.core import event

class Compiles(event.Listener):
    depth, seconds, count = 0, 0.0, 0
    def on_start(self, ev):
        if self.depth == 0:
            self.t0 = time.perf_counter()
        self.depth += 1
    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            self.seconds += time.perf_counter() - self.t0
            self.count += 1

compiles = Compiles()
event.register("numba:compile", compiles)
from scarasim.cli.main import main
t0, c0 = time.perf_counter(), time.process_time()
code = main(sys.argv[2:])
report = {"code": code, "compile_s": compiles.seconds, "compiles": compiles.count,
          "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}
open(sys.argv[1], "w").write(json.dumps(report))
"""


def _clean_env(**extra) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME", "NUMBA_CACHE_DIR")}
    return {**env, **extra}


def fresh_clone(into: Path) -> Path:
    """The tree's tracked files (git ls-files), no kernels, no build folders."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        source, target = ROOT / name, into / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_symlink():
            os.symlink(os.readlink(source), target)
        elif source.is_file():
            shutil.copy2(source, target)
    return into


def install(tree: Path, venv: Path, **env) -> float:
    """pip install TREE into a fresh venv; the install's wall time."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"),
                        "install", "-q", str(tree)], capture_output=True, text=True,
                       env=_clean_env(**env))
    if p.returncode != 0:
        sys.exit(f"pip install failed:\n{p.stderr[-3000:]}")
    return time.perf_counter() - t0


def first_run(venv: Path, work: Path, *args: str) -> dict:
    report = work / "report.json"
    p = subprocess.run([str(venv / "bin" / "python"), "-c", PROBE, str(report), *args],
                       cwd=work, capture_output=True, text=True, env=_clean_env())
    if p.returncode != 0:
        sys.exit(f"{' '.join(args)} failed:\n{p.stderr[-3000:]}")
    return json.loads(report.read_text())


def measure(label: str, tree: Path, tmp: Path, **env) -> dict:
    venv, work = tmp / f"venv-{label}", tmp / f"work-{label}"
    work.mkdir()
    installed = install(tree, venv, **env)
    print(f"{label}: pip install . {installed:.1f} s", flush=True)
    runs = {"install_s": installed}
    for name, args in (("simulate", ["paper-3", "--no-figures", "--out", "s"]),
                       ("demo", ["--out", "d"]), ("examples", ["ex"]),
                       ("drill", ["ex/drill_job.toml", "--out", "dr"])):
        runs[name] = run = first_run(venv, work, name, *args)
        print(f"  first {name:>8}: compiling {run['compile_s']:7.2f} s ({run['compiles']} "
              f"kernels), wall {run['wall_s']:7.2f} s, CPU {run['cpu_s']:7.2f} s", flush=True)
    shutil.rmtree(venv, ignore_errors=True)  # ~0.5 GB each
    return runs


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--peer", action="store_true",
                        help="also the plain wheel (SCARASIM_PRECOMPILE=0): the first run compiles")
    args = parser.parse_args()
    print(machine_line())
    with tempfile.TemporaryDirectory(prefix="scarasim-first-install-") as tmp:
        tmp = Path(tmp)
        tree = fresh_clone(tmp / "clone")
        ours = measure("kernels in the wheel", tree, tmp)
        peer = measure("plain wheel (before)", tree, tmp, SCARASIM_PRECOMPILE="0") \
            if args.peer else None
    print(machine_line())
    first = ours["simulate"]["compile_s"]
    verdict = "met" if first <= 3.0 else "NOT met"
    print(f"target: first `scarasim simulate paper-3` after `pip install .` compiles {first:.2f} s "
          f"(<= 3 s: {verdict})")
    if peer:
        ratio = peer["simulate"]["wall_s"] / ours["simulate"]["wall_s"]
        extra = ours["install_s"] - peer["install_s"]
        print(f"first simulate wall: plain wheel / kernels in the wheel = {ratio:.1f}x; "
              f"pip install . takes {extra:+.1f} s for it")
    return 0 if first <= 3.0 else 1


if __name__ == "__main__":
    sys.exit(main())
