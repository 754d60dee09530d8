"""A run integrated and written a chunk of output rows at a time (sim/streamed.py, issue 15's
memory target) against the whole run: the same integrator steps (states bit for bit), the same
CSV bytes (sha256) and the same summary (every number equal), at chunk boundaries anywhere,
on a reference break and on a clamp switch; memory bounded by the chunk, not the run."""

from __future__ import annotations

import hashlib
import json
import math
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import scarasim
from scarasim import cli
from scarasim.cli import simulate as cli_simulate
from scarasim.motion import scenarios, trajectory
from scarasim.sim import checks, kernel, simulation, streamed
from scarasim.sim.simulation import simulate
from scarasim.sim.streamed import simulate_to_csv

CASES = [(c, m) for c in ("paper-1", "paper-2", "paper-3") for m in ("quintic", "step")]


def _sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _same_summary(a, b) -> None:
    """Every key and number equal (NaN equal to NaN); the wall time is a measurement."""
    assert list(a) == list(b)
    for key in a:
        if key == "wall_time_s":
            continue
        x, y = np.asarray(a[key]), np.asarray(b[key])
        same = np.array_equal(x, y, equal_nan=x.dtype.kind == "f") if x.dtype.kind in "fi" \
            else a[key] == b[key]
        assert same, (key, a[key], b[key])


def _chunked_states(robot, ref, rows: int):
    """The kernel's resumable loop (rodas_start, rodas_steps) over chunks of ``rows`` output
    rows; (Y, n_accepted, n_rejected)."""
    run = checks.settings(ref, t_end=None, dt_out=1e-3, rtol=simulation.DEFAULT_RTOL,
                          atol=None, default_atol=simulation.DEFAULT_ATOL, h_max=None,
                          max_steps=5_000_000)
    P = kernel.pack(robot)
    x0, breaks, coefs = simulation.start_arrays(ref)
    t = run.t
    work = np.empty((kernel.WORK_ROWS, kernel.NX))
    kernel.rodas_start(x0, t[0], t[-1] - t[0], P, breaks, coefs, run.h_max, work)
    Y = np.empty((len(t), kernel.NX))
    Y[0] = work[kernel.ROW_X]
    for a in range(0, len(t), rows):
        status, _, _, n_acc, n_rej = kernel.rodas_steps(
            work, t[a:a + rows], 1 if a == 0 else 0, t[-1], P, breaks, coefs, run.rtol,
            run.atol, run.h_max, run.max_steps, simulation.STATE_BOUND, Y[a:a + rows])
        assert status == kernel.OK
    return Y, n_acc, n_rej


def _first_clamp_switch(res) -> int:
    """The first output row at which a drive's clamp flag changes (|v| reaches Vs)."""
    vs = np.array(simulation.supply_voltages(kernel.pack(scarasim.load_robot("paper"))))
    on = np.abs(res.array(["v1", "v2", "v3"])) >= vs * (1.0 - 1e-12)
    rows = np.nonzero(np.any(on[1:] != on[:-1], axis=1))[0]
    return int(rows[0]) + 1


@pytest.mark.parametrize("case,mode", CASES)
def test_chunked_kernel_takes_the_whole_runs_steps(paper, case, mode):
    ref = scenarios.paper_reference(paper, case, mode=mode)
    whole = simulate(paper, ref)
    # boundaries anywhere; on the reference break at 1.5 s (row 1500: a step ends there)
    sizes = [1, 7, 333, 750, 1500]
    if mode == "step":  # and on the row where a clamp switches (a step is cut short there)
        sizes += [_first_clamp_switch(whole), _first_clamp_switch(whole) - 1]
    for rows in sizes:
        Y, n_acc, n_rej = _chunked_states(paper, ref, rows)
        assert np.array_equal(Y, whole.columns.states), rows
        assert (n_acc, n_rej) == (whole.summary["n_steps"], whole.summary["n_rejected"]), rows


@pytest.mark.parametrize("case,mode", CASES)
def test_streamed_csv_and_summary_are_the_whole_runs(paper, tmp_path, case, mode):
    ref = scenarios.paper_reference(paper, case, mode=mode)
    whole = simulate(paper, ref)
    whole.write_csv(tmp_path / "whole.csv")
    for rows in (7, 1500, streamed.STREAM_ROWS):
        got = simulate_to_csv(paper, ref, tmp_path / "chunked.csv", chunk_rows=rows)
        assert got.streamed and got.success and got.n_samples == len(whole.t)
        assert _sha(tmp_path / "chunked.csv") == _sha(tmp_path / "whole.csv"), rows
        _same_summary(got.summary, whole.summary)


def test_a_long_hold_streams_the_same_bytes(paper, tmp_path):
    ref = scenarios.paper_reference(paper, "paper-3")
    whole = simulate(paper, ref, t_end=100.0)
    whole.write_csv(tmp_path / "whole.csv")
    got = simulate_to_csv(paper, ref, tmp_path / "chunked.csv", t_end=100.0)
    assert got.n_samples == 100_001 and got.t_end_s == 100.0
    assert _sha(tmp_path / "chunked.csv") == _sha(tmp_path / "whole.csv")
    _same_summary(got.summary, whole.summary)


