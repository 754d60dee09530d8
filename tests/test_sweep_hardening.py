"""Hardening of studies: damaged study folders, refused durations and variants, unreadable
study files -- each a one-line error (or a warning) naming the file and the way out."""

from __future__ import annotations

from pathlib import Path

import pytest

from scarasim import cli
from scarasim.jobs import sweep
from scarasim.jobs.sweep import StudyError, store

STUDY = """
[study]
name = "small"
metrics = ["max_path_deviation_mm", "peak_current_a.1"]
[scenario]
kind = "paper"
case = "paper-3"
dt_out = 5e-3
[[parameter]]
key = "drives.1.gear_ratio"
values = [60, 120]
"""


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def cli_run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(err: str, command: str) -> str:
    assert err.startswith(f"scarasim {command}: error: "), err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def truncate(path: Path, keep: int = 300) -> None:
    path.write_bytes(path.read_bytes()[:keep])


@pytest.fixture()
def finished(tmp_path):
    """A finished two-run study: (study file, folder, its rows)."""
    path = write(tmp_path, STUDY)
    out = tmp_path / "out"
    outcome = sweep.run_study(sweep.load_study(path), out, workers=1, progress=False)
    assert outcome.computed == 2
    return path, out, list(outcome.rows)


# --------------------------------------------------------------------------- item 1


def test_truncated_results_file_is_named_with_the_way_out(finished, capsys):
    path, out, _ = finished
    results = out / sweep.RESULTS_FILE
    truncate(results)
    for args in (("sweep-plot", out), ("sweep", path, "--out", out, "--resume", "--quiet")):
        code, _, err = cli_run(capsys, *args)
        assert code == 2
        err = one_line_error(err, args[0])
        assert f"{results}: damaged or truncated Parquet file" in err
        assert "move it aside and run `scarasim sweep STUDY.toml --out DIR --resume`" in err
        assert "the runs it held are computed again" in err
    assert results.read_bytes()[:4] == b"PAR1"  # left as it was: the user decides
    # the way out works: moved aside, --resume computes the two runs again
    results.rename(out / "results.parquet.bad")
    again = sweep.run_study(sweep.load_study(path), out, workers=1, resume=True,
                            progress=False)
    assert (again.computed, again.reused, again.failed) == (2, 0, 0)


def test_results_file_without_run_ids_is_not_a_results_table(finished, capsys):
    _, out, _ = finished
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"x": [1.0]}), out / sweep.RESULTS_FILE)
    code, _, err = cli_run(capsys, "sweep-plot", out)
    assert code == 2
    assert "not a results table of a study (no run_id, index columns)" in \
        one_line_error(err, "sweep-plot")


def _split_into_results_and_part(out: Path, rows: list[dict]) -> Path:
    """As a killed study leaves it: run 0 in results.parquet, run 1 in a part file."""
    schema = store.results_schema(["drives.1.gear_ratio"],
                                  ["max_path_deviation_mm", "peak_current_a.1"])
    store._write_table(out / sweep.RESULTS_FILE, rows[:1], schema)
    part = out / sweep.PARTS_DIR / "part-1-00001.parquet"
    store._write_table(part, rows[1:], schema)
    return part


def test_truncated_part_file_is_named_by_sweep_plot(finished, capsys):
    _, out, rows = finished
    part = _split_into_results_and_part(out, rows)
    assert [r["index"] for r in sweep.read_results(out)] == [0, 1]
    truncate(part)
    code, _, err = cli_run(capsys, "sweep-plot", out)
    assert code == 2
    err = one_line_error(err, "sweep-plot")
    assert f"{part}: damaged or truncated Parquet file" in err
    assert "move it aside (`scarasim sweep STUDY.toml --out DIR --resume` does it for you)" \
        in err


def test_resume_sets_a_truncated_part_file_aside_and_computes_its_runs(finished, capsys):
    path, out, rows = finished
    part = _split_into_results_and_part(out, rows)
    truncate(part)
    damaged = part.read_bytes()
    code, stdout, err = cli_run(capsys, "sweep", path, "--out", out, "--resume", "--quiet")
    assert code == 0, err
    aside = part.with_name(part.name + ".corrupt")
    assert err == (f"scarasim sweep: warning: {part}: damaged or truncated Parquet file "
                   f"(Parquet magic bytes not found in footer); set aside as {aside.name}: "
                   "the runs it held are computed again\n")
    assert aside.read_bytes() == damaged and not part.exists()
    assert "computed 1 runs" in stdout and "; 1 from before" in stdout
    final = sweep.read_results(out)
    assert [r["index"] for r in final] == [0, 1]
    assert final[0]["computed_at"] == rows[0]["computed_at"]  # kept
    # the recomputed run gives the same numbers as the lost one
    assert final[1]["max_path_deviation_mm"] == pytest.approx(rows[1]["max_path_deviation_mm"],
                                                              rel=1e-12)
