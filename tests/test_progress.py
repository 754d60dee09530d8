"""Progress bars (common.progress, tqdm): drawn on a terminal only, SCARASIM_PROGRESS=always
forces them (as a terminal would show them), --quiet silences them, on every long command."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from scarasim import cli
from scarasim.common import progress
from scarasim.jobs import sweep

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "examples" / "study.toml"
DRILL_JOB = ROOT / "examples" / "drill_job.toml"


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def auto(monkeypatch):
    monkeypatch.delenv(progress.ENV, raising=False)


@pytest.fixture
def forced(monkeypatch):
    monkeypatch.setenv(progress.ENV, "always")


def test_bar_draws_on_a_terminal_only(auto):
    log, tty = io.StringIO(), _Terminal()
    for stream in (log, tty):
        with progress.Bar(3, "work", "step", stream=stream) as bar:
            bar.advance(3)
    assert log.getvalue() == ""
    assert "work: 100%" in tty.getvalue() and "3/3" in tty.getvalue()
    with progress.Bar(3, "work", stream=_Terminal(), enabled=False) as bar:
        assert not bar.shown


def test_environment_variable_forces_or_hides_the_bar(monkeypatch):
    monkeypatch.setenv(progress.ENV, "always")
    assert progress.shows_on(io.StringIO())
    monkeypatch.setenv(progress.ENV, "never")
    assert not progress.shows_on(_Terminal())


def test_a_clock_only_bar_redraws_while_one_long_step_runs(forced, monkeypatch):
    monkeypatch.setattr(progress, "TICK_S", 0.01)
    stream = _Terminal()
    with progress.Bar(None, "verify", stream=stream) as bar:
        bar.note("checks")
        import time

        time.sleep(0.3)  # not timed: only that the timer drew more than once meanwhile
    assert stream.getvalue().count("verify, checks [00:00]") >= 2


def _run(capsys, *args) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


DEMO = ("demo", "--modes", "step")


def _commands(tmp_path):
    """Each long command, cheap: (arguments, what its bar names)."""
    run = tmp_path / "run"
    return {
        "demo": ([*DEMO, "--out", tmp_path / "demo"], "demo: 100%"),
        "drill": (["drill", DRILL_JOB, "--out", tmp_path / "drill", "--no-figures"],
                  "drill plate-10: 100%"),
        "tune": (["tune", "paper-1", "--params", "controller.kp.1", "--objective",
                  "max_path_deviation_mm", "--budget", "3", "--t-move", "0.2", "--t-end",
                  "0.3"], "tune paper-1 (quintic): 100%"),
        "sweep": (["sweep", STUDY, "--out", tmp_path / "s", "--workers", "1"],
                  "sweep: 100%"),
        "animate": (["animate", run, "--out", tmp_path / "a.gif", "--fps", "4", "--size",
                     "200x200", "--view", "top"], "rendering a.gif: 100%"),
    }


@pytest.fixture
def run_dir(tmp_path):
    assert cli.main(["simulate", "paper-1", "--t-end", "0.5", "--t-move", "0.4", "--out",
                     str(tmp_path / "run"), "--no-figures", "--dt-out", "0.01"]) == 0


@pytest.mark.parametrize("command", ["demo", "drill", "tune", "sweep", "animate"])
def test_each_long_command_shows_its_bar_on_a_terminal_and_quiet_silences_it(
        command, tmp_path, capsys, monkeypatch, run_dir):
    args, shown = _commands(tmp_path)[command]
    capsys.readouterr()
    monkeypatch.setenv(progress.ENV, "always")
    code, _, err = _run(capsys, *args)
    assert code == 0, err
    assert shown in err
    for path in (tmp_path / "demo", tmp_path / "drill", tmp_path / "s"):
        if path.exists():  # run again into a fresh folder
            path.rename(path.with_name(path.name + "-1"))
    code, _, err = _run(capsys, *args, "--quiet")
    assert code == 0 and err == ""


@pytest.mark.parametrize("command", ["demo", "drill", "tune"])
def test_without_a_terminal_the_new_bars_print_nothing(command, tmp_path, capsys, auto):
    args, _ = _commands(tmp_path)[command]
    code, out, err = _run(capsys, *args)
    assert code == 0 and err == "" and out


def test_without_a_terminal_sweep_and_animate_write_one_closing_line(tmp_path, capsys, auto,
                                                                     run_dir):
    commands = _commands(tmp_path)
    capsys.readouterr()
    code, _, err = _run(capsys, *commands["sweep"][0])
    assert code == 0 and err.startswith("sweep [") and err.count("\n") == 1 and "\r" not in err
    assert "9/9 runs, 0 failed" in err
    code, _, err = _run(capsys, *commands["animate"][0])
    # 0.5 s at 4 frames/s: 3 frames, both ends included
    assert code == 0 and err == "rendering a.gif: 3/3 frames done\n"


def test_sweep_progress_on_a_terminal_counts_the_failed_runs(forced):
    stream = _Terminal()
    bar = sweep.Progress(5, stream=stream)
    bar.update(2, 1)
    bar.update(1, 0)
    bar.update(0, 1)
    text = stream.getvalue()
    assert "5/5" in text and "2 failed" in text and "sweep [" not in text  # the bar, no log line


def test_verify_shows_its_clock_and_quiet_silences_it(capsys, monkeypatch):
    pytest.importorskip("pinocchio")
    pytest.importorskip("mujoco")
    import functools

    from scarasim.engines import verify

    # the forward-kinematics checks only: the bar's plumbing, not the engines, is tested here
    monkeypatch.setattr(verify, "run_checks", functools.partial(verify.run_checks,
                                                                groups=("fk",)))
    monkeypatch.setenv(progress.ENV, "always")
    code, out, err = _run(capsys, "verify")
    assert code == 0 and "verify, robot paper against Pinocchio and MuJoCo [" in err
    assert "2 passed, 0 failed" in out
    code, _, err = _run(capsys, "verify", "--quiet")
    assert code == 0 and err == ""


def test_tune_reports_each_new_simulation_once():
    """The tune bar counts simulations: on_run fires once per run, revisited points not again."""
    from scarasim import load_robot
    from scarasim.jobs import tune
    from scarasim.jobs.sweep import Scenario

    calls = []
    res = tune.tune(load_robot("paper"), Scenario(kind="paper", case="paper-1", t_move=0.2,
                                                  t_end=0.3),
                    ["controller.kp.1"], "max_path_deviation_mm", budget=6,
                    on_run=lambda: calls.append(1))
    assert len(calls) == res.n_evaluations and 1 <= res.n_evaluations <= 6
