"""The command line (issue 2): fk, ik, robot show/check, workspace; exit status and one-line
errors.  Most tests call ``scarasim.cli.main`` in-process; a few run the installed console
script in a subprocess, where a traceback would really reach the user's terminal.
"""

from __future__ import annotations

import json
import math
import re
import subprocess

import numpy as np
import pytest

from scarasim import cli
from scarasim.model.robot import PRESET_DIR

DEG = math.pi / 180.0

GOOD_TOML = """\
name = "mini"
[geometry]
L1 = 0.25
L2 = 0.15
[limits]
theta1_deg = [-175.0, 175.0]
theta2_deg = [-150.0, 150.0]
d3 = [0.0, 0.075]
theta4_deg = [-360.0, 360.0]
"""
BAD_TOML = GOOD_TOML.replace("L2 = 0.15", "L2 = -0.15")


def run(argv, capsys):
    """cli.main in-process: (exit status, stdout, stderr).  argparse errors exit via SystemExit."""
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    out, err = capsys.readouterr()
    return code, out, err


def run_exe(exe, argv, cwd):
    """The installed console script in a subprocess: (exit status, stdout, stderr)."""
    proc = subprocess.run([str(exe), *map(str, argv)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


def assert_one_line_error(code, out, err):
    assert code == 2, (code, out, err)
    assert "Traceback" not in err and "Traceback" not in out
    assert err.endswith("\n")
    assert len(err.splitlines()) == 1, err
    assert "error" in err


def parse_fk_text(out):
    vals = dict(re.findall(r"^(x|y|z|phi) = (\S+) ", out, flags=re.M))
    rows = re.findall(r"^\s*\[(.*)\]\s*$", out, flags=re.M)
    T = np.array([[float(v) for v in row.split()] for row in rows])
    return {k: float(v) for k, v in vals.items()}, T


@pytest.fixture
def good_file(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(GOOD_TOML, encoding="utf-8")
    return path


@pytest.fixture
def bad_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD_TOML, encoding="utf-8")
    return path


# =========================================================================== fk


def test_fk_text(capsys, paper):
    q = [0.3, 0.5, 0.01, 0.2]
    code, out, err = run(["fk", *q], capsys)
    assert code == 0 and err == ""
    vals, T = parse_fk_text(out)
    expected = paper.fk(q)
    assert vals["x"] == pytest.approx(expected[0, 3], abs=1e-9)
    assert vals["y"] == pytest.approx(expected[1, 3], abs=1e-9)
    assert vals["z"] == pytest.approx(-0.01, abs=1e-12)
    assert vals["phi"] == pytest.approx(0.3 + 0.5 + 0.2, abs=1e-12)
    assert "phi = 1 rad" in out
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T, expected, atol=1e-9)


def test_fk_json(capsys, paper):
    q = [0.3, 0.5, 0.01, 0.2]
    code, out, _ = run(["fk", *q, "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"x", "y", "z", "phi", "T", "within_limits"} and data["within_limits"]
    T = paper.fk(q)
    assert (data["x"], data["y"], data["z"]) == pytest.approx((T[0, 3], T[1, 3], T[2, 3]), abs=1e-15)
    assert data["phi"] == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(data["T"], T, atol=1e-15)


def test_fk_deg_by_hand(capsys):
    # theta1 = 30 deg, theta2 = 45 deg, d3 = 0.01, theta4 = -15 deg (paper robot)
    # x = 0.25 cos30 + 0.15 cos75 = 0.2165063509 + 0.0388228568 = 0.2553292077
    # y = 0.25 sin30 + 0.15 sin75 = 0.125 + 0.1448888739 = 0.2698888739
    # z = -0.01; phi = 30 + 45 - 15 = 60 deg (printed in degrees with --deg)
    code, out, _ = run(["fk", "30", "45", "0.01", "-15", "--deg", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["x"] == pytest.approx(0.2553292077, abs=1e-10)
    assert data["y"] == pytest.approx(0.2698888739, abs=1e-10)
    assert data["z"] == pytest.approx(-0.01, abs=1e-15)
    assert data["phi"] == pytest.approx(60.0, abs=1e-12)
    # T's rotation is cos 60 = 0.5, sin 60 = 0.8660254038
    np.testing.assert_allclose(np.array(data["T"])[:2, :2], [[0.5, 0.8660254038],
                                                             [0.8660254038, -0.5]], atol=1e-10)
    code, out, _ = run(["fk", "30", "45", "0.01", "-15", "--deg"], capsys)
    assert code == 0 and "phi = 60 deg" in out


def test_fk_robot_option(capsys, cobra, good_file):
    # cobra600 at q = 0: x = L1 + L2 = 0.325 + 0.275 = 0.6, z = d1 = 0.387
    code, out, _ = run(["fk", "0", "0", "0", "0", "--robot", "cobra600", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert (data["x"], data["y"], data["z"]) == pytest.approx((0.6, 0.0, 0.387), abs=1e-15)
    # a robot file by path: L1 + L2 = 0.4
    code, out, _ = run(["fk", "0", "0", "0", "0", "--robot", good_file, "--json"], capsys)
    assert code == 0 and json.loads(out)["x"] == pytest.approx(0.4, abs=1e-15)


def test_fk_negative_numbers(capsys):
    # theta1 = -90 deg: x = 0.25 cos(-90) + 0.15 cos(-90) = 0, y = -0.4
    code, out, _ = run(["fk", "-90", "0", "0", "-0.5", "--deg", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert (data["x"], data["y"]) == pytest.approx((0.0, -0.4), abs=1e-12)
    assert data["phi"] == pytest.approx(-90.5, abs=1e-12)


def test_fk_negative_exponent_number(capsys):
    code, out, _ = run(["fk", "0", "0", "0", "-1e-3", "--json"], capsys)
    assert code == 0
    assert json.loads(out)["phi"] == pytest.approx(-1e-3, abs=1e-15)


# =========================================================================== ik


def test_ik_json_shape_and_values(capsys, paper):
    # hand values (see test_kinematics.test_ik_by_hand_right_angle):
    # pos: (0, pi/2, 0.01, -pi/2); neg: (1.0808390005, -pi/2, 0.01, 0.4899573263)
    code, out, _ = run(["ik", "0.25", "0.15", "-0.01", "0", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert list(data) == ["solutions"]
    sols = data["solutions"]
    assert [s["elbow"] for s in sols] == ["pos", "neg"]
    for s in sols:
        assert {"elbow", "q", "within_limits"} <= set(s)
        assert s["within_limits"] is True and "violations" not in s
        assert len(s["q"]) == 4
        np.testing.assert_allclose(paper.tool_pose(s["q"])[:3], [0.25, 0.15, -0.01], atol=1e-12)
    np.testing.assert_allclose(sols[0]["q"], [0.0, 1.5707963268, 0.01, -1.5707963268], atol=1e-10)
    np.testing.assert_allclose(sols[1]["q"], [1.0808390005, -1.5707963268, 0.01, 0.4899573263],
                               atol=1e-10)


@pytest.mark.parametrize("elbow", ["pos", "neg"])
def test_ik_elbow_option(capsys, elbow):
    code, out, _ = run(["ik", "0.25", "0.15", "-0.01", "0", "--json", "--elbow", elbow], capsys)
    assert code == 0
    (sol,) = json.loads(out)["solutions"]
    assert sol["elbow"] == elbow
    assert (sol["q"][1] > 0) == (elbow == "pos")


def test_ik_deg(capsys):
    # pos branch in degrees: (0, 90, 0.01 m, -90); phi given as 0 deg
    code, out, _ = run(["ik", "0.25", "0.15", "-0.01", "0", "--deg", "--json", "--elbow", "pos"],
                       capsys)
    assert code == 0
    (sol,) = json.loads(out)["solutions"]
    np.testing.assert_allclose(sol["q"], [0.0, 90.0, 0.01, -90.0], atol=1e-9)
    # phi = 90 deg given in degrees: theta4 = 90 - 0 - 90 = 0
    code, out, _ = run(["ik", "0.25", "0.15", "-0.01", "90", "--deg", "--json", "--elbow", "pos"],
                       capsys)
    np.testing.assert_allclose(json.loads(out)["solutions"][0]["q"], [0.0, 90.0, 0.01, 0.0],
                               atol=1e-9)


def test_ik_text(capsys):
    code, out, _ = run(["ik", "0.25", "0.15", "-0.01", "0"], capsys)
    assert code == 0
    lines = out.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("elbow pos: theta1 = 0 rad, theta2 = 1.570796327 rad, d3 = 0.01 m")
    assert lines[1].startswith("elbow neg: theta1 = 1.080839")
    assert all(line.endswith("(within limits)") for line in lines)


def test_ik_one_branch_outside_limits(capsys, paper):
    # the pos solution has theta1 = 178 deg > 175 deg; the neg one is inside: exit 0, flagged
    x, y, z, phi = paper.tool_pose([178 * DEG, 60 * DEG, 0.03, 10 * DEG])
    argv = ["ik", *(repr(float(v)) for v in (x, y, z, phi))]
    code, out, _ = run([*argv, "--json"], capsys)
    assert code == 0
    pos, neg = json.loads(out)["solutions"]
    assert pos["within_limits"] is False and neg["within_limits"] is True
    assert pos["violations"] == ["theta1 = 178 deg outside [-175, 175] deg"]
    code, out, _ = run(argv, capsys)
    assert code == 0
    assert "OUTSIDE limits: theta1 = 178 deg outside [-175, 175] deg" in out.splitlines()[0]


# =========================================================================== robot show / check


def test_robot_show_paper_dh_table(capsys):
    code, out, _ = run(["robot", "show", "paper"], capsys)
    assert code == 0
    assert "D-H table" in out
    rows = {tuple(line.split()) for line in out.splitlines()}
    #        joint      theta     d      a      alpha
    assert ("1", "(R)", "theta1", "0", "0.25", "0") in rows
    assert ("2", "(R)", "theta2", "0", "0.15", "0") in rows
    assert ("3", "(P)", "0", "-d3", "0", "0") in rows
    assert ("4", "(R)", "theta4", "0", "0", "0") in rows
    assert ("tool", "0", "0", "0", "pi") in rows
    assert "L1 = 0.25 m, L2 = 0.15 m" in out
    assert "theta1 [-175, 175] deg" in out and "d3 [0, 0.075] m" in out
    assert "gr=90" in out and "gr=220" in out and "2/D=66.67" in out
    assert "kp = [600.0, 1200.0, 3000.0]" in out


def test_robot_show_cobra(capsys):
    code, out, _ = run(["robot", "show", "cobra600"], capsys)
    assert code == 0
    rows = {tuple(line.split()) for line in out.splitlines()}
    assert ("1", "(R)", "theta1", "0.387", "0.325", "0") in rows  # d1 = 0.387 in the first row
    assert ("2", "(R)", "theta2", "0", "0.275", "0") in rows
    assert "kinematics only" in out


def test_robot_show_json(capsys):
    code, out, _ = run(["robot", "show", "paper", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["name"] == "paper"
    assert data["geometry"]["L1"] == 0.25 and data["drives"]["2"]["gear_ratio"] == 220.0
    assert data["source"].endswith("paper.toml")


def test_robot_check_good(capsys, good_file):
    code, out, err = run(["robot", "check", good_file], capsys)
    assert code == 0 and err == ""
    assert out.strip() == f"{good_file}: ok, robot 'mini' (kinematics)"
    code, out, _ = run(["robot", "check", PRESET_DIR / "paper.toml"], capsys)
    assert code == 0 and "(kinematics, dynamics, closed loop)" in out


def test_robot_check_bad(capsys, bad_file):
    code, out, err = run(["robot", "check", bad_file], capsys)
    assert_one_line_error(code, out, err)
    assert out == ""
    assert str(bad_file) in err and "[geometry] L2 = -0.15: must be > 0 m" in err
    assert err.startswith("scarasim robot: error: ")


# =========================================================================== workspace


def test_workspace_plot_and_ranges(capsys, tmp_path):
    png = tmp_path / "plots" / "ws.png"
    code, out, _ = run(["workspace", "paper", "--plot", png], capsys)
    assert code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 1000
    assert not [p for p in png.parent.iterdir() if p != png]  # no temporary left behind
    # theta2 is limited to +-150 deg: r_min = sqrt(L1^2 + L2^2 + 2 L1 L2 cos150)
    # = sqrt(0.0625 + 0.0225 - 2 * 0.0375 * 0.8660254038) = sqrt(0.0200480947) = 0.1415912946
    m = re.search(r"radial range (\S+) \.\. (\S+) m", out)
    assert m, out
    assert float(m.group(1)) == pytest.approx(0.1415912946, abs=5e-5)
    assert float(m.group(2)) == pytest.approx(0.4, abs=5e-5)
    assert "vertical range z -0.0750 .. 0.0000 m" in out
    assert f"wrote {png}" in out


def test_workspace_cobra_ranges(capsys):
    # cos157.5 = -0.9238795325: r_min = sqrt(0.105625 + 0.075625 - 0.17875 * 0.9238795325)
    # = sqrt(0.0161065335) = 0.1269115186; z from 0.387 - 0.21 = 0.177 to 0.387
    code, out, _ = run(["workspace", "cobra600"], capsys)
    assert code == 0
    m = re.search(r"radial range (\S+) \.\. (\S+) m, vertical range z (\S+) \.\. (\S+) m", out)
    assert m, out
    got = [float(v) for v in m.groups()]
    assert got == pytest.approx([0.1269115186, 0.6, 0.177, 0.387], abs=5e-5)
    assert "theta1 sweep -105 .. 105 deg" in out


# =========================================================================== errors


ERROR_CASES = {
    "unreachable": ["ik", "0.3", "0.4", "0", "0"],
    "joint-limit": ["ik", "0.3", "0.2", "0.01", "0"],
    "bad-number": ["fk", "x", "0", "0", "0"],
    "bad-number-ik": ["ik", "0.3", "0.2", "0", "north"],
    "nan": ["fk", "0", "0", "0", "nan"],
    "unknown-preset": ["fk", "0", "0", "0", "0", "--robot", "nosuch"],
    "unknown-preset-show": ["robot", "show", "nosuch"],
    "unknown-preset-workspace": ["workspace", "nosuch"],
    "bad-robot-file": ["fk", "0", "0", "0", "0", "--robot", "{bad}"],
    "bad-robot-file-workspace": ["workspace", "{bad}"],
    "bad-robot-file-show": ["robot", "show", "{bad}"],
    "missing-file": ["robot", "check", "{missing}"],
    "bogus-elbow": ["ik", "0.3", "0.2", "0", "0", "--elbow", "bogus"],
    "unknown-command": ["frobnicate"],
    "no-command": [],
    "extra-argument": ["fk", "0", "0", "0", "0", "1"],
}

EXPECTED_TEXT = {
    "unreachable": "0.1 m beyond the outer radius",
    "joint-limit": "d3 = -0.01 m outside [0, 0.075] m",
    "bad-number": "Q1 = 'x' is not a number",
    "bad-number-ik": "PHI = 'north' is not a number",
    "nan": "Q4 = 'nan' is not a finite number",
    "unknown-preset": "robot 'nosuch': no such file, nor a preset",
    "bad-robot-file": "[geometry] L2 = -0.15",
    "bogus-elbow": "invalid choice: 'bogus'",
}


def _fill(argv, bad_file, tmp_path):
    return [a.format(bad=bad_file, missing=tmp_path / "missing.toml") for a in argv]


@pytest.mark.parametrize("case", list(ERROR_CASES))
def test_error_is_one_line_exit_2(capsys, case, bad_file, tmp_path):
    code, out, err = run(_fill(ERROR_CASES[case], bad_file, tmp_path), capsys)
    assert_one_line_error(code, out, err)
    if case in EXPECTED_TEXT:
        assert EXPECTED_TEXT[case] in err
    if "{bad}" in ERROR_CASES[case]:
        assert str(bad_file) in err


@pytest.mark.parametrize("argv", [["fk", "0", "0", "0"], ["ik", "0.3", "0.1", "0"], ["fk"],
                                  ["fk", "0", "0", "0", "-1e-3"]],
                         ids=["fk-3-numbers", "ik-3-numbers", "fk-none", "fk-exponent"])
def test_missing_positional_is_one_line_error(capsys, argv):
    code, out, err = run(argv, capsys)
    if argv[-1] == "-1e-3":
        assert code == 0
    else:
        assert_one_line_error(code, out, err)


HELP_ARGVS = [["--help"], ["robot", "--help"], ["robot", "show", "--help"],
              ["robot", "check", "--help"], ["fk", "--help"],
              ["ik", "--help"], ["workspace", "--help"]]


@pytest.mark.parametrize("argv", HELP_ARGVS, ids=["--help", "robot", "robot show", "robot check",
                                                  "fk", "ik", "workspace"])
def test_help_exits_0(capsys, argv):
    code, out, err = run(argv, capsys)
    assert code == 0 and err == ""
    assert out.startswith("usage: scarasim")


def test_version(capsys):
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.strip() == "scarasim 0.1.0"


# =========================================================================== real subprocess runs


def test_exe_fk_json(scarasim_exe, tmp_path, paper):
    code, out, err = run_exe(scarasim_exe, ["fk", "0.3", "0.5", "0.01", "0.2", "--json"], tmp_path)
    assert code == 0 and err == ""
    data = json.loads(out)
    np.testing.assert_allclose(data["T"], paper.fk([0.3, 0.5, 0.01, 0.2]), atol=1e-15)


def test_exe_ik_json(scarasim_exe, tmp_path):
    code, out, err = run_exe(scarasim_exe, ["ik", "0.25", "0.15", "-0.01", "0", "--json"], tmp_path)
    assert code == 0 and err == ""
    assert [s["elbow"] for s in json.loads(out)["solutions"]] == ["pos", "neg"]


@pytest.mark.parametrize("case", ["unreachable", "bad-number", "bad-robot-file", "unknown-preset",
                                  "bogus-elbow"])
def test_exe_error_is_one_line_exit_2(scarasim_exe, tmp_path, bad_file, case):
    code, out, err = run_exe(scarasim_exe, _fill(ERROR_CASES[case], bad_file, tmp_path), tmp_path)
    assert_one_line_error(code, out, err)
    if case in EXPECTED_TEXT:
        assert EXPECTED_TEXT[case] in err


def test_exe_missing_positional(scarasim_exe, tmp_path):
    assert_one_line_error(*run_exe(scarasim_exe, ["fk", "0", "0", "0"], tmp_path))


def test_exe_workspace_plot(scarasim_exe, tmp_path):
    code, out, err = run_exe(scarasim_exe, ["workspace", "paper", "--plot", "ws.png"], tmp_path)
    assert code == 0, err
    assert (tmp_path / "ws.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "radial range 0.1416 .. 0.4000 m" in out


def test_exe_help(scarasim_exe, tmp_path):
    code, out, _ = run_exe(scarasim_exe, ["--help"], tmp_path)
    assert code == 0 and "usage: scarasim" in out


def test_exe_fk_help(scarasim_exe, tmp_path):
    code, out, err = run_exe(scarasim_exe, ["fk", "--help"], tmp_path)
    assert code == 0 and "Traceback" not in err and "usage: scarasim fk" in out
