"""simulate()'s lean Result (issue 15): the derived columns computed on first access or a
block of rows at a time give the same bits as the whole-table computation they replaced; the
summary's metrics are computed when it is first read, from the same numbers; the maximum
path deviation's pruned search equals the largest of all distances."""

from __future__ import annotations

import gc
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scarasim.model.kinematics import tool_pose
from scarasim.motion import scenarios
from scarasim.sim import kernel, metrics, simulation
from scarasim.sim.run_columns import LazySummary, RunColumns
from scarasim.sim.simulation import COLUMNS, simulate


@pytest.fixture(scope="module")
def run(paper):
    ref = scenarios.paper_reference(paper, "paper-3")
    return paper, ref, simulate(paper, ref, t_end=3.0)


def _eager(robot, ref, res) -> dict[str, np.ndarray]:
    """The columns as the code before computed them, from the states, whole: Reference.evaluate
    for the reference, kernel.outputs for the voltages and forces, tool_pose of all rows."""
    t = np.array(res.t)
    Y = res.columns.states
    qr, qdr, _ = ref.evaluate(t)
    P = kernel.pack(robot, rotor_coupling=True)
    V, Q = kernel.outputs(t, Y, P, np.ascontiguousarray(ref.breaks, dtype=float),
                          np.ascontiguousarray(ref.coefs, dtype=float))
    q = np.column_stack([Y[:, 0], Y[:, 1], Y[:, 2], qr[:, 3]])
    pose = tool_pose(robot, q)
    cols = {"t": t}
    for j in range(4):
        cols[f"q{j + 1}"], cols[f"q{j + 1}_ref"] = q[:, j], qr[:, j]
        cols[f"qd{j + 1}"] = Y[:, 3 + j] if j < 3 else qdr[:, 3]
    for j in range(3):
        cols[f"i{j + 1}"], cols[f"v{j + 1}"], cols[f"tau{j + 1}"] = Y[:, 6 + j], V[:, j], Q[:, j]
    cols.update({n: pose[:, k] for k, n in enumerate(("x", "y", "z", "phi"))})
    return cols


def test_lazy_columns_are_the_eager_ones_bit_for_bit(run):
    robot, ref, res = run
    assert isinstance(res.columns, RunColumns) and list(res.columns) == COLUMNS
    assert res.columns._groups == {}  # nothing derived before it is asked for
    want = _eager(robot, ref, res)
    for name in reversed(COLUMNS):  # any order of first access
        np.testing.assert_array_equal(res[name], want[name], err_msg=name)
        assert not res[name].flags.writeable
    assert res["x"] is res["x"]  # computed once


@settings(max_examples=25, deadline=None)
@given(start=st.integers(0, 3000), length=st.integers(0, 700),
       names=st.lists(st.sampled_from(COLUMNS), min_size=1, max_size=8))
def test_a_block_of_rows_is_the_columns_rows(paper, start, length, names):
    """Rows computed for a block alone (as the CSV writer asks) equal the whole columns'."""
    ref = scenarios.paper_reference(paper, "paper-3")
    res = simulate(paper, ref, t_end=3.0)
    fresh = RunColumns(COLUMNS, paper, ref, res.t, res.columns.states,
                       kernel.pack(paper, rotor_coupling=True))
    block = fresh.block(names, start, start + length)
    assert fresh._groups == {}  # a block keeps nothing
    want = np.column_stack([res[n][start:start + length] for n in names])
    np.testing.assert_array_equal(block, want.reshape(block.shape))


def test_the_summary_is_computed_when_read_from_the_same_numbers(run, monkeypatch):
    robot, ref, res = run
    again = simulate(robot, ref, t_end=3.0)
    calls = []
    real = simulation.summarize
    monkeypatch.setattr(simulation, "summarize", lambda *a, **k: calls.append(1) or real(*a, **k))
    lazy = simulate(robot, ref, t_end=3.0)
    assert calls == [] and isinstance(lazy.summary, LazySummary)
    assert lazy.summary["success"] is True and calls == [1]
    dict(lazy.summary), repr(lazy)
    assert calls == [1]  # once
    # the summary of the eager table (the plain-dict path) has the same metrics
    P = kernel.pack(robot, rotor_coupling=True)
    eager = real(robot, ref, _eager(robot, ref, again), P)
    got = {k: v for k, v in dict(lazy.summary).items() if k in eager}
    assert got == simulation._plain(eager)
    assert again.columns._groups == {}  # reading the summary derived no column
    with pytest.raises(TypeError):
        lazy.summary["success"] = False  # type: ignore[index]


