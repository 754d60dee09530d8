"""MATLAB output: ``Result.to_mat`` and ``scarasim simulate --format mat`` write .mat files that
scipy.io.loadmat reads back as the run: one variable per column, the column names and units,
the summary as a struct; written atomically."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import loadmat

from scarasim import cli
from scarasim.motion import scenarios
from scarasim.sim.simulation import COLUMNS, UNITS, kinematic_run, simulate
from scarasim.views import report


@pytest.fixture(scope="module")
def run(paper):
    return simulate(paper, scenarios.paper_reference(paper, "paper-2"), dt_out=2e-3)


def _scalar(value):
    return np.squeeze(value).item()


def _cell_texts(cell) -> list[str]:
    return [str(np.squeeze(c)) for c in np.ravel(cell)]


def test_to_mat_reads_back_as_the_result(run, tmp_path):
    run.to_mat(tmp_path / "run.mat")
    m = loadmat(tmp_path / "run.mat")
    for name in COLUMNS:
        assert m[name].shape == (len(run.t), 1)
        np.testing.assert_array_equal(m[name][:, 0], run[name])
    assert _cell_texts(m["columns"]) == COLUMNS
    assert _cell_texts(m["units"]) == [UNITS[c] for c in COLUMNS]
    s = m["summary"][0, 0]
    assert _scalar(s["max_path_deviation_mm"]) == run.summary["max_path_deviation_mm"]
    np.testing.assert_array_equal(np.ravel(s["peak_current_a"]), run.summary["peak_current_a"])
    assert str(np.squeeze(s["reference"])) == "quintic"
    assert bool(np.squeeze(s["success"])) is True


def test_summary_struct_by_hand(tmp_path):
    from scarasim.sim.frames import write_mat

    t = np.array([0.0, 0.5])
    write_mat(tmp_path / "a.mat", {"t": t, "peak_current_a.1": t * 2},
              {"t": "s", "peak_current_a.1": "A"},
              {"n": 3, "words": ["p", "q"], "none": None, "inner": {"k": 1.5}, "1x": "text"})
    m = loadmat(tmp_path / "a.mat")
    np.testing.assert_array_equal(m["peak_current_a_1"][:, 0], [0.0, 1.0])
    assert _cell_texts(m["columns"]) == ["t", "peak_current_a_1"]
    assert _cell_texts(m["units"]) == ["s", "A"]
    s = m["summary"][0, 0]
    assert _scalar(s["n"]) == 3.0 and _cell_texts(s["words"]) == ["p", "q"]
    assert s["none"].size == 0 and _scalar(s["inner"][0, 0]["k"]) == 1.5
    assert str(np.squeeze(s["x1x"])) == "text"


def test_a_failed_write_leaves_the_old_file(run, tmp_path, monkeypatch):
    import scipy.io

    target = tmp_path / "run.mat"
    target.write_bytes(b"old")

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(scipy.io, "savemat", broken)
    with pytest.raises(OSError, match="disk full"):
        run.to_mat(target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["run.mat"]  # no temporary file left


def test_cli_format_mat_writes_mat_beside_the_csv(paper, tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["simulate", "paper-2", "--dt-out", "2e-3", "--out", str(out),
                     "--no-figures", "--format", "mat"]) == 0
    assert "timeseries.mat" in capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir())
    assert names == ["kinematic.csv", "kinematic.mat", "summary.json", "timeseries.csv",
                     "timeseries.mat"]
    assert set(report.MAT_FILES) == {"timeseries.mat", "kinematic.mat"}
    closed = loadmat(out / "timeseries.mat")
    csv = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    ref = scenarios.paper_reference(paper, "paper-2")
    again = simulate(paper, ref, dt_out=2e-3)
    for k, name in enumerate(COLUMNS):
        np.testing.assert_array_equal(closed[name][:, 0], again[name])
        np.testing.assert_allclose(closed[name][:, 0], csv[:, k], rtol=1e-11, atol=1e-300)
    kin = loadmat(out / "kinematic.mat")
    expected = kinematic_run(paper, ref, t_end=again.t[-1], dt_out=2e-3)
    np.testing.assert_array_equal(kin["v3"][:, 0], expected["v3"])
    assert _scalar(closed["summary"][0, 0]["t_end_s"]) == 2.5
    # the folder holds a run: running again into it is allowed, and a csv run replaces it whole
    assert cli.main(["simulate", "paper-2", "--out", str(out), "--no-figures"]) == 0
    assert not (out / "timeseries.mat").exists() and (out / "timeseries.csv").exists()


def test_cli_format_mat_with_figures_writes_every_run_file(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["simulate", "paper-1", "--t-end", "0.3", "--t-move", "0.2", "--out",
                     str(out), "--dt-out", "0.01", "--format", "mat"]) == 0
    assert {p.name for p in out.iterdir()} == set(report.RUN_FILES + report.MAT_FILES)


def test_cli_format_is_checked(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["simulate", "paper-1", "--out", str(tmp_path / "o"), "--format", "xlsx"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "argument --format: invalid choice: 'xlsx'" in err and "mat" in err
    assert not (tmp_path / "o").exists()
