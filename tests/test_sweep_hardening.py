"""Hardening of studies: damaged study folders, refused durations and variants, unreadable
study files -- each a one-line error (or a warning) naming the file and the way out."""

from __future__ import annotations

from pathlib import Path

import pytest

from scarasim.jobs import sweep
from scarasim.jobs.sweep import StudyError, store
from test_sweep import PAPER_STUDY, cli_run, write

# the small study of test_sweep with its first parameter only: two runs
STUDY = PAPER_STUDY.split('[[parameter]]\nkey = "controller.kp.1"')[0]
METRICS = ["max_path_deviation_mm", "peak_current_a.1", "final_error_d3_m"]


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
    schema = store.results_schema(["drives.1.gear_ratio"], METRICS)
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


# --------------------------------------------------------------------------- item 2


def scenario_study(tmp_path, scenario_lines: str, kind: str = "paper") -> Path:
    head = STUDY.split("[scenario]")[0]
    tail = "[[parameter]]" + STUDY.split("[[parameter]]")[1]
    if kind == "motion":
        scenario_lines = ("kind = 'motion'\nfrom = [0, 1, 0, 0]\nto = [0.5, 1, 0, 0]\n"
                          + scenario_lines)
    return write(tmp_path, f"{head}[scenario]\n{scenario_lines}\n{tail}")


@pytest.mark.parametrize("kind, lines, message", [
    ("paper", "t_move = 1e-100", "[scenario] t_move = 1e-100: must be >= 0.0001 s"),
    ("paper", "mode = 'step'\nt_end = 5e-5\ndt_out = 1e-5",
     "[scenario] t_end = 5e-05: must be >= 0.0001 s"),
    ("motion", "t_move = 1e-100", "[scenario] t_move = 1e-100: must be >= 0.0001 s"),
    ("paper", "dt_out = 1e-9",
     "[scenario] dt_out = 1e-09: t_end / dt_out = 2.5e+09 output samples; at most 1e+07"),
    ("motion", "t_move = 2\nt_end = 4\ndt_out = 1e-7",
     "[scenario] dt_out = 1e-07: t_end / dt_out = 4e+07 output samples; at most 1e+07"),
])
def test_durations_below_the_floor_fail_the_dry_run(tmp_path, capsys, kind, lines, message):
    path = scenario_study(tmp_path, lines, kind)
    with pytest.raises(StudyError) as err:
        sweep.load_study(path)
    assert str(err.value) == f"{path}: {message}"
    code, _, err = cli_run(capsys, "sweep", path, "--dry-run")
    assert code == 2 and message in one_line_error(err, "sweep")


def test_durations_at_the_floor_run(tmp_path):
    from scarasim.jobs.sweep import study as study_module

    assert study_module.MIN_DURATION_S == 1e-4
    path = scenario_study(tmp_path, "t_move = 1e-4\nt_end = 0.2\ndt_out = 1e-3")
    outcome = sweep.run_study(sweep.load_study(path), tmp_path / "out", workers=1,
                              progress=False)
    assert (outcome.computed, outcome.failed) == (2, 0)


def with_values(text: str, values: str) -> str:
    return text.replace("values = [60, 120]", values)


def test_dry_run_checks_every_planned_variant_on_the_robot_file(tmp_path, capsys):
    path = write(tmp_path, with_values(STUDY, "values = [-30, 90]"))
    code, out, err = cli_run(capsys, "sweep", path, "--dry-run")
    assert code == 0
    assert err == (f"scarasim sweep: warning: {path}: the robot file refuses 1 of the 2 "
                   "planned variants (they are recorded as failed runs); first: run 0 "
                   "(drives.1.gear_ratio = -30): "
                   f"{sweep.load_study(path).robot.source} (modified): "
                   "[drives.1] gear_ratio = -30.0: must be > 0\n")
    good = write(tmp_path, STUDY, "good.toml")
    code, out, err = cli_run(capsys, "sweep", good, "--dry-run")
    assert code == 0 and err == ""
    assert "  robot file: accepts each of the 2 planned variants\n" in out