def test_summary_left_joint_limits_as_within_limits(paper):
    from scarasim.model.kinematics import within_limits

    q = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 9.0, 0.0, 0.0], [np.nan, 0.0, 0.0, 0.0]])
    for rows in ([0], [0, 1], [0, 2], []):
        sel = q[rows].reshape(-1, 4)
        lo = sel.min(axis=0) if len(sel) else np.full(4, np.inf)
        hi = sel.max(axis=0) if len(sel) else np.full(4, -np.inf)
        assert simulation._left_limits(paper, lo, hi) == (not np.all(within_limits(paper, sel)))


def test_a_long_run_holds_its_states_not_a_table(paper, tmp_path):
    """Memory (issue 15): after simulate() and while its summary and CSV are made, the
    Python-allocated peak stays well below states + a full float64 table of the 30 columns."""
    ref = scenarios.paper_reference(paper, "paper-3")
    simulate(paper, ref, t_end=0.1).write_csv(tmp_path / "warm.csv")  # compiled and cached
    gc.collect()
    tracemalloc.start()
    try:
        res = simulate(paper, ref, t_end=200.0)
        n = len(res.t)
        dict(res.summary)
        res.write_csv(tmp_path / "run.csv")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    states, table = n * 13 * 8, n * len(COLUMNS) * 8
    assert peak < states + 0.5 * table, (peak / 1e6, states / 1e6, table / 1e6)
    assert res.columns._groups == {}
    text = (tmp_path / "run.csv").read_text()
    assert text == res.to_csv_text() and text.count("\n") == n + 1


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 10 ** 6), crowd=st.booleans(), n_pts=st.integers(1, 300),
       nan_at=st.one_of(st.none(), st.integers(0, 299)), far=st.booleans())
def test_max_path_deviation_is_the_largest_distance(seed, crowd, n_pts, nan_at, far):
    """The pruned maximum (bounds from nearby segments, exact search only where a bound
    exceeds the largest found) equals the largest of every point's exact distance."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, 400)
    s = s ** 3 * (10 - 15 * s + 6 * s ** 2) if crowd else s  # a quintic's crowded ends
    path = np.column_stack([np.cos(3 * s), np.sin(5 * s)]) * rng.uniform(0.1, 1.0)
    pts = path[rng.integers(0, len(path), n_pts)] + rng.normal(0, 0.02, (n_pts, 2))
    if far:
        pts[rng.integers(0, n_pts)] += 50.0  # outside the grid
    if nan_at is not None and nan_at < n_pts:
        pts[nan_at, 1] = np.nan
    want = np.max(metrics.path_deviation(path, pts))
    got = metrics.max_path_deviation(path, pts)
    assert got == want or (np.isnan(got) and np.isnan(want))
    assert got == metrics.max_path_deviation(None, pts, prepared=metrics.polyline(path)) or \
        np.isnan(got)


def test_the_ideal_path_is_prepared_once_per_reference(paper):
    ref = scenarios.paper_reference(paper, "paper-1")
    first = simulation._ideal_polyline(paper, ref)
    assert simulation._ideal_polyline(paper, ref) is first
    other = scenarios.paper_reference(paper, "paper-1")  # equal, but another object
    assert simulation._ideal_polyline(paper, other) is not first
    np.testing.assert_array_equal(simulation._ideal_polyline(paper, other)[0], first[0])


def test_whole_columns_are_contiguous_copies_and_keep_nothing(run):
    from scarasim.sim.run_columns import whole_columns

    robot, ref, _ = run
    res = simulate(robot, ref, t_end=3.0)
    res["v2"]  # one group kept before: used as it is
    got = whole_columns(res.columns)
    assert list(got) == COLUMNS and set(res.columns._groups) == {"V", "Q"}
    want = _eager(robot, ref, res)
    for name in COLUMNS:
        assert got[name].flags.c_contiguous
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)


def test_the_summary_of_small_blocks_is_the_whole_runs(run, monkeypatch):
    """The summary's pass a few rows at a time (path deviation a block at a time, the
    reference and voltages filled block by block) gives the metrics of the whole columns."""
    from scarasim.sim import run_columns

    robot, ref, res = run
    P = kernel.pack(robot, rotor_coupling=True)
    whole = simulation.summarize(robot, ref, _eager(robot, ref, res), P)
    monkeypatch.setattr(run_columns, "SUMMARY_ROWS", 97)  # 3001 rows: 31 blocks, one short
    fresh = RunColumns(COLUMNS, robot, ref, res.t, res.columns.states, P)
    assert simulation.summarize(robot, ref, fresh, P) == whole
    xy = np.column_stack([res["x"], res["y"]])
    by_hand = max(np.max(metrics.path_deviation(tool_pose(robot, ref.ideal_path())[:, :2],
                                                xy[rows]))
                  for rows in (slice(0, 1500), slice(1500, None)))
    assert abs(whole["max_path_deviation_mm"] - by_hand * 1e3) < 1e-6  # 1e-9 m: the thinning


def test_a_blocks_nan_makes_the_path_deviation_nan():
    from scarasim.sim.run_columns import _max_keeping_nan

    assert _max_keeping_nan(0.0, 2.0) == 2.0 and _max_keeping_nan(3.0, 2.0) == 3.0
    assert np.isnan(_max_keeping_nan(np.nan, 2.0)) and np.isnan(_max_keeping_nan(2.0, np.nan))


def _kinematic_eager(robot, ref, t) -> dict[str, np.ndarray]:
    """A kinematic run's columns as the code before computed them, whole."""
    from scarasim.model.drives import drive_demand

    q, qd, qdd = ref.evaluate(t)
    dem = drive_demand(robot, t, q, qd, qdd)
    pose = tool_pose(robot, q)
    cols = {"t": t}
    for j in range(4):
        cols[f"q{j + 1}"] = cols[f"q{j + 1}_ref"] = q[:, j]
        cols[f"qd{j + 1}"] = qd[:, j]
    for j in range(3):
        cols[f"i{j + 1}"], cols[f"v{j + 1}"] = dem.current[:, j], dem.voltage[:, j]
        cols[f"tau{j + 1}"] = dem.tau[:, j]
    cols.update({n: pose[:, k] for k, n in enumerate(("x", "y", "z", "phi"))})
    return cols


