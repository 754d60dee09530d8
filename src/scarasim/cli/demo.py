"""`scarasim demo`: the main job, the paper's three cases with figures and a summary table."""

from __future__ import annotations

import json

from ._common import _check_out_dir, _figure_args, _robot_arg
from .simulate import CASE_DPI, _run_case


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="the main job: the paper's three cases into a folder")
    _robot_arg(p)
    p.add_argument("--out", default="out", metavar="DIR",
                   help="output folder (default out); each case's folder in it is replaced "
                   "whole")
    p.add_argument("--modes", nargs="+", choices=("quintic", "step"), default=["quintic", "step"],
                   help="reference modes to run (default: both)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    _figure_args(p, CASE_DPI)
    p.set_defaults(func=cmd_demo)


def _run_dir(out, case: str, mode: str):
    return out / (case if mode == "quintic" else f"{case}-step")


def _run_dirs(out, modes):
    from ..motion import scenarios

    return [_run_dir(out, case, mode) for mode in modes for case in scenarios.PAPER_CASES]


def cmd_demo(args) -> int:
    """The main job: the paper's three cases, quintic, with figures and a summary table."""
    from pathlib import Path

    from ..views import report
    from ..views.figure_workers import FigureWorkers
    from ..motion import scenarios
    from ..common.fileio import write_text
    from ..common.progress import Bar

    out = Path(args.out)
    _check_out_dir(args.out)
    report.check_writable(out)  # before any simulation
    for run_dir in _run_dirs(out, args.modes):
        report.check_run_target(run_dir)
    rows, summaries, pending = [], {}, []
    n_runs = len(args.modes) * len(scenarios.PAPER_CASES)
    # the workers start first (their fork server imports matplotlib while this process loads
    # the robot and its kernels); figures drawn while the next case simulates; the folders
    # put in place at the end, each whole
    with FigureWorkers() as workers, Bar(n_runs, "demo", "case", enabled=not args.quiet) as bar:
        from ..model.robot import load_robot

        robot = load_robot(args.robot)
        robot.require_controller()
        try:
            for mode in args.modes:
                for case in scenarios.PAPER_CASES:
                    name = case if mode == "quintic" else f"{case} step"
                    bar.note(name)
                    ref = scenarios.paper_reference(robot, case, mode=mode)
                    closed = _run_case(robot, ref, _run_dir(out, case, mode),
                                       report.run_title(robot.name, case, mode), 1e-3,
                                       figure_format=args.figure_format, dpi=args.dpi,
                                       workers=workers, pending=pending)
                    summaries[name] = dict(closed.summary)
                    rows.append(report.table_row(name, closed.summary))
                    bar.advance()
            for run in pending:
                run.finish()
        except BaseException:
            for run in pending:
                run.abandon()
            raise
    table = "\n".join([report.TABLE_HEADER, report.TABLE_UNITS, *rows])
    note = ("closed loop (Fig. 9: PD -> +-Vs clamp -> DC motor -> transmission -> dynamics) "
            "against the kinematic run (the joints on the reference).\npath dev = largest "
            "distance of the closed-loop tool point from the kinematic tool path.")
    print(table)
    print(note)
    write_text(out / "summary.txt", table + "\n" + note + "\n")
    write_text(out / "summary.json", json.dumps(summaries, indent=2) + "\n")
    print(f"wrote {out}/summary.txt, {out}/summary.json and one folder per case")
    return 0
