"""`scarasim simulate`, `demo` and `drives` on the command line (issue 3, 4)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scarasim import cli
from scarasim.sim.simulation import COLUMNS

SCARASIM = str(Path(sys.executable).parent / "scarasim")


def run(*args):
    return subprocess.run([SCARASIM, *args], capture_output=True, text=True, timeout=300)


def test_simulate_case_writes_every_file(tmp_path):
    out = tmp_path / "run"
    p = run("simulate", "paper-3", "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert summary["success"] is True and summary["reference"] == "quintic"
    for name in ("timeseries.csv", "kinematic.csv", "summary.json", "joint_angles.png",
                 "tool_path.png", "tool_xy_time.png", "drives.png"):
        assert (out / name).stat().st_size > 0, name
    with open(out / "timeseries.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == COLUMNS
    assert len(rows) == 2502  # header + 2501 samples at 1 ms over 2.5 s
    data = np.array(rows[1:], dtype=float)
    assert data[-1, 0] == pytest.approx(2.5)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["closed_loop"]["max_path_deviation_mm"] == pytest.approx(
        summary["max_path_deviation_mm"])
    assert not list(out.glob(".*"))  # no temporary files left behind


def test_simulate_motion_step_and_table(tmp_path, capsys):
    rc = cli.main(["simulate", "--from", "0", "60", "0", "0", "--to", "30", "90", "0.02", "0",
                   "--deg", "--mode", "step", "--t-end", "1.0", "--out", str(tmp_path),
                   "--no-figures"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "path dev" in out and "motion" in out
    data = np.loadtxt(tmp_path / "timeseries.csv", delimiter=",", skiprows=1)
    assert data[-1, 0] == pytest.approx(1.0)
    assert data[-1, COLUMNS.index("q1_ref")] == pytest.approx(np.radians(30))


def test_simulate_reference_csv(tmp_path, capsys):
    ref = tmp_path / "ref.csv"
    ref.write_text("t,q1,q2,q3,q4\n0,0.2,1.0,0,0\n0.5,0.4,1.1,0.01,0\n1.0,0.5,1.2,0.02,0\n")
    rc = cli.main(["simulate", "--reference", str(ref), "--out", str(tmp_path / "o"), "--json",
                   "--no-figures", "--settle", "0"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["reference"] == "samples" and s["t_end_s"] == pytest.approx(1.0)


@pytest.mark.parametrize("args, match", [
    (["simulate", "paper-7", "--out", "X"], "unknown case"),
    (["simulate", "--out", "X"], "exactly one of"),
    (["simulate", "paper-1", "--t-end", "-1", "--out", "X"], "positive"),
    (["simulate", "paper-1", "--t-move", "0", "--out", "X"], "positive"),
    (["simulate", "paper-1", "--dt-out", "0", "--out", "X"], "positive"),
    (["simulate", "--from", "0", "1", "0", "0", "--to", "0", "3", "0", "0", "--out", "X"],
     "outside the joint limits"),
    (["simulate", "--from", "0", "1", "0", "0", "--to", "0", "nan", "0", "0", "--out", "X"],
     "not a finite number"),
    (["simulate", "--reference", "missing.csv", "--out", "X"], "cannot read"),
    (["simulate", "paper-1", "--robot", "cobra600", "--out", "X"], "[links]"),
])
def test_simulate_bad_input_exit_2_before_any_output(tmp_path, args, match):
    args = [a if a != "X" else str(tmp_path / "out") for a in args]
    p = run(*args)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "out").exists()


def test_drives_command_prints_limits(capsys):
    assert cli.main(["drives", "paper"]) == 0
    out = capsys.readouterr().out
    # no-load speed at joint 1: 24 * 0.9 * 0.047 / (0.9 * 0.047^2 + 3.5e-6) / 90 = 5.6638 rad/s
    assert "5.664 rad/s" in out
    # stall force at joint 2: 220 * 0.9 * 0.047 * 24 / 3.5 = 63.81 N m
    assert "63.81" in out
    # holding current of the quill: -0.4 * 9.81 / (66.667 * 0.047) = -1.252 A
    assert "-1.252" in out


def test_drives_command_needs_inertial_data():
    p = run("drives", "cobra600")
    assert p.returncode == 2 and "[links]" in p.stderr


def test_out_that_is_a_file_is_a_user_error(tmp_path):
    target = tmp_path / "taken"
    target.write_text("not a folder")
    p = run("simulate", "paper-1", "--out", str(target), "--no-figures")
    assert p.returncode == 2 and "not a folder" in p.stderr and "Traceback" not in p.stderr
    assert target.read_text() == "not a folder"
    p = run("demo", "--out", str(target), "--modes", "quintic")
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_outputs_follow_the_umask(tmp_path):
    import os
    import stat

    out = tmp_path / "perm"
    assert cli.main(["simulate", "paper-1", "--out", str(out), "--no-figures"]) == 0
    mask = os.umask(0)
    os.umask(mask)
    mode = stat.S_IMODE((out / "summary.json").stat().st_mode)
    assert mode == 0o666 & ~mask
