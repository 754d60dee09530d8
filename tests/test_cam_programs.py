"""Hole programs: Excellon and G-code read into holes (both unit systems, both zero formats,
each canned cycle), each bad program refused with FILE:LINE, the board placement and its
fiducial fit, the tool-grouped ordering on rapid times, and a per-hole run against a run of
the whole cycle."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st

from scarasim.jobs import drilling
from scarasim.jobs.drilling import excellon, gcode, ordering
from scarasim.jobs.drilling.placement import Placement, fit_fiducials
from scarasim.jobs.drilling.program import ProgramError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def xy(program):
    return [(round(h.x * 1e3, 6), round(h.y * 1e3, 6)) for h in program.holes]  # mm


# --------------------------------------------------------------------------- Excellon


@pytest.mark.parametrize("units, zeros, x_text, want_mm", [
    ("METRIC", "TZ", "X12500", 12.5),     # TZ 3.3: the last three digits are decimals
    ("METRIC", "LZ", "X0125", 12.5),      # LZ 3.3: read from the left, 012.5
    ("INCH", "TZ", "X12500", 1.25 * 25.4),   # TZ 2.4: 1.2500 in
    ("INCH", "LZ", "X0125", 1.25 * 25.4),    # LZ 2.4: 01.25 in
    ("METRIC", "TZ", "X12.5", 12.5),       # a decimal point is read as written
])
def test_excellon_units_and_zero_formats(units, zeros, x_text, want_mm):
    p = excellon.parse(f"M48\n{units},{zeros}\nT01C0.8\n%\nT01\n{x_text}Y0\nM30\n")
    assert p.holes[0].x * 1e3 == pytest.approx(want_mm, rel=1e-12)
    assert p.units == ("mm" if units == "METRIC" else "inch")


def test_excellon_tools_carry_over_repeats_and_incremental():
    p = excellon.parse("M48\n; header\nMETRIC,TZ,000.000\nFMAT,2\nT01C0.8\nT02C1.0F200S55\n%\n"
                       "G90\nG05\nT01\nX10.0Y20.0\nX12.0\nY25.0\nR2X1.0\nT02\nG91\nX-1.0Y-1.0\nM30\n"
                       "X99Y99\n")
    assert xy(p) == [(10, 20), (12, 20), (12, 25), (13, 25), (14, 25), (13, 24)]
    assert [h.tool for h in p.holes] == [1, 1, 1, 1, 1, 2]
    assert [h.line for h in p.holes] == [11, 12, 13, 14, 14, 17]
    assert p.tools == {1: pytest.approx(0.0008), 2: pytest.approx(0.001)}
    assert all(h.depth is None for h in p.holes)  # Excellon: the job gives the depth


def test_excellon_fmat1_units_codes():
    p = excellon.parse("M48\nFMAT,1\nINCH,TZ\nT1C0.03\n%\nM71\nT1\nX1.0Y1.0\nM72\nX1.0Y1.0\n"
                       "M30\n")
    assert xy(p) == [(1.0, 1.0), (25.4, 25.4)]


EXCELLON_ERRORS = [
    ("M48\nMETRIC\nT01C0.8\n%\nX1Y1\n", 5, "before a tool is selected"),
    ("M48\nMETRIC\nT01C0.8\n%\nT01\nG85X1Y1\n", 6, "routing and slots"),
    ("M48\nMETRIC\nT01C0.8\n%\nT01\nM99\n", 6, "M99: unknown code"),
    ("M48\nMETRIC\nFOO\n%\n", 3, "unknown header command"),
    ("M48\nMETRIC\nT01C0.8\n%\nT03\n", 5, "tool not in the header's tool table"),
    ("M48\nMETRIC\nT01\n%\n", 3, "needs a diameter"),
    ("M48\nMETRIC\nT01C0.8\n%\nT01\nX1\n", 6, "no Y yet"),
    ("M48\nMETRIC,LZ\nT01C0.8\n%\nT01\nX1234567Y1\n", 6, "more digits than the format"),
    ("T01\nX1Y1\n", 1, "must start with M48"),
    ("M48\nMETRIC\nT01C0.8\n", 3, "never ends"),
]


# --------------------------------------------------------------------------- G-code


def test_gcode_each_canned_cycle_and_modal_words():
    p = gcode.parse("%\n(plate) ; comment\nG21 G90 G17\nT1 M06\nS2000 M03\n"
                    "G81 X10 Y20 R2 Z-3 F100\nX12\nG80\nG0 X50 Y50\nT2 M06\n"
                    "G82 X5 Y5 R1 Z-2 P0.5\nG83 X6 Y6 R1 Z-6 Q2\nY7\nM30\nX1\n")
    assert xy(p) == [(10, 20), (12, 20), (5, 5), (6, 6), (6, 7)]
    assert [h.tool for h in p.holes] == [1, 1, 2, 2, 2]
    assert [h.line for h in p.holes] == [6, 7, 11, 12, 13]
    assert [h.depth * 1e3 for h in p.holes] == pytest.approx([3, 3, 2, 6, 6])
    assert [h.approach * 1e3 for h in p.holes] == pytest.approx([2, 2, 1, 1, 1])
    assert [h.dwell for h in p.holes] == [None, None, 0.5, None, None]
    assert [h.peck for h in p.holes] == [None, None, None, pytest.approx(0.002),
                                         pytest.approx(0.002)]


def test_gcode_inch_and_incremental():
    # G91: X, Y step; R from the initial height (10 mm above Z0), Z from R
    p = gcode.parse("G20 G91\nT1 M06\nG81 X1 Y1 R-0.3 Z-0.2\nX1\n", initial_z=0.01)
    assert xy(p) == [(25.4, 25.4), (50.8, 25.4)]
    r = 0.01 - 0.3 * 0.0254
    assert p.holes[0].approach == pytest.approx(r)
    assert p.holes[0].depth == pytest.approx(-(r - 0.2 * 0.0254))
    assert p.units == "inch"


GCODE_ERRORS = [
    ("G21\nG81 X1 Y1 R1 Z-1\n", 2, "before a tool is selected"),
    ("T1 M06\nG81 X1 Y1 Z-1\n", 2, "no R word yet"),
    ("T1 M06\nG81 X1 Y1 R1 Z1\n", 2, "not below the plate surface"),
    ("T1 M06\nG81 X1 Y1 R-1 Z-3\n", 2, "below the plate surface"),
    ("T1 M06\nG83 X1 Y1 R1 Z-3\n", 2, "needs a peck increment"),
    ("T1 M06\nG82 X1 Y1 R1 Z-3\n", 2, "needs a dwell"),
    ("T1 M06\nG02 X1 Y1\n", 2, "arcs are not supported"),
    ("T1 M06\nG76 X1\n", 2, "G76: unknown code"),
    ("T1 M06\nM07\n", 2, "M07: unknown code"),
    ("G21\nM06\n", 2, "a tool change without a tool"),
    ("T1 M06\nG81 X1 Y1 R1 Z-1 L3\n", 2, "repeat counts"),
    ("T1 M06\n(open comment\n", 2, "unbalanced parenthesis"),
    ("T1 M06\nG91\nG81 X1 Y1 R-1 Z-1\n", 3, "needs the initial height"),
]


@pytest.mark.parametrize("source, text, line, what",
                         [("b.drl", *e) for e in EXCELLON_ERRORS]
                         + [("p.nc", *e) for e in GCODE_ERRORS])
def test_program_errors_name_the_line(source, text, line, what):
    parse = excellon.parse if source.endswith(".drl") else gcode.parse
    with pytest.raises(ProgramError, match=rf"^{re.escape(source)}:{line}: .*{what}"):
        parse(text, source=source)


# --------------------------------------------------------------------------- placement


@given(x=st.floats(-0.5, 0.5), y=st.floats(-0.5, 0.5), angle=st.floats(-3.1, 3.1))
def test_fiducial_fit_recovers_a_rigid_placement(x, y, angle):
    truth = Placement(origin=(x, y), rotation_rad=angle)
    nominal = np.array([[0.0, 0.0], [0.08, 0.0], [0.0, 0.05]])
    fit = fit_fiducials(nominal, truth.apply(nominal))
    assert math.remainder(fit.rotation_rad - angle, 2 * math.pi) == pytest.approx(0, abs=1e-9)
    assert fit.origin == pytest.approx((x, y), abs=1e-12)
    assert max(fit.residuals_m) < 1e-12


def test_fiducial_fit_reports_its_residual():
    # two marks 80 mm apart measured 80.2 mm apart: 0.1 mm left at each end
    fit = fit_fiducials([[0, 0], [0.08, 0]], [[0.2, 0.1], [0.2, 0.1802]])
    assert math.degrees(fit.rotation_rad) == pytest.approx(90.0)
    assert fit.residuals_m == pytest.approx((1e-4, 1e-4), abs=1e-12)
    assert fit.as_dict()["fiducial_rms_residual_mm"] == pytest.approx(0.1)


def test_placement_by_hand():
    p = Placement(origin=(1.0, 2.0), rotation_rad=math.pi / 2)
    np.testing.assert_allclose(p.apply([[1.0, 0.0], [0.0, 1.0]]), [[1.0, 3.0], [0.0, 2.0]],
                               atol=1e-15)


# --------------------------------------------------------------------------- ordering


def test_rapid_times_by_hand():
    # trapezoid, v = 1, a = 2: d = 0.25 is a triangle, 2 sqrt(d / a); d = 2 reaches v: d/v + v/a
    q = np.array([[0.0, 0.0], [0.25, 0.1], [2.0, 0.0]])
    t = ordering.rapid_time_matrix(q, [1.0, 1.0], [2.0, 2.0], "trapezoidal")
    assert t[0, 1] == pytest.approx(2 * math.sqrt(0.25 / 2))
    assert t[0, 2] == pytest.approx(2.0 + 0.5)
    assert np.all(np.diag(t) == 0) and np.array_equal(t, t.T)


@pytest.mark.parametrize("profile", ["trapezoidal", "quintic"])
def test_rapid_times_along_a_route_are_the_matrix_entries(profile):
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, (40, 2))
    q[7] = q[6]  # a move of zero length
    route = [0, *rng.permutation(np.arange(1, 40)), 0]
    limits = ([1.0, 1.5], [2.0, 3.0], profile)
    cost = ordering.rapid_time_matrix(q, *limits)
    along = ordering.rapid_times_along(q, route, *limits)
    assert np.array_equal(along, cost[route[:-1], route[1:]])
    assert ordering.rapid_times_along(q, [4], *limits).shape == (0,)


def test_the_given_order_plans_without_the_matrix_of_all_moves(monkeypatch):
    job = drilling.load_job(EXAMPLES / "drill_job.toml")
    want = drilling.plan_cycle(job, order="given")

    def refuse(*args):
        raise AssertionError("the given order built the (n, n) matrix")

    monkeypatch.setattr(ordering, "rapid_time_matrix", refuse)
    plan = drilling.plan_cycle(job, order="given")
    assert plan.order == want.order == tuple(h.number for h in job.holes)
    assert plan.given_rapid_time_s == want.given_rapid_time_s > 0
    with pytest.raises(AssertionError, match="matrix"):
        drilling.plan_cycle(job, order="shortest")


@pytest.mark.parametrize("n, end", [(30, None), (30, 5), (300, None), (300, 7)])
def test_ordering_is_a_permutation_never_worse_than_nn_and_beats_old_2opt(n, end):
    rng = np.random.default_rng(n)
    q = rng.uniform(-1, 1, (n, 2))
    cost = ordering.rapid_time_matrix(q, [1.0, 1.5], [2.0, 3.0], "trapezoidal")
    route = ordering.order_route(cost, 0, end)
    want = [k for k in range(n) if k not in (0, end)]
    assert sorted(route) == want
    full = [0, *route] + ([end] if end is not None else [])
    nn = ordering._nearest_neighbour(ordering._with_free_end(cost) if end is None else cost,
                                     0, n if end is None else end)
    nn_cost = ordering.path_cost(ordering._with_free_end(cost) if end is None else cost, nn)
    assert ordering.path_cost(cost, full) <= nn_cost + 1e-9
    old = drilling.shortest_order(cost, start=0, end=end) if n <= 30 else None
    if old is not None:  # the old full 2-opt: within 3 % of it on small routes
        assert ordering.path_cost(cost, full) <= 1.03 * drilling.route_cost(cost, old, start=0,
                                                                            end=end)


def test_ordering_on_a_line_is_the_sorted_order():
    xs = np.array([0.0, 0.5, 0.1, 0.4, 0.2, 0.3])
    q = np.column_stack([xs, np.zeros_like(xs)])
    cost = ordering.rapid_time_matrix(q, [1.0, 1.0], [2.0, 2.0], "quintic")
    assert ordering.order_route(cost, 0) == [2, 4, 5, 3, 1]


# --------------------------------------------------------------------------- jobs


def write_job(tmp_path, program_name, program_text, extra=""):
    (tmp_path / program_name).write_text(program_text)
    job = f'''robot = "paper"
program = "{program_name}"
home = [0.26, -0.09]
order = "shortest"
tool_change_time = 2.0
{extra}
[plate]
surface_z = -0.045
safe_z = -0.035
[drilling]
feed = 0.01
dwell = 0.3
depth = 0.004
[rapid]
velocity_scale = 0.8
acceleration_scale = 0.5
settle = 0.05
[thrust]
force = 4.0
per_feed = 100.0
reference_diameter = 0.001
[controller]
type = "pid"
'''
    (tmp_path / "job.toml").write_text(job)
    return tmp_path / "job.toml"


DRL = ("M48\nMETRIC,TZ\nT01C0.5\nT02C2.0\n%\nT01\nX0Y0\nX20.0\nT02\nX20.0Y20.0\nX0Y20.0\n"
       "M30\n")


def test_excellon_job_places_groups_and_scales_thrust(tmp_path):
    path = write_job(tmp_path, "b.drl", DRL, '[board]\norigin = [0.24, -0.04]\n'
                     'rotation_deg = 90.0\n[[tools]]\ntool = 2\ndepth = 0.006\n')
    job = drilling.load_job(path)
    assert [(round(h.x, 12), round(h.y, 12)) for h in job.holes] == [
        (0.24, -0.04), (0.24, -0.02), (0.22, -0.02), (0.22, -0.04)]
    assert [h.depth for h in job.holes] == [0.004, 0.004, 0.006, 0.006]
    assert [(t.number, t.force, t.per_feed) for t in job.tools] == [
        (1, pytest.approx(2.0), pytest.approx(50.0)), (2, pytest.approx(8.0),
                                                        pytest.approx(200.0))]
    plan = drilling.plan_cycle(job)
    assert [job.holes[n - 1].tool for n in plan.order] == [1, 1, 2, 2]  # groups kept
    assert plan.n_tool_changes == 1
    assert plan.time_split_s["tool_change"] == 2.0
    assert sum(plan.time_split_s.values()) == pytest.approx(plan.reference.breaks[-1])
    assert [s.thrust for s in plan.segments[:4]] == [(pytest.approx(2.0), pytest.approx(50.0))] \
        * 2 + [(pytest.approx(8.0), pytest.approx(200.0))] * 2


def test_gcode_peck_plan_goes_down_in_steps(tmp_path):
    path = write_job(tmp_path, "p.nc", "G21\nT1 M06\nG83 X0 Y0 R2 Z-6 Q2.5\n",
                     '[board]\norigin = [0.27, 0.0]\n')
    job = drilling.load_job(path)
    plan = drilling.plan_cycle(job)
    q, _, _ = plan.reference.evaluate(np.linspace(0, plan.holes[0].t_dwell_end, 4001))
    d3 = q[:, 2] - job.d3_surface
    # feed to 0.5, back to R (-2 mm), to 0.5, feed to 3.0, back, ... bottom 6 mm
    assert d3.max() == pytest.approx(0.006)
    ups = np.flatnonzero((d3[1:] < d3[:-1] - 1e-9) & (d3[:-1] > 0.0))
    assert len(ups) > 0
    assert plan.time_split_s["retract"] > 0.1


@pytest.mark.parametrize("program_name, text, extra, what", [
    ("b.drl", DRL, '[board]\norigin = [0.9, 0.0]\n', r"b\.drl:7: hole 1 .*outside the "
     "workspace"),
    ("p.nc", "T1 M06\nG81 X0 Y0 R2 Z-80\n", '[board]\norigin = [0.27, 0.0]\n',
     r"p\.nc:2: hole 1 .*beyond the quill stroke"),
    ("p.nc", "T1 M06\nG81 X0 Y0 R20 Z-1\n", '[board]\norigin = [0.27, 0.0]\n',
     r"p\.nc:2: hole 1: the R plane .*above the safe height"),
    ("b.drl", DRL, '[board]\norigin = [0.24, 0.0]\n[[tools]]\ntool = 9\n',
     r"\[\[tools\]\] tool = 9: the program uses tools \[1, 2\]"),
    ("b.drl", DRL, '[board]\norigin = [0.24, 0.0]\n[[tools]]\ntool = 2\nforce = 30.0\n',
     r"tool T02 force = 30 N .* more than the quill drive can push"),
    ("b.drl", DRL, '[board]\norigin = [0.24, 0.0]\n[[fiducials]]\nnominal = [0, 0]\n'
     'measured = [0, 0]\n[[fiducials]]\nnominal = [0.01, 0]\nmeasured = [0.01, 0]\n',
     r"\[board\]: give origin and rotation_deg or \[\[fiducials\]\], not both"),
    ("b.drl", "M48\nMETRIC\nT01C1\n%\nT01\nX1Y1\nM12\n", "", r"b\.drl:7: M12: unknown code"),
])
def test_bad_program_jobs_are_refused_before_simulating(tmp_path, program_name, text, extra,
                                                        what):
    path = write_job(tmp_path, program_name, text, extra)
    with pytest.raises(drilling.JobError, match=what):
        drilling.load_job(path)


def test_examples_load_with_their_holes():
    board = drilling.load_job(EXAMPLES / "pcb_board_job.toml")
    assert len(board.holes) == 256 and [t.number for t in board.tools] == [1, 2, 3, 4]
    bracket = drilling.load_job(EXAMPLES / "part_bracket_job.toml")
    assert len(bracket.holes) == 71 + 1 + 4 + 3 and bracket.placement.residuals_m
    assert max(bracket.placement.residuals_m) < 1e-4  # the two marks fit within 0.1 mm


def test_per_hole_run_agrees_with_the_whole_cycle():
    """The joins: each hole simulated from rest at the end of the previous dwell gives the
    errors of one run of the whole cycle (the example, 10 holes)."""
    job = drilling.load_job(EXAMPLES / "drill_job.toml")
    whole = drilling.simulate_job(job)
    per = drilling.simulate_job(dataclasses.replace(job, simulation="per-hole"))
    assert per.success and per.summary["n_segments"] == 11
    for a, b in zip(whole.holes, per.holes):
        assert a.number == b.number
        assert b.xy_error_mm == pytest.approx(a.xy_error_mm, abs=1e-6)  # 1 nm
        assert b.depth_error_mm == pytest.approx(a.depth_error_mm, abs=1e-4)  # 0.1 um
    assert per.summary["max_join_error_mm"] < 1e-4
    assert per.summary["max_join_depth_error_mm"] < 0.005
    assert per.summary["cycle_time_s"] == whole.summary["cycle_time_s"]
    # the whole run starts at home with no current (the quill first sags), per-hole at rest
    assert per.summary["peak_current_a"] == pytest.approx(whole.summary["peak_current_a"],
                                                          rel=1e-2)
    assert per.summary["supply_energy_j"] == pytest.approx(whole.summary["supply_energy_j"],
                                                           rel=1e-3)


def test_the_fast_join_is_concatenate_bit_for_bit():
    from scarasim.jobs.drilling.plan import join
    from scarasim.motion.reference import concatenate

    plan = drilling.plan_cycle(drilling.load_job(EXAMPLES / "drill_job.toml"))
    pieces = [p for s in plan.segments for p in s.pieces]
    for got, want in ((plan.reference, concatenate(pieces)),
                      (join(plan.segments[3].pieces, kind="x"),
                       concatenate(plan.segments[3].pieces))):
        np.testing.assert_array_equal(got.breaks, want.breaks)
        np.testing.assert_array_equal(got.coefs, want.coefs)
        assert got.t_final == want.t_final
