"""`scarasim simulate`: one closed-loop run (a paper case, a motion, or a CSV reference)."""

from __future__ import annotations

import json
import math

from ..common.errors import ScarasimError
from ._common import (UserError, _check_out_dir, _figure_args, _joint_values, _numbers,
                      _positive, _robot_arg)

DEFAULT_SETTLE = 1.0  # s held after a move or a CSV reference, as the paper cases hold
MAX_STEPS = 5_000_000  # simulate()'s default
FORMATS = ("csv", "mat", "parquet")
# sim.streamed.STREAM_ROWS (a run longer than a chunk is streamed), written out so that the
# parser does not import the sim package (a test checks they agree)
STREAM_SAMPLES = 16384
CASE_DPI = 110  # plotting.CASE_DPI (not imported here: matplotlib stays out of the parser)


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="closed-loop simulation of a paper case or a motion",
                       description="Simulate the closed loop of the paper's Fig. 9 and the "
                       "kinematic run; write DIR/timeseries.csv, DIR/kinematic.csv, "
                       "DIR/summary.json and figures (the time series as MATLAB files too "
                       "with --format mat, as Parquet instead of CSV with --format parquet).")
    p.add_argument("case", nargs="?", metavar="CASE", help="paper-1, paper-2 or paper-3")
    p.add_argument("--from", dest="from_q", nargs=4, metavar=("Q1", "Q2", "Q3", "Q4"),
                   help="start configuration (rad, rad, m, rad; degrees with --deg)")
    p.add_argument("--to", dest="to_q", nargs=4, metavar=("Q1", "Q2", "Q3", "Q4"),
                   help="end configuration")
    p.add_argument("--reference", metavar="FILE.csv",
                   help="joint samples with header t,q1,q2,q3,q4 (SI), interpolated smoothly; "
                   "the last sample is held for --settle")
    _robot_arg(p)
    p.add_argument("--mode", choices=("quintic", "step"), default="quintic",
                   help="quintic over --t-move then hold, or a set-point step (default quintic)")
    p.add_argument("--t-move", type=float,
                   help="quintic duration, s (default 1.5; at least MIN_DURATION_S = 1e-4 s)")
    p.add_argument("--settle", type=float, metavar="SECONDS",
                   help=f"time held after the move or after the last sample of --reference, "
                   f"for the loop to settle (default {DEFAULT_SETTLE}; a paper case: its 1.5 s "
                   "move + 1.0 s = 2.5 s)")
    p.add_argument("--t-end", type=float,
                   help="simulated time, s (default: --t-move, or the last sample of "
                   "--reference, plus --settle)")
    p.add_argument("--dt-out", type=float, default=1e-3, help="output sample spacing, s")
    p.add_argument("--max-steps", type=int, default=MAX_STEPS, metavar="N",
                   help=f"integrator steps before the run gives up (default {MAX_STEPS}); a "
                   "run that needs more is refused at once")
    p.add_argument("--deg", action="store_true", help="--from/--to angles in degrees")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder, replaced whole by the new run (a folder holding files "
                   "that no run writes is refused)")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the figures; a run of the paper's continuous loop with more "
                   "than 16,384 samples then writes its CSV while it is integrated, a chunk of "
                   "rows at a time, so only its output times grow with its length (a real "
                   "plant, a sampled controller, figures, --format mat or parquet hold the "
                   "whole run)")
    _figure_args(p, CASE_DPI)
    p.add_argument("--format", choices=FORMATS, default="csv",
                   help="csv (default): the time series as CSV; mat: also DIR/timeseries.mat "
                   "and DIR/kinematic.mat for MATLAB (one variable per column, the cell arrays "
                   "'columns' and 'units', the struct 'summary'); parquet: "
                   "DIR/timeseries.parquet and DIR/kinematic.parquet in place of the CSV files "
                   "(exact float64, units and summary in the metadata; for large runs; needs "
                   "pyarrow). `scarasim animate` reads CSV or Parquet")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_simulate)


def _end_time(args, t_last: float) -> float:
    """--t-end, or the end of the move (or of the samples) plus --settle."""
    if args.t_end is not None:
        if args.settle is not None:
            raise UserError("give --t-end or --settle, not both")
        _positive(args.t_end, "--t-end")
        return args.t_end
    settle = DEFAULT_SETTLE if args.settle is None else args.settle
    if not (math.isfinite(settle) and settle >= 0):
        raise UserError(f"--settle must be zero or a positive number of seconds; got {settle:g}")
    return t_last + settle


