"""`scarasim verify`: passes for the paper robot and an asymmetric one, fails on a wrong model
exactly in the rows that depend on what was changed, and reports missing engines."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

import pytest

from scarasim import cli, load_robot
from scarasim.engines import verify, verify_drives

pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

ASYM_TOML = (Path(__file__).parent / "data" / "asym.toml").read_text()

CASES = ("paper-1", "paper-2", "paper-3")
ROW_NAMES = (
    ["forward kinematics"] * 2 + ["inverse dynamics"] * 2 + ["forward dynamics"] * 2
    + ["passive motion 1 s"] + [f"closed loop {c}" for c in CASES]
    + [f"closed loop {c} step" for c in CASES] + ["dcmotor equations"]
    + [f"dcmotor {c}" for c in CASES])


@pytest.fixture(scope="module")
def paper_json():
    """`scarasim verify --json` for the paper robot: one full run shared by several tests."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = cli.main(["verify", "--json"])
    return status, json.loads(buf.getvalue())


@pytest.fixture(scope="module")
def asym_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("robots") / "asym.toml"
    path.write_text(ASYM_TOML)
    return path


def _by_key(rows):
    return {(r.name, r.engine): r for r in rows}


def test_paper_passes_every_check(paper_json):
    status, out = paper_json
    assert status == 0 and out["passed"] is True
    rows = out["checks"]
    assert [r["name"] for r in rows] == ROW_NAMES
    for r in rows:
        assert r["status"] == "pass", r
        assert 0.0 <= r["difference"] <= r["tolerance"], r
    # the algebraic rows reach machine precision, far inside their tolerances
    algebraic = [r for r in rows if r["unit"] in ("m", "relative")]
    assert len(algebraic) == 7 and max(r["difference"] for r in algebraic) < 1e-12


def test_asymmetric_robot_passes(asym_path):
    robot = load_robot(asym_path)
    rows = verify.run_checks(robot, seed=7)
    assert [r.name for r in rows] == ROW_NAMES
    failed = [r for r in rows if r.status != verify.PASS]
    assert not failed, verify.format_table(failed)
    assert verify.all_passed(rows)
    notes = " ".join(r.note for r in rows if r.name.startswith("dcmotor"))
    assert "KT = Ke = sqrt(KT Ke)" in notes  # drive 2 has KT != Ke


def _scale_mass(text, kind, body, factor):
    """The exported text with one body's mass multiplied by factor (and nothing else)."""
    root = ET.fromstring(text.split("?>", 1)[1] if text.startswith("<?xml") else text)
    if kind == "urdf":
        node = root.find(f"link[@name='{body}']/inertial/mass")
        node.set("value", repr(float(node.get("value")) * factor))
    else:
        node = root.find(f".//body[@name='{body}']/inertial")
        node.set("mass", repr(float(node.get("mass")) * factor))
    return ET.tostring(root, encoding="unicode")


def test_wrong_mass_in_the_mjcf_fails_exactly_the_mujoco_dynamics_rows():
    """Fore arm 10 % heavier in the MJCF only: every MuJoCo row that involves the masses fails;
    kinematics, Pinocchio and the dcmotor equations (no mass in them) still pass."""
    calls = []

    def tamper(kind, text):
        calls.append(kind)
        return _scale_mass(text, kind, "fore_arm", 1.1) if kind == "mjcf" else text

    rows = verify.run_checks(load_robot("paper"), tamper=tamper)
    assert "urdf" in calls and "mjcf" in calls
    failed = {(r.name, r.engine) for r in rows if r.status == verify.FAIL}
    expected = {(r.name, r.engine) for r in rows
                if r.engine.startswith("MuJoCo") and r.name not in (
                    "forward kinematics", "dcmotor equations")}
    assert failed == expected
    assert len(failed) == 2 + 1 + 6 + 3
    by = _by_key(rows)
    assert by[("forward kinematics", "MuJoCo (MJCF site 'tool')")].passed
    assert by[("inverse dynamics", "Pinocchio RNEA")].passed
    assert by[("dcmotor equations", "MuJoCo dcmotor")].passed
    # a 10 % mass error is far outside the algebraic tolerances: ~1e-2, not 1e-11
    assert by[("inverse dynamics", "MuJoCo mj_inverse")].difference > 1e-3
    assert not verify.all_passed(rows)


