"""`scarasim drill JOB.toml`: the drilling cycle simulated and every hole measured.

Heavy modules (numpy, scipy, matplotlib, the kernel) are imported inside the command.
"""

from __future__ import annotations

import json


def cmd_drill(args) -> int:
    from ..jobs import drilling
    from ..views import drill_report
    from ..common.progress import Bar

    job = drilling.load_job(args.job)
    with Bar(2, f"drill {job.name}", "step", enabled=not args.quiet) as bar:
        bar.note("simulating the cycle")
        result = drilling.simulate_job(job, order=args.order, controller=args.controller)
        bar.advance()
        bar.note("writing the outputs")
        written = drill_report.write_outputs(result, args.out,
                                             figures=args.figures and not args.no_figures)
        bar.advance()
    if args.json:
        print(json.dumps(drilling.result_json(result)))
    else:
        _print_table(result)
        print(f"wrote {args.out}/" + ", ".join(written))
    return 0 if result.success else 1


def _print_table(result) -> None:
    s = result.summary
    print(f"job {s['job']} on robot {s['robot']}, controller {s['controller']}, "
          f"order {'-'.join(map(str, s['order']))}")
    print(f"{'hole':>4}{'x [mm]':>9}{'y [mm]':>9}{'depth':>7}{'xy err':>11}{'depth err':>11}"
          f"{'time':>8}{'peak I m1/m2/m3':>20}")
    print(f"{'':>4}{'':>9}{'':>9}{'[mm]':>7}{'[mm]':>11}{'[mm]':>11}{'[s]':>8}{'[A]':>20}")
    for h in result.holes:
        peak = "/".join(f"{v:.2f}" for v in h.peak_current_a)
        print(f"{h.number:>4}{1e3 * h.x:>9.1f}{1e3 * h.y:>9.1f}{1e3 * h.depth:>7.1f}"
              f"{h.xy_error_mm:>11.2e}{h.depth_error_mm:>+11.2e}{h.time_s:>8.3f}{peak:>20}")
    sat = "/".join(f"{100 * v:.1f}" for v in s["saturated_fraction"])
    peak = "/".join(f"{v:.2f}" for v in s["peak_current_a"])
    print(f"cycle time {s['cycle_time_s']:.3f} s (rapid moves {s['rapid_time_s']:.3f} s), "
          f"max x-y error {s['max_position_error_mm']:.3g} mm, max depth error "
          f"{s['max_depth_error_mm']:.3g} mm, peak currents {peak} A, at supply voltage "
          f"{sat} % of the cycle, supply energy {s['supply_energy_j']:.3g} J")
    tol = s["tolerance"]
    if s["success"]:
        print(f"targets met: x-y <= {tol['xy_mm']:g} mm, depth <= {tol['depth_mm']:g} mm, "
              f"supply voltage <= {100 * tol['saturation_fraction']:g} % of the cycle")
    else:
        print("targets NOT met: " + "; ".join(s["failures"]))


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "drill", help="simulate a drilling job: holes, plunge against the thrust, accuracy",
        description="Plan the drilling cycle of a job file (its [[holes]], or an Excellon or "
        "G-code program placed on the table; per hole: rapid move at safe height, approach, "
        "plunge at the feed rate against the thrust, dwell, retract; tool changes between "
        "drills), simulate it in closed loop (whole, or per hole on all cores) and measure "
        "every hole at the end of its dwell.  Writes DIR/holes.csv, DIR/summary.json (cycle "
        "time and its split), DIR/timeseries.csv, DIR/kinematic.csv and, with --figures, "
        "DIR/plate.png, DIR/workspace.png and the closed-loop set.  Exit status 0 when every "
        "target is met, 1 when one is missed (the causes are printed), 2 for a bad job or "
        "program (FILE:LINE).")
    p.add_argument("job", metavar="JOB.toml", help="drilling job file (see examples/drill_job.toml)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--order", choices=("given", "shortest"), default=None,
                   help="hole order: as listed, or nearest neighbour + 2-opt + Or-opt on the "
                        "rapid-move times, drill by drill (default: the job's 'order', else "
                        "given)")
    p.add_argument("--controller", choices=("pd", "pid"), default=None,
                   help="replace the controller type of the job (pid without ki anywhere uses "
                        "ki = [0, 0, 60000]; feed-forward flags stay as the job sets them)")
    p.add_argument("--figures", action="store_true",
                   help="also write the PNG figures (plate, workspace, closed-loop set)")
    p.add_argument("--no-figures", action="store_true",
                   help="no figures (the default; kept for scripts that pass it)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true",
                   help='print {"holes": [{"x", "y", "xy_error_mm", "depth_error_mm", '
                        '"time_s", ...}], "cycle_time_s", ...} instead of the table')
    p.set_defaults(func=cmd_drill)