def _reference_from_args(args, robot):
    from ..motion import scenarios, trajectory

    picks = sum(x is not None for x in (args.case, args.from_q, args.reference))
    if picks != 1 or (args.from_q is None) != (args.to_q is None):
        raise UserError("give exactly one of: a CASE (" + ", ".join(scenarios.PAPER_CASES)
                        + "), --from Q1 Q2 Q3 Q4 --to Q1 Q2 Q3 Q4, or --reference FILE.csv")
    if args.reference is not None:
        ref = trajectory.read_csv(robot, args.reference)
        return _with_t_final(ref, _end_time(args, float(ref.breaks[-1]))), \
            f"reference {args.reference}"
    t_move = scenarios.T_MOVE if args.t_move is None else args.t_move
    _positive(t_move, "--t-move")
    t_end = _end_time(args, t_move)
    if args.case is not None:
        return scenarios.paper_reference(robot, args.case, mode=args.mode, t_move=t_move,
                                         t_end=t_end), args.case
    q0 = _joint_values(_numbers(args.from_q, ("--from Q1", "Q2", "Q3", "Q4")), args.deg)
    q1 = _joint_values(_numbers(args.to_q, ("--to Q1", "Q2", "Q3", "Q4")), args.deg)
    if args.mode == "step":
        return trajectory.step(robot, q0, q1, t_final=t_end), "motion"
    if t_move > t_end:
        raise UserError(f"--t-move {t_move} s is longer than --t-end {t_end} s")
    return trajectory.quintic(robot, q0, q1, t_move, t_final=t_end), "motion"


def _with_t_final(ref, t_end):
    from dataclasses import replace

    from ..motion.reference import check_time

    return replace(ref, t_final=check_time(t_end, "end time"))


def _run_case(robot, ref, out_dir, title, dt_out, figures=True, max_steps=MAX_STEPS,
              mat=False, figure_format="png", dpi=None, workers=None, pending=None,
              data="csv"):
    """Simulate and write the run folder; with ``pending`` (a list) the folder is put in
    place later: its report.PendingRun is appended, for the caller to finish."""
    from ..views import report
    from ..sim import simulation

    if out_dir is not None and pending is None and not (figures or mat or data != "csv") \
            and ref.t_final / dt_out >= STREAM_SAMPLES:
        return _streamed_case(robot, ref, out_dir, title, dt_out, max_steps)
    closed = simulation.simulate(robot, ref, dt_out=dt_out, max_steps=max_steps)
    if not closed.success and len(closed.t) < 2:  # failed before its first sample: no run
        raise SimulationFailed(closed.message)
    kin = simulation.kinematic_run(robot, ref, t_end=closed.t[-1], dt_out=dt_out)
    if out_dir is not None:
        run = report.start_run(out_dir, robot, ref, closed, kin, title=title,
                               figures=figures, mat=mat, fmt=figure_format, dpi=dpi,
                               workers=workers, data=data)
        if pending is None:
            run.finish()
        else:
            pending.append(run)
    if not closed.success:
        raise SimulationFailed(closed.message)
    return closed


def _streamed_case(robot, ref, out_dir, title, dt_out, max_steps):
    """_run_case of a run longer than a chunk when nothing needs the whole run (no figures,
    CSV): the closed loop written while it is integrated, a chunk of rows at a time
    (sim/streamed.py)."""
    from ..sim import simulation, streamed
    from ..views import report

    def simulate_into(path):
        closed = streamed.simulate_to_csv(robot, ref, path, dt_out=dt_out, max_steps=max_steps)
        if not closed.success and closed.n_samples < 2:  # no run: the folder is not written
            raise SimulationFailed(closed.message)
        return closed

    closed = report.write_streamed_run(
        out_dir, robot, ref, simulate_into,
        lambda t_end: simulation.kinematic_run(robot, ref, t_end=t_end, dt_out=dt_out),
        title=title)
    if not closed.success:
        raise SimulationFailed(closed.message)
    return closed


class SimulationFailed(ScarasimError):
    pass


def cmd_simulate(args) -> int:
    from ..views.report import check_run_target, run_title

    _positive(args.dt_out, "--dt-out")
    _check_out_dir(args.out)
    check_run_target(args.out)
    if args.format == "parquet":  # before any work: the run would be lost at the end
        from ..sim.frames import optional_import

        optional_import("pyarrow", "--format parquet")
    from ..views.figure_workers import FigureWorkers

    # started first: the workers' figure server imports matplotlib while this process loads the
    # robot and its kernels and simulates
    with FigureWorkers(0 if args.no_figures else None) as workers:
        from ..model.robot import load_robot

        robot = load_robot(args.robot)
        robot.require_controller()
        ref, name = _reference_from_args(args, robot)
        closed = _run_case(robot, ref, args.out, run_title(robot.name, name, ref.kind),
                           args.dt_out, figures=not args.no_figures, max_steps=args.max_steps,
                           mat=args.format == "mat", figure_format=args.figure_format,
                           dpi=args.dpi, workers=workers,
                           data="parquet" if args.format == "parquet" else "csv")
    if args.json:
        print(json.dumps(dict(closed.summary)))
    else:
        from ..views import report

        print(report.TABLE_HEADER)
        print(report.TABLE_UNITS)
        print(report.table_row(name, closed.summary))
        mat = "timeseries.mat, kinematic.mat, " if args.format == "mat" else ""
        ext = "parquet" if args.format == "parquet" else "csv"
        print(f"wrote {args.out}/timeseries.{ext}, kinematic.{ext}, {mat}summary.json"
              + ("" if args.no_figures else ", figures"))
    return 0
