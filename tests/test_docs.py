"""The documentation site: its generated reference pages, the notebooks' pages, the strict build.

The notebooks themselves are executed by nbmake (``pytest --nbmake docs/tutorials``, part of
``make test``); here: that they are stored without outputs and that the site shows them.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from scarasim.cli.main import COMMAND_MODULES, build_parser
from scarasim.common import schema as sc
from scarasim.model.robot_file import ROBOT_FILE

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS))  # the generators are plain modules beside the pages

import gen_cli  # noqa: E402
import gen_notebooks  # noqa: E402
import gen_schema  # noqa: E402

NOTEBOOKS = sorted((DOCS / "tutorials").glob("*.ipynb"))
BUILD_TIME_LIMIT_S = 120  # generous: the build takes about 5 s here


# --------------------------------------------------------------------------- key tables


def test_robot_table_rows_carry_unit_default_bounds_and_usual_range():
    md = gen_schema.schema_markdown("robot")
    # values as written in model/robot_file.py
    assert ("| `L1` | number | m | **required** | [0.0001, 100] | 0.01 .. 3 | "
            "main arm length, joint 1 to joint 2 |") in md
    assert "| `d1` | number | m | `0` | [-100, 100] | -3 .. 3 | " in md
    assert "| `Vs` | number | V | **required** | [0.001, 10000] | 3 .. 1000 | supply voltage |" in md
    assert "| `efficiency` | number |  | **required** | > 0, <= 1 | 0.3 .. 1 | " in md
    assert ("| `kb` | 3 numbers | 1/s | `[10, 10, 10]` | each [0, 1e+07] | 0 .. 10000 | "
            "back-calculation gains (one per driven joint) |") in md
    assert ("| `type` | string |  | `\"pd\"` | `pd`, `pid`, `cascade`, `computed-torque` |  | "
            "pd (the paper's), pid, cascade or computed-torque |") in md
    assert "| `d3` | [min, max] | m | **required** | min < max, within ±100 | -1 .. 2 | " in md


def test_robot_tables_have_one_row_per_key_and_share_the_drive_table():
    md = gen_schema.schema_markdown("robot")
    headings = re.findall(r"^### (.+)$", md, re.MULTILINE)
    assert headings == ["`top level`", "`[geometry]`", "`[limits]`", "`[links]`",
                        "`[links.main_arm]`", "`[links.fore_arm]`", "`[links.quill]`",
                        "`[drives]`", "`[drives.1]`, `[drives.2]`, `[drives.3]`",
                        "`[drives.4]`", "`[controller]`", "`[spline]`", "`[payload]`",
                        "`[datasheet]`"]
    # 3 top-level + 4 geometry + 9 limits + 3 + 3 + 2 links + 12 drive + 8 controller keys,
    # + 12 of the sampled controllers (model/controller_file.py), and the plant options of
    # issue #13: 10 per drive, [drives.4] (22 + 3 gains), [spline] 2, [payload] 4; the
    # [datasheet] figures of issue #14: 3
    assert len(re.findall(r"^\| `", md, re.MULTILINE)) == 44 + 12 + 10 + 25 + 2 + 4 + 3
    leaves = [k for sec in (ROBOT_FILE, *(f for f in ROBOT_FILE.fields.values()
                                          if isinstance(f, sc.Table)))
              for k, f in sec.fields.items() if not isinstance(f, sc.Table)]
    assert all(f"| `{k}` |" in md for k in leaves)
    assert "Exactly one of `gear_ratio`, `worm_wheel_diameter`." in md


def test_bounds_read_as_written():
    row = gen_schema.key_row
    assert row("a", sc.Number("m", "x", positive=True)) == "| `a` | number | m | **required** | > 0 |  | x |"
    assert "| `b` | number |  | `0.5` | [0, 1] |" in row("b", sc.Number(default=0.5, minimum=0.0,
                                                                     maximum=1.0))
    assert "| <= 3 |" in row("c", sc.Number(maximum=3.0))
    assert "| 2 numbers | m | optional | each > 0 |" in row("d", sc.Vector(2, "m", default=None,
                                                                        positive=True))
    assert "| integer |  | `1` | >= 1 |" in row("e", sc.Integer(default=1, minimum=1))
    assert "a \\| b" in row("f", sc.String("a | b"))  # a pipe would split the cell


def test_job_and_study_tables_include_array_tables():
    job, study = gen_schema.schema_markdown("job"), gen_schema.schema_markdown("study")
    assert "### `[[holes]]`" in job
    assert "| `feed` | number | m/s | **required** | [1e-05, 1] |" in job
    assert "### `[[parameter]]`" in study
    assert "Exactly one of `values`, `range`." in study
    assert "| `method` | string |  | `\"grid\"` | `grid`, `list`, `random` |" in study


# --------------------------------------------------------------------------- CLI reference


def test_cli_reference_has_every_command_with_its_help():
    md = gen_cli.cli_markdown()
    top = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)][0]
    n = len(COMMAND_MODULES)
    assert len(top.choices) == n and n >= 18 and "examples" in top.choices
    for name in ("robot", "robot show", "robot check", "plan joint", "plan line", "plan arc",
                 *top.choices):
        assert f"`scarasim {name}` {{ #scarasim-{name.replace(' ', '-')} }}" in md, name
    assert "usage: scarasim robot check [-h] FILE" in md
    assert "--max-steps" in md  # an option of `simulate`, deep in its help
    blocks = re.findall(r"```text\n(.*?)```", md, re.DOTALL)
    assert len(blocks) == 1 + n + 2 + 3  # top level, commands, robot's and plan's subcommands
    assert max(len(line) for b in blocks for line in b.splitlines()) <= gen_cli.WIDTH


# --------------------------------------------------------------------------- notebooks


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebooks_are_stored_without_outputs(path):
    nb = json.loads(path.read_text(encoding="utf-8"))
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code and all(c["outputs"] == [] and c["execution_count"] is None for c in code)


def test_four_tutorials():
    assert [p.name for p in NOTEBOOKS] == ["01_paper_cases.ipynb", "02_robot_file.ipynb",
                                           "03_drilling_job.ipynb", "04_dask_study.ipynb"]


def test_notebook_page_keeps_cells_in_order_with_a_download_link(tmp_path):
    nb = {"cells": [{"cell_type": "markdown", "source": ["# Title\n", "text"]},
                    {"cell_type": "code", "source": "x = 1\n", "outputs": []},
                    {"cell_type": "raw", "source": "ignored"},
                    {"cell_type": "markdown", "source": "end"}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path = tmp_path / "demo.ipynb"
    path.write_text(json.dumps(nb), encoding="utf-8")
    parts = gen_notebooks.notebook_markdown(path).split("\n\n")
    assert parts[0] == "# Title\ntext"
    assert parts[1].startswith('!!! note "Run it yourself"') and "[`demo.ipynb`](demo.ipynb)" in parts[1]
    assert parts[2:] == ["```python\nx = 1\n```", "end\n"]


# --------------------------------------------------------------------------- docstrings


def test_free_standing_example_gets_an_examples_heading():
    pytest.importorskip("griffe", reason="griffe comes with mkdocstrings: pip install -e '.[docs]'")
    import griffe_docstrings

    text = "Do it.\n\nParameters\n----------\nx : int\n\n>>> f(1)\n2"
    assert griffe_docstrings.readable(text) == (
        "Do it.\n\nParameters\n----------\nx : int\n\nExamples\n--------\n>>> f(1)\n2")
    with_heading = "Do it.\n\nExamples\n--------\n>>> f(1)\n2"
    assert griffe_docstrings.readable(with_heading) == with_heading
    assert griffe_docstrings.readable("See :func:`scarasim.simulate`.") == "See `scarasim.simulate`."


# --------------------------------------------------------------------------- the site


def _mkdocs_missing() -> bool:
    return importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec(
        "mkdocstrings_handlers") is None


@pytest.mark.skipif(_mkdocs_missing(), reason="mkdocs is not installed: pip install -e '.[docs]' "
                                               "(the test extra installs it too)")
def test_site_builds_strictly_and_offline(tmp_path):
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet",
                           "--site-dir", str(site)], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=BUILD_TIME_LIMIT_S)
    assert proc.returncode == 0, proc.stderr[-3000:]
    pages = {p.relative_to(site).as_posix(): p.read_text(encoding="utf-8")
             for p in site.rglob("*.html")}
    for page in ("robot-files.html", "drilling-jobs.html", "studies.html", "cli.html",
                 "model.html", "architecture.html", "api/simulation.html",
                 *(f"tutorials/{p.stem}.html" for p in NOTEBOOKS)):
        assert page in pages, page
    assert all((site / "tutorials" / p.name).is_file() for p in NOTEBOOKS)  # the downloads
    assert "<code>worm_wheel_diameter</code>" in pages["robot-files.html"]
    assert "usage: scarasim plan arc" in pages["cli.html"]
    assert 'id="scarasim.sim.batch.simulate_batch"' in pages["api/simulation.html"]
    assert 'id="scarasim.model.robot.load_robot"' in pages["api/robot.html"]
    # nothing is loaded from outside the site: no remote script, style sheet, font or import
    remote = re.compile(r"""(?:src|href)=["']https?://|@import|url\(["']?https?://"""
                        r"""|from\s+["']https?://""")
    loaded = {name: remote.findall(re.sub(r'<a [^>]*href="https?://[^"]*"', "", html))
              for name, html in pages.items()}
    assert not {n: hits for n, hits in loaded.items() if hits}