def test_settling_found_in_any_chunk_and_a_run_that_never_moves(paper, tmp_path):
    """The settling time searched back from the last chunk: in the last chunk, in an earlier
    one, and a run whose tool never leaves its final point (settled at t = 0)."""
    ref = scenarios.paper_reference(paper, "paper-2", mode="step")
    whole = simulate(paper, ref)
    settle_row = int(round(whole.summary["settling_time_s"] / 1e-3))
    for rows in (len(whole.t) - 1, settle_row, settle_row + 1, 50, 7):  # 7: records merged
        got = simulate_to_csv(paper, ref, tmp_path / "s.csv", chunk_rows=rows)
        assert got.summary["settling_time_s"] == whole.summary["settling_time_s"], rows
    q = np.asarray(ref.q_start)
    still = trajectory.quintic(paper, q, q, 0.5, t_final=1.0)
    got = simulate_to_csv(paper, still, tmp_path / "still.csv", chunk_rows=64)
    _same_summary(got.summary, simulate(paper, still).summary)
    assert got.summary["settling_time_s"] == 0.0


def test_a_failed_run_streams_its_rows_before_the_failure(paper, tmp_path):
    ref = scenarios.paper_reference(paper, "paper-3", mode="step")
    whole = simulate(paper, ref, max_steps=50)
    assert not whole.success
    whole.write_csv(tmp_path / "whole.csv")
    got = simulate_to_csv(paper, ref, tmp_path / "chunked.csv", max_steps=50, chunk_rows=9)
    assert not got.success and got.message == whole.message
    assert got.n_samples == len(whole.t)
    assert _sha(tmp_path / "chunked.csv") == _sha(tmp_path / "whole.csv")
    _same_summary(got.summary, whole.summary)
    with pytest.raises(scarasim.SimulationError, match="more than 50 steps at t = "):
        simulate_to_csv(paper, ref, tmp_path / "raised.csv", max_steps=50,
                        raise_on_failure=True)
    assert not (tmp_path / "raised.csv").exists()  # written atomically: nothing left


def test_runs_of_other_integrators_are_written_whole(paper, tmp_path):
    """A thrust and a sampled controller keep their own loops: simulated whole, same file."""
    ref = scenarios.paper_reference(paper, "paper-1")
    data = paper.to_dict()
    data["controller"]["sample_rate"] = 2000.0
    sampled = scarasim.robot_from_dict(data, source="test")
    for robot, options in ((paper, {"thrust": (0.01, 20.0, 100.0)}), (sampled, {})):
        whole = simulate(robot, ref, **options)
        whole.write_csv(tmp_path / "whole.csv")
        got = simulate_to_csv(robot, ref, tmp_path / "got.csv", **options)
        assert not got.streamed
        assert _sha(tmp_path / "got.csv") == _sha(tmp_path / "whole.csv")
        _same_summary(got.summary, whole.summary)


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "100", None])
def test_bad_chunk_rows_is_named(paper, tmp_path, bad):
    ref = scenarios.paper_reference(paper, "paper-1")
    with pytest.raises(scarasim.InputError, match=r"chunk_rows = .*allowed a whole number of "
                                                  r"output rows >= 1 \(default 16384\)"):
        simulate_to_csv(paper, ref, tmp_path / "x.csv", chunk_rows=bad)
    assert not (tmp_path / "x.csv").exists()


def test_bad_options_are_named_as_simulate_names_them(paper, tmp_path):
    ref = scenarios.paper_reference(paper, "paper-1")
    with pytest.raises(TypeError, match="t_ned"):
        simulate_to_csv(paper, ref, tmp_path / "x.csv", t_ned=3.0)
    with pytest.raises(scarasim.InputError, match="end time"):
        simulate_to_csv(paper, ref, tmp_path / "x.csv", t_end=-1.0)
    with pytest.raises(scarasim.InputError, match="rtol"):
        simulate_to_csv(paper, ref, tmp_path / "x.csv", rtol=0.0)
    assert not (tmp_path / "x.csv").exists()


def _traced_peak(robot, ref, path, t_end, rows) -> float:
    tracemalloc.start()
    try:
        got = simulate_to_csv(robot, ref, path, t_end=t_end, chunk_rows=rows)
        assert got.success
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_grows_with_the_chunk_not_the_run(paper, tmp_path):
    """Python's peak allocations of a streamed run: 4x the run's length adds its output
    times (8 bytes a sample) and little else; the whole run's states alone are 104 bytes a
    sample.  A 4x larger chunk adds about its rows' share."""
    ref = scenarios.paper_reference(paper, "paper-3")
    simulate_to_csv(paper, ref, tmp_path / "warm.csv", t_end=0.1, chunk_rows=16)  # compiled
    rows = 2048
    short = _traced_peak(paper, ref, tmp_path / "a.csv", 20.0, rows)
    long = _traced_peak(paper, ref, tmp_path / "b.csv", 80.0, rows)
    added = 60_000
    assert long - short < 16 * added, (short, long)  # the times: 8 bytes a sample
    wide = _traced_peak(paper, ref, tmp_path / "c.csv", 80.0, 4 * rows)
    assert wide - long > 0  # the chunk is what takes the memory ...
    assert long < 8 * 80_001 + 4_000 * rows, long  # ... about 4 kB a row of it, at most
    tiny = _traced_peak(paper, ref, tmp_path / "d.csv", 20.0, 16)  # 1,250 chunks
    assert tiny < 8 * 20_001 + 64 * 8_000 + 4_000 * 16 + 300_000, tiny  # (records: 3.6 kB)


