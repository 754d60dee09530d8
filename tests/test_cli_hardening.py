"""`scarasim simulate`, `demo` and `animate` hardening: the real cause of a run that fails before
its first sample, runs too long for the step cap refused at once, a CSV reference held to
settle, run folders replaced whole (a killed or failing write leaves the old run intact), and
an --out that cannot be written refused before any simulation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scarasim import cli
from scarasim.sim import simulation
from scarasim.views import report

SCARASIM = str(Path(sys.executable).parent / "scarasim")


def run(*args, timeout=300):
    return subprocess.run([SCARASIM, *args], capture_output=True, text=True, timeout=timeout)


def one_line_error(p) -> str:
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


# --------------------------------------------------------------------------- item 4: real cause


def test_step_cap_before_the_first_sample_is_named(tmp_path):
    line = one_line_error(run("simulate", "paper-3", "--max-steps", "5", "--out",
                              str(tmp_path / "o"), "--no-figures"))
    assert "simulation more than 5 steps at t = " in line and "end time" not in line, line
    assert not (tmp_path / "o").exists()


def test_divergence_at_t0_is_named(tmp_path, monkeypatch, capsys):
    """A quill without control under a huge downward force diverges at once."""
    real = simulation.simulate

    def runaway(robot, ref, **options):
        weak = robot.with_values({"controller.kp.3": 0.0, "controller.kd.3": 0.0})
        return real(weak, ref, external_force=(0.0, 0.0, 1e12), **options)

    monkeypatch.setattr(simulation, "simulate", runaway)
    assert cli.main(["simulate", "paper-1", "--out", str(tmp_path / "o"), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "simulation diverged at t = " in err and "end time" not in err, err
    assert float(err.split("at t = ")[1].split(" s")[0]) < 1e-3  # before the first sample
    assert not (tmp_path / "o").exists()


def test_failure_after_some_samples_writes_the_partial_run_and_names_the_cause(tmp_path):
    line = one_line_error(run("simulate", "paper-3", "--mode", "step", "--max-steps", "100",
                              "--out", str(tmp_path / "o"), "--no-figures"))
    assert "simulation more than 100 steps at t = " in line, line
    data = np.loadtxt(tmp_path / "o" / "timeseries.csv", delimiter=",", skiprows=1)
    t_stop = float(line.split("at t = ")[1].split(" s")[0])
    assert 0.0 < data[-1, 0] <= t_stop < 2.5


# --------------------------------------------------------------------------- item 5: step budget


def test_a_run_too_long_for_the_step_cap_is_refused_at_once(tmp_path):
    # the stiff integrator's step is at most 20 output intervals: 1e6 s / 2 s = 5e5 steps
    p = run("simulate", "paper-3", "--t-end", "1e6", "--dt-out", "0.1", "--max-steps",
            "200000", "--out", str(tmp_path / "o"), timeout=60)
    line = one_line_error(p)
    assert "t_end = 1e+06 s needs about 5e+05 integrator steps (h_max = 2 s)" in line, line
    assert "shorten t_end" in line and "max_steps" in line, line
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- item 6: --settle


@pytest.fixture
def ramp_csv(tmp_path):
    """A 1 s ramp of theta1 that ends moving (0.2 rad/s at the last sample)."""
    t = np.linspace(0.0, 1.0, 11)
    q = np.column_stack([0.2 + 0.2 * t, 1.0 + 0 * t, 0.01 + 0 * t, 0 * t])
    path = tmp_path / "ramp.csv"
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", header="t,q1,q2,q3,q4",
               comments="", fmt="%.12g")
    return path


def _summary(capsys, argv):
    assert cli.main(argv + ["--json", "--no-figures"]) == 0
    return json.loads(capsys.readouterr().out)


def test_csv_reference_is_held_for_the_settle_time(tmp_path, ramp_csv, capsys):
    out = tmp_path / "o"
    held = _summary(capsys, ["simulate", "--reference", str(ramp_csv), "--out", str(out)])
    assert held["t_end_s"] == pytest.approx(2.0)  # 1 s of samples + the default 1.0 s
    data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    cols = simulation.COLUMNS
    after = data[:, 0] > 1.0
    np.testing.assert_allclose(data[after, cols.index("q1_ref")], 0.4, rtol=0, atol=1e-12)
    # held, the PD loop settles: theta1's error decays from its ramp lag to ~0
    stopped = _summary(capsys, ["simulate", "--reference", str(ramp_csv), "--settle", "0",
                                "--out", str(tmp_path / "s0")])
    assert stopped["t_end_s"] == pytest.approx(1.0)
    assert abs(stopped["final_error_theta1_rad"]) > 1e-4
    assert abs(held["final_error_theta1_rad"]) < 1e-6
    short = _summary(capsys, ["simulate", "--reference", str(ramp_csv), "--settle", "0.25",
                              "--out", str(tmp_path / "s1")])
    assert short["t_end_s"] == pytest.approx(1.25)


def test_settle_applies_after_a_move(tmp_path, capsys):
    s = _summary(capsys, ["simulate", "paper-1", "--t-move", "2.0", "--settle", "0.5", "--out",
                          str(tmp_path / "a")])
    assert s["t_end_s"] == pytest.approx(2.5)
    s = _summary(capsys, ["simulate", "--from", "0", "1", "0", "0", "--to", "0.5", "1", "0", "0",
                          "--t-move", "0.5", "--settle", "0.3", "--out", str(tmp_path / "b")])
    assert s["t_end_s"] == pytest.approx(0.8)
    s = _summary(capsys, ["simulate", "paper-1", "--out", str(tmp_path / "c")])
    assert s["t_end_s"] == pytest.approx(2.5)  # the paper's 1.5 s move and 1.0 s hold


@pytest.mark.parametrize("extra, match", [
    (["--settle", "-1"], "--settle must be zero or a positive number of seconds; got -1"),
    (["--settle", "nan"], "--settle must be zero or a positive number of seconds; got nan"),
    (["--settle", "1", "--t-end", "3"], "give --t-end or --settle, not both"),
])
def test_bad_settle_is_refused(tmp_path, ramp_csv, extra, match):
    line = one_line_error(run("simulate", "--reference", str(ramp_csv), *extra, "--out",
                              str(tmp_path / "o")))
    assert match in line, line


def test_help_documents_settle():
    p = run("simulate", "--help")
    text = " ".join(p.stdout.split())
    assert "--settle SECONDS" in text and "default 1.0" in text, text


# --------------------------------------------------------------------------- item 7: whole runs


def _old_run(path: Path) -> dict[str, bytes]:
    assert cli.main(["simulate", "paper-1", "--t-end", "0.2", "--t-move", "0.1", "--out",
                     str(path), "--no-figures", "--dt-out", "0.01"]) == 0
    return {p.name: p.read_bytes() for p in path.iterdir()}


def _tree(path: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in path.iterdir()}


def test_a_write_failing_between_files_leaves_the_old_run(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    before = _old_run(out)
    capsys.readouterr()
    real = report.write_text
    calls = []

    def fail_second(path, text):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device", str(path))
        real(path, text)

    monkeypatch.setattr(report, "write_text", fail_second)
    assert cli.main(["simulate", "paper-2", "--out", str(out), "--no-figures"]) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert len(calls) == 2
    assert _tree(out) == before  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging folder left


_KILLED = r"""
import os, sys
from scarasim import cli
from scarasim.views import report
real = report.write_text
calls = []
def die_on_second(path, text):
    calls.append(path)
    if len(calls) == 2:
        os.kill(os.getpid(), 9)  # killed between two files of the run
    real(path, text)
