"""`scarasim workspace`: the reachable region's ranges and a top-view plot."""

from __future__ import annotations

from ._common import DEG, FIGURE_FORMATS, _figure_args, _figure_file

PLOT_SUFFIXES = tuple(f".{f}" for f in FIGURE_FORMATS)  # what matplotlib's Agg writes here


def register(subparsers) -> None:
    p = subparsers.add_parser("workspace", help="reachable workspace: ranges and a top-view plot")
    p.add_argument("robot", metavar="NAME|FILE", help="preset name or robot TOML file")
    p.add_argument("--plot", metavar="FILE.png", help="draw the workspace from above (PNG, PDF "
                   "or SVG, by the file's suffix)")
    _figure_args(p, 120, default_format=None, format_help="the format of --plot (default: "
                 "its suffix's); when given, the suffix must be the same")
    p.set_defaults(func=cmd_workspace)


def cmd_workspace(args) -> int:
    from ..model import kinematics
    from ..model.robot import load_robot

    if args.plot:
        _figure_file(args.plot, args.figure_format, "--plot")
    robot = load_robot(args.robot)
    w = kinematics.workspace(robot)
    t1lo, t1hi = w.theta1_range
    print(f"robot {robot.name}: radial range {w.r_min:.4f} .. {w.r_max:.4f} m, "
          f"vertical range z {w.z_min:.4f} .. {w.z_max:.4f} m, "
          f"theta1 sweep {t1lo / DEG:g} .. {t1hi / DEG:g} deg")
    if args.plot:
        from ..views import plotting

        plotting.save_workspace_plot(robot, args.plot, dpi=args.dpi)
        print(f"wrote {args.plot}")
    return 0
