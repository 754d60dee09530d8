"""The layout's rules, read from the source: layers import downward only, no cycles, small files.

Every import is read, those inside functions too (a lazy import is still a dependency).  The
layers, lowest first, and what each may import are written in each folder's ``__init__.py``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "scarasim"

# Lowest first.  A module may import its own layer and any lower one; siblings (same rank,
# different folder) may not import each other.
LAYERS = {"common": 0, "model": 1, "motion": 2, "sim": 3, "jobs": 4, "engines": 4, "views": 5,
          "cli": 6}
NO_PLOTTING = ("common", "model", "motion", "sim", "jobs", "engines")
PLOTTING_PACKAGES = ("matplotlib", "PIL")
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Absolute names of every module this file imports (scarasim's resolved, others as is)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.add(mod)
            # `from . import kinematics` names a module, not an attribute
            for alias in node.names:
                candidate = f"{mod}.{alias.name}"
                if _exists(candidate):
                    found.add(candidate)
    return found


def _exists(module: str) -> bool:
    if not module.startswith("scarasim"):
        return False
    rel = Path(*module.split(".")[1:])
    return (SRC / rel).with_suffix(".py").is_file() or (SRC / rel / "__init__.py").is_file()


def _graph() -> dict[str, set[str]]:
    graph = {}
    for path in sorted(SRC.rglob("*.py")):
        graph[_module_name(path)] = {m for m in _imports(path) if _exists(m)}
    return graph


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def test_every_module_is_in_a_layer():
    outside = [m for m in _graph()
               if m not in ("scarasim", "scarasim.__main__") and _layer(m) is None]
    assert outside == [], f"modules outside the layer folders: {outside}"


def test_layers_import_downward_only():
    bad = []
    for mod, deps in _graph().items():
        src_layer = _layer(mod)
        if src_layer is None:  # the package's front door re-exports the public API
            continue
        for dep in deps:
            dst_layer = _layer(dep)
            if dst_layer is None or dst_layer == src_layer:
                continue
            if LAYERS[dst_layer] >= LAYERS[src_layer]:
                bad.append(f"{mod} -> {dep}")
    assert bad == [], "imports against the layers:\n" + "\n".join(sorted(bad))


def test_layers_never_import_the_front_door():
    """scarasim/__init__ re-exports from the layers; a layer importing it would hide an upward
    dependency behind a name that has no layer."""
    bad = [m for m, deps in _graph().items() if _layer(m) is not None and "scarasim" in deps]
    assert bad == [], f"modules importing the package root: {bad}"


def test_lower_layers_never_import_plotting():
    bad = []
    for path in SRC.rglob("*.py"):
        mod = _module_name(path)
        if _layer(mod) in NO_PLOTTING:
            bad += [f"{mod} -> {m}" for m in _imports(path)
                    if m.split(".")[0] in PLOTTING_PACKAGES]
    assert bad == [], "\n".join(sorted(bad))


def test_no_import_cycles():
    graph = {m: {d for d in deps if d != m and not m.startswith(d + ".")}
             for m, deps in _graph().items()}
    # a package importing its own submodule (re-export) is no cycle of design
    cycles, state = [], {}

    def visit(node, stack):
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                cycles.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert cycles == [], "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_compiled_code_lives_only_in_the_layers_its_cache_stamp_covers():
    """common.jit stamps a cached kernel by the sources of its layer and the lower ones
    (KERNEL_LAYERS); a kernel, or numba itself, in another layer would escape that stamp."""
    from scarasim.common.jit import KERNEL_LAYERS

    assert all(LAYERS[a] <= LAYERS[b] for a, b in zip(KERNEL_LAYERS, KERNEL_LAYERS[1:]))
    decorators = {"jit", "jit_inline", "jit_parallel", "jit_exact", "jit_exact_inline",
                  "jit_borrowing", "jit_counting", "prange"}
    bad = []
    for path in SRC.rglob("*.py"):
        mod = _module_name(path)
        if _layer(mod) in KERNEL_LAYERS or mod == "scarasim.cli.warmup":  # (warmup loads them)
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").endswith("jit"):
                bad += [f"{mod}: {a.name}" for a in node.names if a.name in decorators]
            if isinstance(node, ast.ImportFrom) and (node.module or "").endswith("common"):
                bad += [f"{mod}: the jit module" for a in node.names if a.name == "jit"]
        bad += [f"{mod} -> numba" for m in _imports(path) if m.split(".")[0] == "numba"]
    assert bad == [], "compiled code outside KERNEL_LAYERS:\n" + "\n".join(sorted(bad))


def test_files_small_enough_to_read():
    big = [(str(p.relative_to(SRC)), n) for p in SRC.rglob("*.py")
           if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES]
    assert big == [], f"modules over {MAX_LINES} lines: {big}"


@pytest.mark.parametrize("folder", sorted(LAYERS))
def test_each_folder_states_its_rule(folder):
    doc = ast.get_docstring(ast.parse((SRC / folder / "__init__.py").read_text()))
    assert doc and "Rule:" in doc, f"{folder}/__init__.py has no 'Rule:' in its docstring"


def test_rules_catch_a_violation(tmp_path, monkeypatch):
    """The import reader sees a lazy upward import (the test can fail)."""
    fake = tmp_path / "scarasim" / "model"
    fake.mkdir(parents=True)
    f = fake / "x.py"
    f.write_text("def g():\n    from ..views import plotting\n    import matplotlib.pyplot\n")
    monkeypatch.setattr(sys.modules[__name__], "SRC", tmp_path / "scarasim")
    assert "scarasim.views.plotting" not in _imports(f)  # no such file under the fake tree
    assert "scarasim.views" in _imports(f) and "matplotlib.pyplot" in _imports(f)
