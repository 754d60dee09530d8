"""Results for notebooks: pandas DataFrames, xarray Datasets and short reprs of a run, a batch
of variants and a drilling job; a clear error when the optional packages are missing."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
import pytest

from scarasim.motion import scenarios
from scarasim.sim.simulation import COLUMNS, kinematic_run, simulate

pd = pytest.importorskip("pandas")
xr = pytest.importorskip("xarray")

EXAMPLE_JOB = Path(__file__).resolve().parents[1] / "examples" / "drill_job.toml"


@pytest.fixture(scope="module")
def run(paper):
    return simulate(paper, scenarios.paper_reference(paper, "paper-1"), dt_out=1e-3)


@pytest.fixture(scope="module")
def job_result():
    from scarasim.jobs import drilling

    return drilling.simulate_job(drilling.load_job(EXAMPLE_JOB))


# --------------------------------------------------------------------------- one run


def test_result_to_pandas_holds_every_signal_on_the_time_index(run):
    df = run.to_pandas()
    assert list(df.columns) == COLUMNS[1:]
    assert df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), run.t)
    for name in ("q1", "q3", "i1", "v3", "tau3", "x", "phi"):
        np.testing.assert_array_equal(df[name].to_numpy(), run[name])
    assert len(df) == 2501  # 0 .. 2.5 s every 1 ms
    units = df.attrs["units"]
    assert (units["t"], units["q1"], units["q3"], units["qd3"], units["i1"], units["v2"],
            units["tau1"], units["tau3"], units["x"], units["phi"]) == \
        ("s", "rad", "m", "m/s", "A", "V", "N m", "N", "m", "rad")
    assert set(units) == set(COLUMNS)
    assert df.attrs["summary"] == dict(run.summary)


def test_result_dataframe_is_a_copy(run):
    df = run.to_pandas()
    df.loc[df.index[0], "q1"] = 99.0
    df.attrs["summary"]["peak_current_a"][0] = -1.0
    assert run["q1"][0] != 99.0
    assert run.summary["peak_current_a"][0] > 0


def test_result_to_xarray_has_units_and_the_summary(run, tmp_path):
    ds = run.to_xarray()
    ds.to_netcdf(tmp_path / "run.nc", engine="scipy")  # the attributes are ones files hold
    with xr.open_dataset(tmp_path / "run.nc", engine="scipy") as back:
        np.testing.assert_array_equal(back["q1"].values, run["q1"])
        assert back["v1"].attrs["units"] == "V"
    np.testing.assert_array_equal(ds["t"].values, run.t)
    np.testing.assert_array_equal(ds["q2"].values, run["q2"])
    assert ds["t"].attrs["units"] == "s"
    assert ds["i1"].attrs["units"] == "A" and ds["tau3"].attrs["units"] == "N"
    assert set(ds.data_vars) == set(COLUMNS[1:])
    assert ds.attrs["max_path_deviation_mm"] == run.summary["max_path_deviation_mm"]
    assert ds.attrs["peak_current_a"] == list(run.summary["peak_current_a"])
    assert ds.attrs["success"] == 1 and ds.attrs["reference"] == "quintic"


def test_plain_attrs_by_hand():
    from scarasim.sim.frames import plain_attrs

    got = plain_attrs({"a": 1.5, "ok": False, "name": "x", "v": [1, 2.5], "none": None,
                       "words": ["p", "q"], "nested": {"k": 1}, "empty": []})
    assert got == {"a": 1.5, "ok": 0, "name": "x", "v": [1.0, 2.5], "words": '["p", "q"]',
                   "nested": '{"k": 1}', "empty": "[]"}


def test_result_repr_is_short_and_names_the_main_metrics(run):
    text = repr(run)
    lines = text.splitlines()
    assert lines[0] == "Result(closed-loop, success=True, 2.5 s, 2501 samples)"
    assert len(lines) == 11  # the head and the ten main metrics, no arrays
    dev = run.summary["max_path_deviation_mm"]
    assert any(line.split() == ["max_path_deviation_mm", f"{dev:.4g}"] for line in lines)
    peak = run.summary["peak_current_a"]
    assert f"[{peak[0]:.4g}, {peak[1]:.4g}, {peak[2]:.4g}]" in text
    assert "array" not in text and "mappingproxy" not in text
    page = run._repr_html_()
    assert page.startswith("<div><b>Result(closed-loop, success=True")
    assert page.count("<tr>") == 10 and "max_path_deviation_mm" in page


def test_kinematic_result_repr_has_no_metrics(paper):
    kin = kinematic_run(paper, scenarios.paper_reference(paper, "paper-2"), dt_out=1e-2)
    assert repr(kin) == "Result(kinematic, success=True, 2.5 s, 251 samples)"


# --------------------------------------------------------------------------- a batch


@pytest.fixture(scope="module")
def batch(paper):
    from scarasim.sim.batch import simulate_batch

    ref = scenarios.paper_reference(paper, "paper-3")
    return simulate_batch(paper, ref, {"controller.kp.1": [400.0, 800.0],
                                       "drives.1.gear_ratio": [80.0, 100.0]}, dt_out=5e-3)


def test_batch_to_pandas_one_row_per_variant(batch, paper):
    df = batch.to_pandas()
    assert df.index.name == "variant" and list(df.index) == [0, 1]
    assert list(df["controller.kp.1"]) == [400.0, 800.0]
    assert list(df["drives.1.gear_ratio"]) == [80.0, 100.0]
    assert df["success"].tolist() == [True, True]
    # the second variant's metrics equal its own one-by-one run
    ref = scenarios.paper_reference(paper, "paper-3")
    alone = simulate(paper.with_values({"controller.kp.1": 800.0, "drives.1.gear_ratio": 100.0}),
                     ref, dt_out=5e-3).summary
    row = df.loc[1]
    assert row["peak_current_a.1"] == pytest.approx(alone["peak_current_a"][0], rel=1e-9)
    assert row["saturated_time_s.3"] == pytest.approx(alone["saturated_time_s"][2], abs=1e-12)
    assert row["max_tool_error_mm"] == pytest.approx(alone["max_tool_error_mm"], rel=1e-9)
    assert row["supply_energy_j"] == pytest.approx(alone["supply_energy_j"], rel=1e-9)
    assert "final_error.2" in df.columns and "peak_current_a" not in df.columns


def test_batch_repr(batch):
    lines = repr(batch).splitlines()
    assert lines[0] == ("BatchResult(2 variants, 2 ok, 2.5 s, 501 samples; varied: "
                        "controller.kp.1, drives.1.gear_ratio)")
    energy = batch.metrics["supply_energy_j"]
    assert ["supply_energy_j", f"{energy.min():.4g}", "..", f"{energy.max():.4g}"] in \
        [line.split() for line in lines]
    peak = batch.metrics["peak_current_a"].max(axis=0)
    assert any(line.split(None, 2)[-1] == f"[{peak[0]:.4g}, {peak[1]:.4g}, {peak[2]:.4g}]"
               for line in lines if "peak_current_a" in line)
    assert len(lines) == 1 + len(batch.metrics)
    assert batch._repr_html_().count("<tr>") == len(batch.metrics)


# --------------------------------------------------------------------------- a drilling job


def test_job_result_to_pandas_is_the_holes_table(job_result):
    from scarasim.jobs.drilling import holes_csv_text

    df = job_result.to_pandas()
    assert df.index.name == "number"
    assert list(df.index) == [h.number for h in job_result.holes]
    first = job_result.holes[0]
    assert df.loc[first.number, "xy_error_mm"] == first.xy_error_mm
    assert df.loc[first.number, "peak_current2_a"] == first.peak_current_a[1]
    # the same table as holes.csv, read by pandas' own CSV reader
    csv = pd.read_csv(io.StringIO(holes_csv_text(job_result)), index_col="number")
    pd.testing.assert_frame_equal(df, csv, rtol=1e-8, check_dtype=False)
    assert df.attrs["units"]["xy_error_mm"] == "mm" and df.attrs["units"]["x"] == "m"
    assert df.attrs["units"]["peak_current1_a"] == "A" and set(df.attrs["units"]) == set(df)
    assert df.attrs["summary"]["cycle_time_s"] == job_result.summary["cycle_time_s"]


def test_job_result_repr(job_result):
    s = job_result.summary
    lines = repr(job_result).splitlines()
    assert lines[0] == (f"JobResult(plate-10, success=True, 10 of 10 holes ok, cycle "
                        f"{s['cycle_time_s']:.4g} s, {s['controller']})")
    assert any(line.split() == ["max_position_error_mm", f"{s['max_position_error_mm']:.4g}"]
               for line in lines)
    assert len(lines) == 9 and "HoleResult" not in repr(job_result)
    assert "<table>" in job_result._repr_html_()


# --------------------------------------------------------------------------- optional packages


@pytest.mark.parametrize("package, call", [
    ("pandas", lambda r, b, j: r.to_pandas()),
    ("pandas", lambda r, b, j: b.to_pandas()),
    ("pandas", lambda r, b, j: j.to_pandas()),
    ("xarray", lambda r, b, j: r.to_xarray()),
])
def test_missing_package_names_the_extra(monkeypatch, run, batch, job_result, package, call):
    from scarasim.common.errors import InputError

    monkeypatch.setitem(sys.modules, package, None)  # import fails as if not installed
    with pytest.raises(ImportError, match=rf"needs {package}, which is not installed: "
                       r"pip install 'scarasim\[data\]'") as caught:
        call(run, batch, job_result)
    assert isinstance(caught.value, InputError)