def test_cli_streams_a_long_run_without_figures(paper, tmp_path, capsys, monkeypatch):
    """simulate --no-figures of a run longer than a chunk: the same folder as the whole run's
    (timeseries.csv and kinematic.csv byte for byte, the summary's numbers)."""
    assert cli_simulate.STREAM_SAMPLES == streamed.STREAM_ROWS
    argv = ["simulate", "paper-3", "--t-end", "20", "--json"]
    calls = []
    real = streamed.simulate_to_csv
    monkeypatch.setattr(streamed, "simulate_to_csv",
                        lambda *a, **k: calls.append(real(*a, **k)) or calls[-1])
    assert cli.main(argv + ["--no-figures", "--out", str(tmp_path / "s")]) == 0
    assert len(calls) == 1 and calls[0].streamed  # the chunked path, not the whole run's
    printed = json.loads(capsys.readouterr().out)
    ref = scenarios.paper_reference(paper, "paper-3", t_end=20.0)
    whole = simulate(paper, ref)
    whole.write_csv(tmp_path / "whole.csv")
    assert _sha(tmp_path / "s" / "timeseries.csv") == _sha(tmp_path / "whole.csv")
    kin = simulation.kinematic_run(paper, ref, t_end=20.0)
    kin.write_csv(tmp_path / "kin.csv")
    assert _sha(tmp_path / "s" / "kinematic.csv") == _sha(tmp_path / "kin.csv")
    written = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert list(written) == ["title", "robot", "reference", "closed_loop"]
    _same_summary(written["closed_loop"], json.loads(json.dumps(dict(whole.summary))))
    _same_summary(printed, written["closed_loop"])


def test_cli_streamed_failure_writes_the_partial_run(tmp_path, capsys):
    out = tmp_path / "o"
    assert cli.main(["simulate", "paper-3", "--mode", "step", "--t-end", "20",
                     "--max-steps", "100", "--out", str(out), "--no-figures"]) == 2
    line = capsys.readouterr().err.strip()
    assert "simulation more than 100 steps at t = " in line and "\n" not in line, line
    data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    t_stop = float(line.split("at t = ")[1].split(" s")[0])
    assert 0.0 < data[-1, 0] <= t_stop < 2.5
    assert math.isclose(json.loads((out / "summary.json").read_text())["closed_loop"]
                        ["t_end_s"], data[-1, 0], rel_tol=1e-11)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 60), cuts=st.lists(st.integers(0, 60), max_size=5),
       seed=st.integers(0, 2**31), nan_row=st.integers(-1, 59))
def test_metrics_fed_in_chunks_equal_the_whole_runs(n, cuts, seed, nan_row):
    """metrics.accumulate fed a run's rows in any chunks gives run_metrics' numbers bit for
    bit (NaN where the whole run's are): the sums in the same order, the extremes order-free."""
    from scarasim.sim import metrics

    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(1e-4, 1e-2, n))
    Y, qr = rng.normal(size=(n, 12)), rng.normal(size=(n, 3))
    V = rng.uniform(-30.0, 30.0, size=(n, 3))
    V[rng.uniform(size=(n, 3)) < 0.3] = 24.0  # rows at the clamp
    if 0 <= nan_row < n:
        Y[nan_row, 7] = np.nan
    geom, vs, tol = np.array([[0.4, 0.3]]), np.array([[24.0, 24.0, 24.0]]), 0.2
    whole = metrics.run_metrics(t, Y[None], qr, V[None], geom, vs, tol)
    xf, yf = metrics.tool_xy(Y[-1, 0], Y[-1, 1], 0.4, 0.3)
    acc = metrics.new_accumulator()
    bounds = [0, *sorted(c for c in cuts if c < n), n]
    for a, b in zip(bounds[:-1], bounds[1:]):
        metrics.accumulate(t[a:b], Y[a:b], qr[a:b], V[a:b], 0.4, 0.3, vs[0], xf, yf, tol, acc)
    per_motor, per_run = np.full((6, 3), np.nan), np.full(4, np.nan)
    metrics.finish(acc, qr[-1], Y[-1], per_motor, per_run)
    for m, name in enumerate(metrics.PER_MOTOR):
        assert np.array_equal(per_motor[m], whole[name][0], equal_nan=True), name
    for m, name in enumerate(metrics.PER_RUN[:3]):
        assert np.array_equal(per_run[m], whole[name][0], equal_nan=True), name
    settle = t[min(int(acc[metrics.LAST_FAR]) + 1, n - 1)]
    assert settle == whole["settling_time_s"][0]
