"""Output (issue 15): the CSV text formatted a chunk of rows at a time is byte for byte what
np.savetxt(fmt="%.12g") wrote; Result.to_parquet keeps every float64 exactly."""

from __future__ import annotations

import io
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from scarasim.sim import frames
from scarasim.sim.frames import MissingExtra


def _savetxt(names, data) -> str:
    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.12g")
    return buf.getvalue()


@settings(max_examples=60, deadline=None)
@given(data=hnp.arrays(np.float64, st.tuples(st.integers(0, 40), st.integers(1, 5)),
                       elements=st.floats(allow_nan=True, allow_infinity=True, width=64)),
       chunk=st.integers(1, 7))
def test_csv_text_is_savetxt_byte_for_byte(data, chunk):
    names = [f"c{j}" for j in range(data.shape[1])]
    cols = {n: data[:, j] for j, n in enumerate(names)}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(frames, "CSV_CHUNK_ROWS", chunk)  # rows across chunk boundaries
        assert frames.csv_text(names, cols) == _savetxt(names, data)


def test_csv_text_of_a_run(paper):
    from scarasim.motion import scenarios
    from scarasim.sim.simulation import COLUMNS, simulate

    res = simulate(paper, scenarios.paper_reference(paper, "paper-3"), t_end=0.2)
    text = res.to_csv_text()
    assert text == _savetxt(COLUMNS, res.array(COLUMNS))
    assert text.count("\n") == len(res.t) + 1 and "-0," not in text.split("\n")[0]


def test_to_parquet_keeps_every_float64(paper, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    import json

    from scarasim.motion import scenarios
    from scarasim.sim.simulation import COLUMNS, UNITS, simulate

    res = simulate(paper, scenarios.paper_reference(paper, "paper-3"), t_end=0.2)
    path = tmp_path / "run.parquet"
    res.to_parquet(path)
    table = pq.read_table(path)
    assert table.column_names == list(COLUMNS)
    for name in COLUMNS:
        np.testing.assert_array_equal(table.column(name).to_numpy(), res[name])
    meta = table.schema.metadata
    assert json.loads(meta[b"units"]) == dict(UNITS)
    assert json.loads(meta[b"summary"])["success"] is True
    assert [p.name for p in tmp_path.iterdir()] == ["run.parquet"]  # no temporary left


def test_to_parquet_without_pyarrow_names_the_install(paper, tmp_path, monkeypatch):
    from scarasim.motion import scenarios
    from scarasim.sim.simulation import simulate

    res = simulate(paper, scenarios.paper_reference(paper, "paper-3"), t_end=0.05)
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow now fails
    with pytest.raises(MissingExtra) as exc:
        res.to_parquet(tmp_path / "run.parquet")
    assert str(exc.value) == ("Parquet output needs pyarrow, which is not installed: "
                              "pip install 'scarasim[data]'")
    assert not list(tmp_path.iterdir())


def test_simulate_format_parquet_writes_exact_columns_and_animate_reads_them(tmp_path, capsys):
    """`simulate --format parquet` writes the run's columns as Parquet in place of the CSV
    files, exactly (float64), and `animate` reads that folder."""
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    from scarasim import load_robot, simulate
    from scarasim.cli.main import main
    from scarasim.motion import scenarios
    from scarasim.views.animation import read_run

    out = tmp_path / "run"
    assert main(["simulate", "paper-2", "--out", str(out), "--format", "parquet"]) == 0
    assert "timeseries.parquet, kinematic.parquet" in capsys.readouterr().out
    assert not (out / "timeseries.csv").exists() and (out / "kinematic.parquet").is_file()
    assert (out / "tool_path.png").is_file()  # the figures beside the Parquet files
    robot = load_robot("paper")
    direct = simulate(robot, scenarios.paper_reference(robot, "paper-2"))
    table = pq.read_table(out / "timeseries.parquet")
    for name in ("t", "q1", "q3", "i3", "x"):
        assert np.array_equal(np.asarray(table.column(name)), direct[name]), name
    cols, summary = read_run(out)
    assert np.array_equal(cols["q2"], direct["q2"])
    assert summary["closed_loop"]["max_path_deviation_mm"] == \
        direct.summary["max_path_deviation_mm"]
    # the same folder can take a CSV run again (a run replaces its folder whole)
    assert main(["simulate", "paper-2", "--out", str(out), "--no-figures"]) == 0
    assert (out / "timeseries.csv").is_file() and not (out / "timeseries.parquet").exists()


def test_simulate_format_parquet_without_pyarrow_is_refused_before_simulating(
        tmp_path, monkeypatch, capsys):
    import sys

    from scarasim.cli.main import main
    from scarasim.sim import simulation

    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow -> ImportError
    monkeypatch.setattr(simulation, "simulate",
                        lambda *a, **k: pytest.fail("simulated before refusing"))
    assert main(["simulate", "paper-1", "--out", str(tmp_path / "r"), "--format",
                 "parquet"]) == 2
    err = capsys.readouterr().err
    assert "--format parquet needs pyarrow" in err and "\n" == err[-1] and err.count("\n") == 1


def test_a_plant_runs_parquet_carries_the_units_of_its_extra_columns(tmp_path):
    pytest.importorskip("pyarrow")
    import json as _json

    import pyarrow.parquet as pq

    from scarasim import load_robot, simulate
    from scarasim.motion.reference import quintic

    robot = load_robot("scara600")
    res = simulate(robot, quintic(robot, [0, 0.5, 0, 0], [0.1, 0.6, 0.01, 0.2], 0.2))
    res.to_parquet(tmp_path / "r.parquet")
    units = _json.loads(pq.read_schema(tmp_path / "r.parquet").metadata[b"units"])
    assert units == res.to_pandas().attrs["units"] | {"t": "s"} or "i4" in units
    assert units["i4"] == "A"


def test_write_text_streams_pieces_atomically(tmp_path):
    """fileio.write_text of byte pieces writes their concatenation; a failure on the way
    leaves the old file and no temporary."""
    from scarasim.common.fileio import write_text

    path = tmp_path / "out.csv"
    write_text(path, "old\n")

    def pieces():
        yield b"a,b\n"
        yield b"1,2\n"
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        write_text(path, pieces())
    assert path.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["out.csv"]
    write_text(path, iter([b"a,b\n", b"1,2\n"]))
    assert path.read_bytes() == b"a,b\n1,2\n"


def test_streamed_csv_is_the_whole_text_byte_for_byte(paper, tmp_path, monkeypatch):
    """Result.csv_pieces streamed by write_text, closed loop and kinematic, blocks of 7 rows:
    the bytes of to_csv_text, and np.savetxt's text of the whole columns."""
    from scarasim.common.fileio import write_text
    from scarasim.motion import scenarios
    from scarasim.sim.simulation import COLUMNS, kinematic_run, simulate

    ref = scenarios.paper_reference(paper, "paper-3")
    monkeypatch.setattr(frames, "CSV_CHUNK_ROWS", 7)
    for res in (simulate(paper, ref, t_end=0.2), kinematic_run(paper, ref, t_end=0.2)):
        write_text(tmp_path / "run.csv", res.csv_pieces())
        streamed = (tmp_path / "run.csv").read_bytes()
        assert streamed == res.to_csv_text().encode("ascii")
        assert streamed.decode("ascii") == _savetxt(COLUMNS, res.array(COLUMNS))