@settings(max_examples=30, deadline=None)
@given(t_end=st.sampled_from([0.001, 0.002, 0.003, 0.05, 2.5]), start=st.integers(0, 2600),
       length=st.integers(0, 40), names=st.lists(st.sampled_from(COLUMNS), min_size=1,
                                                   max_size=6))
def test_a_kinematic_block_is_the_whole_runs_rows(paper, t_end, start, length, names):
    """A kinematic run's block, from its rows and their neighbours alone (the demand's di/dt
    differences them), equals the whole run's rows: at both ends, across the quintic's end,
    and for runs of 2 to 4 samples."""
    from scarasim.sim.run_columns import KinematicColumns

    ref = scenarios.paper_reference(paper, "paper-3")
    kin = simulation.kinematic_run(paper, ref, t_end=t_end)
    cols = kin.columns
    assert isinstance(cols, KinematicColumns)
    n = len(kin.t)
    start = min(start, n)
    block = cols.block(names, start, min(n, start + length))
    assert cols._whole is None  # a block keeps nothing
    want = _kinematic_eager(paper, ref, np.array(kin.t)) if n >= 3 else {
        c: np.asarray(kin[c]) for c in COLUMNS}
    np.testing.assert_array_equal(block, np.column_stack(
        [want[c][start:start + length] for c in names]).reshape(block.shape))
    assert list(kin.columns) == COLUMNS and not kin["v1"].flags.writeable
    np.testing.assert_array_equal(kin["tau3"], want["tau3"])
    assert kin["x"] is kin["x"]  # computed once, then kept


def test_writing_a_long_run_allocates_a_block_not_the_run(paper, tmp_path):
    """Memory (issue 15): writing a run's CSV, closed loop or kinematic, allocates about a
    block's text and arrays, the same for a run 4x as long; the derived columns stay uncomputed."""
    from scarasim.sim import frames
    from scarasim.sim.csv_format import BYTES_PER_VALUE

    ref = scenarios.paper_reference(paper, "paper-3")
    simulate(paper, ref, t_end=0.1).write_csv(tmp_path / "warm.csv")
    block = frames.CSV_CHUNK_ROWS * (len(COLUMNS) * (BYTES_PER_VALUE + 8) + 1)  # text, floats
    peaks = []
    for t_end in (50.0, 200.0):
        runs = (simulate(paper, ref, t_end=t_end), simulation.kinematic_run(paper, ref, t_end=t_end))
        for res in runs:
            gc.collect()
            tracemalloc.start()
            try:
                res.write_csv(tmp_path / "run.csv")
                peaks.append(tracemalloc.get_traced_memory()[1])
            finally:
                tracemalloc.stop()
            assert (tmp_path / "run.csv").stat().st_size > 60 * len(res.t)
        assert runs[0].columns._groups == {} and runs[1].columns._whole is None
    assert max(peaks) < 2 * block, (peaks, block)
    assert peaks[2] < 1.2 * peaks[0] and peaks[3] < 1.2 * peaks[1], peaks
