"""`scarasim verify --fmu`: the FMU's rows pass for the paper robot and an asymmetric one, fail
when the FMU's C is wrong, and are skipped (with what to install) without FMPy or a compiler."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

from scarasim import cli, load_robot
from scarasim.engines import fmu, verify

pytest.importorskip("fmpy")
needs_cc = pytest.mark.skipif(not (shutil.which("cc") or shutil.which("gcc")),
                              reason="no C compiler")
ASYM = Path(__file__).parent / "data" / "asym.toml"
NAMES = (["FMU modelDescription", "FMU right-hand side"]
         + [f"FMU paper-{k}" for k in (1, 2, 3)] + [f"FMU paper-{k} step" for k in (1, 2, 3)]
         + [f"FMU paper-{k}" for k in (1, 2, 3)])


@needs_cc
@pytest.mark.parametrize("robot", ["paper", str(ASYM)])
def test_fmu_rows_pass(robot):
    rows = verify.run_checks(load_robot(robot), groups=("fmu",))
    assert [r.name for r in rows] == NAMES
    assert all(r.status == verify.PASS for r in rows), verify.format_table(rows)
    assert rows[1].difference < 1e-12 and rows[2].difference < 1e-6


@needs_cc
def test_a_wrong_c_model_fails_the_rows(tmp_path, monkeypatch):
    """The Coriolis term 2 h w1 w2 written as 2.2 h w1 w2 in the C: the right-hand side row and
    most paper-case rows fail (those whose arms turn together); validation (the XML) still
    passes."""
    wrong = tmp_path / "fmu_c"
    shutil.copytree(fmu.C_DIR, wrong)
    src = (wrong / "scara_loop.c").read_text()
    assert src.count("2.0 * h * w1 * w2") == 1
    (wrong / "scara_loop.c").write_text(src.replace("2.0 * h * w1 * w2", "2.2 * h * w1 * w2"))
    monkeypatch.setattr(fmu, "C_DIR", wrong)
    rows = verify.run_checks(load_robot("paper"), groups=("fmu",))
    status = {(r.name, r.engine): r.status for r in rows}
    assert status[("FMU modelDescription", "FMPy validate_fmu")] == verify.PASS
    failed = [r for r in rows if r.status == verify.FAIL]
    assert rows[1] in failed and len(failed) >= 5, verify.format_table(rows)


def test_without_fmpy_the_rows_are_skipped(monkeypatch):
    monkeypatch.setitem(sys.modules, "fmpy", None)
    rows = verify.run_checks(load_robot("paper"), groups=("fmu",))
    assert len(rows) == 1 and rows[0].status == verify.SKIPPED
    assert "pip install 'scarasim[fmu]'" in rows[0].note
    assert verify.all_passed(rows)


def test_without_a_compiler_the_rows_are_skipped(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    rows = verify.run_checks(load_robot("paper"), groups=("fmu",))
    assert len(rows) == 1 and rows[0].status == verify.SKIPPED and "gcc" in rows[0].note


def test_default_groups_leave_the_fmu_out():
    assert "fmu" in verify.GROUPS and "fmu" not in verify.DEFAULT_GROUPS


def test_cli_verify_fmu_adds_the_rows(monkeypatch, capsys):
    seen = {}

    def fake(robot, seed=0, groups=None):
        seen["groups"] = groups
        return [verify.Check("FMU modelDescription", "FMPy validate_fmu", 0.0, 0.0, "problems",
                             verify.PASS, "")]

    monkeypatch.setattr(verify, "run_checks", fake)
    assert cli.main(["verify", "--fmu", "--quiet"]) == 0
    assert seen["groups"] == verify.GROUPS and "FMU modelDescription" in capsys.readouterr().out
