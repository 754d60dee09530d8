"""Figures drawn by worker processes (views/figure_workers.py): the same files as drawn in
the command's process, a bad $SCARASIM_FIGURE_WORKERS refused in one line, and a run whose
figures fail leaves its folder as it was."""

from __future__ import annotations

import pytest

from scarasim import cli
from scarasim.common.errors import InputError
from scarasim.views import figure_workers, report


@pytest.fixture(scope="module")
def run():
    import scarasim
    from scarasim.motion import scenarios
    from scarasim.sim.simulation import kinematic_run, simulate

    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-2", mode="step")
    closed = simulate(robot, ref, dt_out=5e-3)
    return robot, ref, closed, kinematic_run(robot, ref, t_end=closed.t[-1], dt_out=5e-3)


def _write(run, out, workers):
    robot, ref, closed, kin = run
    return report.start_run(out, robot, ref, closed, kin, title="t", workers=workers).finish()


def test_workers_write_the_same_files_as_the_command_itself(run, tmp_path):
    with figure_workers.FigureWorkers(2) as pool:
        assert pool.n == 2 or pool.n == 0  # 0 on a one-core machine
        in_workers = _write(run, tmp_path / "a", pool)
    here = _write(run, tmp_path / "b", figure_workers.FigureWorkers(0))
    assert in_workers["figures"] == here["figures"] == [f"{n}.png" for n in report.FIGURE_NAMES]
    for name in report.RUN_FILES:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b"]  # no staging left