def test_wrong_mass_in_the_urdf_fails_only_pinocchio_dynamics():
    """Quill 10 % heavier in the URDF only.  Only the Pinocchio rows read the URDF, so the
    kinematic and dynamic groups are enough to see which rows it reaches."""
    rows = verify.run_checks(
        load_robot("paper"), groups=("fk", "inverse", "forward"),
        tamper=lambda kind, text: _scale_mass(text, kind, "quill", 1.1) if kind == "urdf"
        else text)
    status = {(r.name, r.engine): r.status for r in rows}
    assert status == {
        ("forward kinematics", "Pinocchio (URDF frame 'tool')"): "pass",
        ("forward kinematics", "MuJoCo (MJCF site 'tool')"): "pass",
        ("inverse dynamics", "Pinocchio RNEA"): "fail",
        ("inverse dynamics", "MuJoCo mj_inverse"): "pass",
        ("forward dynamics", "Pinocchio ABA"): "fail",
        ("forward dynamics", "MuJoCo mj_forward"): "pass",
    }


def test_wrong_rotor_inertia_and_tool_frame_are_caught():
    """The armature read from the URDF's transmissions, and the MJCF's tool frame, count."""
    def tamper(kind, text):
        if kind == "urdf":
            return text.replace("<rotorInertia>4.3e-06</rotorInertia>",
                                "<rotorInertia>4.4e-06</rotorInertia>", 1)
        return text.replace('<site name="tool" pos="0 0 0"', '<site name="tool" pos="0 0 1e-6"')

    rows = verify.run_checks(load_robot("paper"), groups=("fk", "inverse"), tamper=tamper)
    status = {(r.name, r.engine): r.status for r in rows}
    assert status[("forward kinematics", "MuJoCo (MJCF site 'tool')")] == "fail"
    assert status[("forward kinematics", "Pinocchio (URDF frame 'tool')")] == "pass"
    assert status[("inverse dynamics", "Pinocchio RNEA")] == "fail"
    assert status[("inverse dynamics", "MuJoCo mj_inverse")] == "pass"


def test_old_mujoco_skips_the_dcmotor_rows(monkeypatch):
    import mujoco

    monkeypatch.setattr(mujoco, "__version__", "3.5.0")
    rows = verify.run_checks(load_robot("paper"), groups=("fk", "dcmotor"))
    dc = [r for r in rows if r.name.startswith("dcmotor")]
    assert len(dc) == 4 and all(r.status == verify.SKIPPED for r in dc)
    assert "3.5.0" in dc[0].note and "3.12" in dc[0].note
    assert all(math.isnan(r.difference) for r in dc)
    assert verify.all_passed(rows) and "4 skipped" in verify.summary(rows)
    assert "| skipped |" in verify.format_table(rows)


def test_paper_case_outside_the_limits_is_a_note():
    narrow = load_robot("paper").with_values({"limits.theta1_deg": [-170.0, 170.0]})
    note = verify_drives._paper_reference(narrow, "paper-2", "quintic")
    assert isinstance(note, str) and "paper-2" in note and "theta1" in note
    assert not isinstance(verify_drives._paper_reference(narrow, "paper-1", "quintic"), str)


def test_bad_group_and_robot_without_controller():
    with pytest.raises(verify.ScarasimError, match="unknown check group"):
        verify.run_checks(load_robot("paper"), groups=("fk", "energy"))
    with pytest.raises(verify.ScarasimError, match=r"\[links\]"):
        verify.run_checks(load_robot("cobra600"))


def test_cli_exit_1_when_a_check_fails(monkeypatch, capsys):
    bad = verify.Check("inverse dynamics", "Pinocchio RNEA", 0.1, 1e-12, "relative", "fail",
                       "made up")
    good = verify.Check("forward kinematics", "MuJoCo", 1e-16, 1e-12, "m", "pass", "")
    monkeypatch.setattr(verify, "run_checks", lambda robot, seed=0: [good, bad])
    assert cli.main(["verify"]) == 1
    out = capsys.readouterr().out
    assert "| fail" in out and "1 passed, 1 failed" in out
    monkeypatch.setattr(verify, "run_checks", lambda robot, seed=0: [good])
    assert cli.main(["verify"]) == 0


def test_cli_missing_engine_says_what_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now raises ImportError
    assert cli.main(["verify"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'scarasim[engines]'" in err and "MuJoCo" in err
    assert "Traceback" not in err


def test_cli_user_errors(tmp_path, capsys):
    assert cli.main(["verify", "--robot", str(tmp_path / "missing.toml")]) == 2
    assert cli.main(["verify", "--robot", "cobra600"]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "[links]" in err
    with pytest.raises(SystemExit) as exc:
        cli.main(["verify", "--seed", "x"])
    assert exc.value.code == 2


def test_table_format():
    rows = [verify.Check("a", "E", 1.5e-16, 1e-12, "m", "pass", "first"),
            verify.Check("b", "F", math.nan, math.nan, "", "skipped", "second")]
    text = verify.format_table(rows)
    lines = text.splitlines()
    assert lines[0].startswith("| check") and "1.5e-16" in lines[2] and "| -" in lines[3]
    assert "[1] first" in text and "[2] second" in text