def test_a_study_whose_every_variant_is_refused_fails_before_any_run(tmp_path, capsys):
    path = write(tmp_path, with_values(STUDY, "values = [-30, -60]") +
                 "[[parameter]]\nkey = 'controller.kp.1'\nvalues = [300, 600]\n")
    out = tmp_path / "out"
    for args in (("--dry-run",), ("--out", out)):
        code, _, err = cli_run(capsys, "sweep", path, *args)
        assert code == 2
        assert (f"{path}: [[parameter]]: the robot file refuses each of the 4 planned "
                "variants, so every run would fail; first: run 0 (drives.1.gear_ratio = -30, "
                "controller.kp.1 = 300): ") in one_line_error(err, "sweep")
        assert err.rstrip().endswith("[drives.1] gear_ratio = -30.0: must be > 0")
    assert not out.exists()


def test_random_study_checks_the_ends_of_its_ranges(tmp_path, capsys):
    random = STUDY.replace('name = "small"', 'method = "random"\nsamples = 3')
    path = write(tmp_path, with_values(random, "range = [-30, 120]"))
    study = sweep.load_study(path)
    check = sweep.check_variants(study, sweep.plan_runs(study))
    assert (check.checked, check.refused) == (2, 1)
    assert check.first.startswith("range end (drives.1.gear_ratio = -30): ")
    code, _, err = cli_run(capsys, "sweep", path, "--dry-run")
    assert code == 0 and "refuses 1 of the 2 range ends (samples near them are recorded " \
        "as failed runs); first: range end (drives.1.gear_ratio = -30)" in err
    # two parameters: the four corners of the box
    path = write(tmp_path, with_values(random, "range = [-30, -10]") +
                 "[[parameter]]\nkey = 'controller.kp.1'\nrange = [100, 200]\n", "r2.toml")
    code, _, err = cli_run(capsys, "sweep", path, "--dry-run")
    assert code == 2 and "refuses each of the 4 range ends, so every run would fail" in err


def test_a_large_grid_is_checked_at_its_edges(tmp_path, monkeypatch):
    from scarasim.jobs.sweep import variants

    monkeypatch.setattr(variants, "CHECK_LIMIT", 5)
    path = write(tmp_path, with_values(STUDY, "values = [60, 90, 120]") +
                 "[[parameter]]\nkey = 'controller.kp.1'\nvalues = [300, 600, -1]\n")
    study = sweep.load_study(path)
    check = sweep.check_variants(study, sweep.plan_runs(study))
    # each value once beside the first values of the others (60 with 300, 600, -1; 90 and
    # 120 with 300), and the corners (60|120 with 300|-1): 60/300 and 120/300 twice
    assert check.checked == 7 and check.refused == 2
    assert check.first.startswith("run 2 (drives.1.gear_ratio = 60, controller.kp.1 = -1): ")
    assert "variants at the edges of the grid" in check.what


# --------------------------------------------------------------------------- item 6


@pytest.mark.parametrize("content, where", [
    (b"\xff\xfe[\x00s\x00t\x00u\x00d\x00y\x00]\x00", "byte 0xff at position 0"),  # UTF-16
    ('[study]\nname = "café"\n'.encode("latin-1"), "byte 0xe9 at position 19"),
    (bytes(range(256)), "byte 0x80 at position 128"),
])
def test_a_study_file_that_is_not_utf8_text_is_named(tmp_path, capsys, content, where):
    path = tmp_path / "study.toml"
    path.write_bytes(content)
    expected = (f"{path}: not a text (UTF-8) file ({where}); a study file is TOML text: "
                "save it as UTF-8")
    with pytest.raises(StudyError) as err:
        sweep.load_study(path)
    assert str(err.value) == expected
    for args in (("sweep", path, "--dry-run"),
                 ("tune", path, "--params", "controller.kp.1", "--objective",
                  "max_path_deviation_mm")):
        code, _, err = cli_run(capsys, *args)
        assert code == 2 and err == f"scarasim {args[0]}: error: {expected}\n"