@pytest.mark.parametrize("text", ["-1", "two", "100"])
def test_a_bad_worker_count_is_one_line(monkeypatch, tmp_path, capsys, text):
    monkeypatch.setenv(figure_workers.WORKERS_ENV, text)
    with pytest.raises(InputError, match="SCARASIM_FIGURE_WORKERS = .*allowed a whole number"):
        figure_workers.FigureWorkers()
    assert cli.main(["simulate", "paper-1", "--t-end", "0.2", "--t-move", "0.1", "--out",
                     str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert "SCARASIM_FIGURE_WORKERS" in err and "\n" not in err


def test_the_environment_sets_the_count(monkeypatch):
    monkeypatch.setenv(figure_workers.WORKERS_ENV, "0")
    assert figure_workers.default_workers() == 0
    monkeypatch.setenv(figure_workers.WORKERS_ENV, "3")
    assert figure_workers.default_workers() == 3
    monkeypatch.delenv(figure_workers.WORKERS_ENV)
    monkeypatch.setattr(figure_workers, "busy_cores", lambda: 50)
    assert figure_workers.default_workers() == 0  # a busy machine: draw in the command
    monkeypatch.setattr(figure_workers, "busy_cores", lambda: 0)
    monkeypatch.setattr(figure_workers, "usable_cores", lambda: 4)
    assert figure_workers.default_workers() == figure_workers.DEFAULT_WORKERS


def test_busy_cores_counts_the_tasks_running_now_besides_this_one(tmp_path, monkeypatch):
    """/proc/loadavg's runnable count less this process; the 1-minute average where the file
    is missing or unreadable."""
    from scarasim.views.figure_workers import busy_cores

    f = tmp_path / "loadavg"
    f.write_text("3.50 2.00 1.00 4/321 12345\n")
    assert busy_cores(str(f)) == 3
    f.write_text("0.00 0.00 0.00 1/100 1\n")
    assert busy_cores(str(f)) == 0
    monkeypatch.setattr(figure_workers.os, "getloadavg", lambda: (1.25, 0.0, 0.0))
    assert busy_cores(str(tmp_path / "missing")) == 1.25
    f.write_text("garbage\n")
    assert busy_cores(str(f)) == 1.25


def test_a_send_cut_short_by_ctrl_c_ends_the_other_sides_wait():
    """^C inside a large send leaves part of a message in the socket: the channel shuts its
    side for writing, so the reader sees the end (EOFError) instead of waiting for the rest,
    and later sends fail at once."""
    import socket

    a, b = socket.socketpair()
    sender, reader = figure_workers._Channel(a), figure_workers._Channel(b)

    class Interrupted:
        def __init__(self, sock):
            self.sock = sock

        def sendall(self, data):
            self.sock.sendall(data[:len(data) // 2])
            raise KeyboardInterrupt

        def shutdown(self, how):
            self.sock.shutdown(how)

    sender._sock = Interrupted(a)
    with pytest.raises(KeyboardInterrupt):
        sender.send(b"x" * 100_000)
    b.settimeout(10.0)  # (a hang would fail here, not stall the suite)
    with pytest.raises(EOFError):
        reader.recv()
    with pytest.raises(OSError, match="broke"):
        sender.send("next")
    a.close()
    b.close()


def test_failing_figures_leave_the_older_run_in_place(run, tmp_path, monkeypatch):
    from scarasim.views import plotting

    out = tmp_path / "r"
    _write(run, out, None)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(*args):
        raise RuntimeError("no figure today")

    monkeypatch.setattr(plotting, "render_case", broken)
    with pytest.raises(RuntimeError, match="no figure today"):
        _write(run, out, None)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


def test_demo_with_workers_writes_what_it_writes_without(tmp_path, monkeypatch, capsys):
    trees = {}
    for n in ("2", "0"):
        monkeypatch.setenv(figure_workers.WORKERS_ENV, n)
        out = tmp_path / f"demo{n}"
        assert cli.main(["demo", "--quiet", "--modes", "step", "--out", str(out),
                         "--dpi", "40"]) == 0
        trees[n] = {p.relative_to(out).as_posix(): p.read_bytes()  # (summary.json: wall time)
                    for p in sorted(out.rglob("*")) if p.is_file() and p.name != "summary.json"}
    assert trees["2"] == trees["0"]
    assert "paper-3-step/tracking_error.png" in trees["2"]


_COMMAND_PROBE = """
import json, sys
from scarasim.cli.main import main
code = main(sys.argv[1:])
print(json.dumps([code, "matplotlib" in sys.modules]), file=sys.stderr)
"""


def test_the_fork_server_draws_the_same_files_and_the_command_never_imports_matplotlib(
        tmp_path):
    """`simulate` with two workers (a fresh process: the fork server path) writes the files
    the command writes drawing its figures itself, and matplotlib stays out of its process."""
    import json
    import os
    import subprocess
    import sys

    seen = {}
    for n in ("2", "0"):
        out = tmp_path / f"run{n}"
        p = subprocess.run([sys.executable, "-c", _COMMAND_PROBE, "simulate", "paper-2",
                            "--mode", "step", "--t-end", "0.3", "--dpi", "40", "--out", str(out)],
                           capture_output=True, text=True, timeout=300,
                           env={**os.environ, figure_workers.WORKERS_ENV: n})
        seen[n] = json.loads(p.stderr.strip().splitlines()[-1])
        assert seen[n][0] == 0, p.stderr
    assert seen == {"2": [0, False], "0": [0, True]}
    for name in report.RUN_FILES:
        if name != "summary.json":  # (its wall time differs)
            assert (tmp_path / "run2" / name).read_bytes() == \
                (tmp_path / "run0" / name).read_bytes(), name


@pytest.mark.parametrize("spec_name, path, safe", [
    ("scarasim.__main__", "/x/scarasim/__main__.py", True),  # python -m scarasim
    (None, None, True),  # python -c, a notebook
    (None, "/venv/bin/scarasim", True),  # the installed script (its main guarded)
    (None, "/home/me/my_script.py", False),  # a script: each worker would run it again
])
def test_the_fork_server_only_where_workers_need_not_import_the_main_script(
        monkeypatch, spec_name, path, safe):
    import types

    main = types.ModuleType("__main__")
    main.__spec__ = types.SimpleNamespace(name=spec_name) if spec_name else None
    if path:
        main.__file__ = path
    monkeypatch.setitem(__import__("sys").modules, "__main__", main)
    assert figure_workers._main_is_safe_to_skip() is safe


_SERVER_PROBE = """
import json, os, signal, sys, time
from multiprocessing import forkserver, resource_tracker
from scarasim.views import figure_workers, plotting

pool = figure_workers.FigureWorkers(2)
server = pool._pool
drawn = pool.submit(plotting.figure_file, "drives.png", "svg")
refused = pool.submit(plotting.figure_file, "drives.png", "gif")
report = {"forked": type(server).__name__, "result": drawn.result(timeout=60),
          "error": repr(refused.exception(timeout=60)),
          "no fork server": forkserver._forkserver._forkserver_pid is None,
          "no resource tracker": resource_tracker._resource_tracker._pid is None,
          "matplotlib here": "matplotlib" in sys.modules}
os.kill(server._pid, signal.SIGKILL)
server._reader.join(timeout=60)
late = pool.submit(plotting.figure_file, "drives.png", "svg")
report["after the server died"] = repr(late.exception(timeout=60))
pool.close()
print(json.dumps(report))
"""


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="Linux only")
def test_the_forked_figure_server_hands_back_results_and_errors(tmp_path):
    """On Linux the figure server is forked from the command: no second interpreter (no
    multiprocessing fork server, no resource tracker), matplotlib only in the server; a
    worker's error comes back as itself, and a server that died fails the later figures (and
    close() still returns) instead of hanging."""
    import json
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-c", _SERVER_PROBE], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    report = json.loads(p.stdout.strip().splitlines()[-1])
    assert report == {
        "forked": "_ForkedServer", "result": "drives.svg",
        "error": "ValueError(\"figure format must be one of png, svg, pdf; got 'gif'\")",
        "no fork server": True, "no resource tracker": True, "matplotlib here": False,
        "after the server died": "RuntimeError('the figure server process ended before "
                                 "drawing the figure')"}


#: The figures' sizes in inches (plotting.draw_case); at --dpi 40 each PNG is 40 x that.
_FIGURE_INCHES = {"joint_angles": (7, 6.4), "tool_path": (6, 6.6), "tool_xy_time": (7, 4.2),
                  "drives": (7, 6), "tracking_error": (7, 7.8)}


def test_simulate_in_a_fresh_process_writes_pngs_of_the_stated_size(tmp_path):
    """`simulate --out` with its figure workers, as a user runs it: every figure decodes as a
    PNG of its size in inches times --dpi, and the command's own process never imported
    matplotlib (nor pandas or scipy.integrate, which the run does not use)."""
    import json
    import os
    import subprocess
    import sys

    from PIL import Image

    probe = _COMMAND_PROBE.replace(
        '"matplotlib" in sys.modules',
        '[m for m in ("matplotlib", "pandas", "scipy.integrate") if m in sys.modules]')
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-c", probe, "simulate", "paper-1", "--t-end", "0.3",
                        "--t-move", "0.2", "--dpi", "40", "--out", str(out)],
                       capture_output=True, text=True, timeout=300,
                       env={**os.environ, figure_workers.WORKERS_ENV: "2"})
    assert json.loads(p.stderr.strip().splitlines()[-1]) == [0, []], p.stderr
    for name, (w, h) in _FIGURE_INCHES.items():
        with Image.open(out / f"{name}.png") as im:
            im.load()  # decodes the whole file
            assert (im.format, im.size) == ("PNG", (round(40 * w), round(40 * h))), name


def test_the_submit_order_holds_each_case_figure_once():
    """submit_case hands the figures over in SUBMIT_ORDER and returns them in CASE_FIGURES'
    order: the two must name the same figures, the column-only ones first."""
    from scarasim.views import plotting

    assert sorted(plotting.SUBMIT_ORDER) == sorted(plotting.CASE_FIGURES)
    assert len(set(plotting.SUBMIT_ORDER)) == len(plotting.SUBMIT_ORDER)
    columns_only = plotting._COLUMNS_ONLY
    assert plotting.SUBMIT_ORDER[:len(columns_only)] == columns_only