report.write_text = die_on_second
cli.main(["simulate", "paper-3", "--out", sys.argv[1], "--no-figures"])
"""


def test_a_run_killed_mid_write_leaves_the_old_run_and_the_next_run_cleans_up(tmp_path):
    out = tmp_path / "run"
    before = _old_run(out)
    p = subprocess.run([sys.executable, "-c", _KILLED, str(out)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == -9, p.stderr
    assert _tree(out) == before  # the old run, whole
    leftovers = [q.name for q in tmp_path.iterdir() if q.name != "run"]
    assert leftovers and all(n.startswith(".run.") for n in leftovers), leftovers
    # the next run replaces the old one whole and removes the killed run's staging folder
    assert cli.main(["simulate", "paper-1", "--out", str(out), "--no-figures"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert sorted(_tree(out)) == ["kinematic.csv", "summary.json", "timeseries.csv"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["closed_loop"]["t_end_s"] == pytest.approx(2.5)


def test_a_new_run_replaces_stale_files_of_the_old_one(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["simulate", "paper-1", "--t-end", "0.5", "--t-move", "0.2", "--out",
                     str(out), "--dt-out", "0.01"]) == 0
    assert (out / "drives.png").exists()
    assert cli.main(["simulate", "paper-1", "--out", str(out), "--no-figures"]) == 0
    assert sorted(_tree(out)) == ["kinematic.csv", "summary.json", "timeseries.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_the_run_files_are_the_files_a_run_writes(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["simulate", "paper-1", "--t-end", "0.3", "--t-move", "0.2", "--out",
                     str(out), "--dt-out", "0.01"]) == 0
    assert {p.name for p in out.iterdir()} == set(report.RUN_FILES)


def test_a_folder_with_other_files_is_never_replaced(tmp_path, monkeypatch, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    monkeypatch.setattr(simulation, "simulate", _must_not_run)
    assert cli.main(["simulate", "paper-1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds notes.txt, which no run writes" in err, err
    assert (out / "notes.txt").read_text() == "keep me"


# --------------------------------------------------------------------------- item 8: --out first


def _must_not_run(*args, **kwargs):
    raise AssertionError("simulated although --out cannot be written")


@pytest.fixture
def blocked(tmp_path):
    """An --out below a regular file: it can never be created (as root too)."""
    f = tmp_path / "a_file"
    f.write_text("in the way")
    return f / "sub" / "out"


@pytest.mark.parametrize("argv", [
    ["simulate", "paper-1", "--out", "OUT"],
    ["demo", "--out", "OUT", "--modes", "quintic"],
])
def test_unwritable_out_is_refused_before_simulating(argv, blocked, monkeypatch, capsys):
    monkeypatch.setattr(simulation, "simulate", _must_not_run)
    assert cli.main([str(blocked) if a == "OUT" else a for a in argv]) == 2
    err = capsys.readouterr().err
    assert f"--out {blocked}: cannot be written: {blocked.parent.parent} is a file" in err, err


def test_unwritable_animation_is_refused_before_rendering(tmp_path, blocked, monkeypatch,
                                                        capsys):
    from scarasim.views import animation

    run_dir = tmp_path / "run"
    assert cli.main(["simulate", "paper-1", "--t-end", "0.2", "--t-move", "0.1", "--out",
                     str(run_dir), "--no-figures", "--dt-out", "0.01"]) == 0
    capsys.readouterr()
    monkeypatch.setattr(animation, "animate", _must_not_run)
    monkeypatch.setattr(animation, "read_run", _must_not_run)
    target = blocked.with_suffix(".gif")
    assert cli.main(["animate", str(run_dir), "--out", str(target)]) == 2
    err = capsys.readouterr().err
    assert f"--out {target}: cannot be written: {blocked.parent.parent} is a file" in err, err
    (tmp_path / "dir.gif").mkdir()
    assert cli.main(["animate", str(run_dir), "--out", str(tmp_path / "dir.gif")]) == 2
    assert "is a folder" in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_out_is_refused_before_simulating(tmp_path, monkeypatch, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    monkeypatch.setattr(simulation, "simulate", _must_not_run)
    try:
        assert cli.main(["simulate", "paper-1", "--out", str(ro / "out")]) == 2
    finally:
        ro.chmod(0o755)
    assert "cannot be written" in capsys.readouterr().err
