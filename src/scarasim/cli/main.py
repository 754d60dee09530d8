"""The `scarasim` command line: a thin layer over the library.

Exit status: 0 on success, 2 on a user error (one line on stderr, no traceback), 1 when a check
(`verify`) fails.  Heavy modules are imported inside the commands that need them, so that
`scarasim fk` starts fast.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import re
import sys

from ..common.errors import ScarasimError

DEG = math.pi / 180.0


class UserError(ScarasimError):
    """A bad command-line argument found after parsing."""


# Numbers such as -1e-3, -inf or -.5 are values, not options.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$",
                              re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (usage is one `--help` away)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):  # noqa: D401
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _numbers(texts, names) -> list[float]:
    """Positional numbers, with an error that names the argument."""
    out = []
    for text, name in zip(texts, names):
        try:
            value = float(text)
        except ValueError:
            raise UserError(f"{name} = '{text}' is not a number") from None
        if not math.isfinite(value):
            raise UserError(f"{name} = '{text}' is not a finite number")
        out.append(value)
    return out


def _four_positionals(p: argparse.ArgumentParser, names, helps) -> None:
    # four separate positionals: argparse cannot format nargs=4 with a tuple metavar
    for name, text in zip(names, helps):
        p.add_argument(name, help=text)


def _robot_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="paper", metavar="NAME|FILE",
                   help="robot preset name or robot TOML file (default: paper)")


def _fmt(v: float) -> str:
    return f"{v:.10g}"


# --------------------------------------------------------------------------- commands


def cmd_robot_show(args) -> int:
    from ..model import kinematics
    from ..model.robot import load_robot

    robot = load_robot(args.robot_ref)
    if args.json:
        print(json.dumps({"name": robot.name, "source": robot.source, **robot.to_dict()},
                         indent=2, default=str))
        return 0
    g, lim = robot.geometry, robot.limits
    print(f"robot {robot.name}: {robot.description}  ({robot.source})")
    print(f"geometry: L1 = {g.L1:g} m, L2 = {g.L2:g} m, d1 = {g.d1:g} m, d4 = {g.d4:g} m")
    print("limits:   " + ", ".join(
        f"{n} [{lo / DEG:g}, {hi / DEG:g}] deg" if n != "d3" else f"d3 [{lo:g}, {hi:g}] m"
        for n, (lo, hi) in zip(("theta1", "theta2", "d3", "theta4"),
                               (lim.theta1, lim.theta2, lim.d3, lim.theta4))))
    print("D-H table (standard convention; the tool row is a fixed flip, see MODEL.md):")
    print(f"  {'joint':<7}{'theta':>8}{'d':>8}{'a':>8}{'alpha':>7}")
    for row in kinematics.dh_table(robot):
        print(f"  {row['joint']:<7}{row['theta']:>8}{row['d']:>8}{row['a']:>8}{row['alpha']:>7}")
    print("  -> T04 = [[c_phi, s_phi, 0, x], [s_phi, -c_phi, 0, y], [0, 0, -1, d1 - d3 - d4], "
          "[0, 0, 0, 1]], phi = theta1 + theta2 + theta4 (eq. 5)")
    if robot.links is None:
        print("links:    none (kinematics only)")
    else:
        lk = robot.links
        print(f"links:    main arm m1 = {lk.main_arm.mass:g} kg, r1 = {lk.main_arm.com:g} m, "
              f"J1 = {lk.main_arm.inertia:.6g} kg m^2")
        print(f"          fore arm m2 = {lk.fore_arm.mass:g} kg, r2 = {lk.fore_arm.com:g} m, "
              f"J2 = {lk.fore_arm.inertia:.6g} kg m^2")
        print(f"          quill    m3 = {lk.quill.mass:g} kg, J3 = {lk.quill.inertia:.6g} kg m^2")
    if robot.drives is not None:
        print("drives:   Vs[V]   R[ohm]  L[H]     Ke      KT      Jm        B         "
              "k        eta   Jg        stator[kg]")
        for j, d in enumerate(robot.drives, 1):
            k = f"gr={d.gear_ratio:g}" if d.gear_ratio else f"2/D={d.k:.4g}"
            print(f"  {j}       {d.Vs:<7g} {d.R:<7g} {d.L:<8.3g} {d.Ke:<7g} {d.KT:<7g} "
                  f"{d.Jm:<9.3g} {d.B:<9.3g} {k:<8} {d.efficiency:<5g} {d.Jg:<9.3g} "
                  f"{d.stator_mass:g}")
    if robot.controller is not None:
        c = robot.controller
        print(f"controller: PD, kp = {list(c.kp)}, kd = {list(c.kd)}")
    print(f"gravity:  {robot.gravity:g} m/s^2")
    return 0


def cmd_robot_check(args) -> int:
    from ..model.robot import load_robot

    robot = load_robot(args.file)
    parts = ["kinematics"]
    if robot.links is not None and robot.drives is not None:
        parts.append("dynamics")
    if robot.controller is not None:
        parts.append("closed loop")
    print(f"{args.file}: ok, robot '{robot.name}' ({', '.join(parts)})")
    return 0


def _joint_values(values, deg: bool) -> list[float]:
    q = list(values)
    if deg:
        q[0] *= DEG
        q[1] *= DEG
        q[3] *= DEG
    return q


def cmd_fk(args) -> int:
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    q = _joint_values(_numbers([args.Q1, args.Q2, args.Q3, args.Q4],
                               ("Q1", "Q2", "Q3", "Q4")), args.deg)
    T = robot.fk(q)
    x, y, z = T[0, 3], T[1, 3], T[2, 3]
    phi = q[0] + q[1] + q[3]
    if args.json:
        print(json.dumps({"x": x, "y": y, "z": z, "phi": phi / DEG if args.deg else phi,
                          "T": T.tolist()}))
        return 0
    unit = "deg" if args.deg else "rad"
    print(f"x = {_fmt(x)} m\ny = {_fmt(y)} m\nz = {_fmt(z)} m\n"
          f"phi = {_fmt(phi / DEG if args.deg else phi)} {unit}")
    print("T =")
    for row in T:
        print("  [" + "  ".join(f"{v: .9f}" for v in row) + "]")
    return 0


def cmd_ik(args) -> int:
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    x, y, z, phi = _numbers([args.X, args.Y, args.Z, args.PHI], ("X", "Y", "Z", "PHI"))
    if args.deg:
        phi *= DEG
    sols = robot.ik([x, y, z, phi], elbow=args.elbow)
    out = []
    for s in sols:
        q = [float(v) for v in s.q]
        if args.deg:
            q = [q[0] / DEG, q[1] / DEG, q[2], q[3] / DEG]
        out.append({"elbow": s.elbow, "q": q, "within_limits": s.within_limits,
                    **({"violations": list(s.violations)} if s.violations else {})})
    if args.json:
        print(json.dumps({"solutions": out}))
        return 0
    unit = "deg" if args.deg else "rad"
    for s in out:
        q = s["q"]
        flag = "within limits" if s["within_limits"] else "OUTSIDE limits: " + \
            "; ".join(s["violations"])
        print(f"elbow {s['elbow']}: theta1 = {_fmt(q[0])} {unit}, theta2 = {_fmt(q[1])} {unit}, "
              f"d3 = {_fmt(q[2])} m, theta4 = {_fmt(q[3])} {unit}  ({flag})")
    return 0


def cmd_workspace(args) -> int:
    from ..model import kinematics
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    w = kinematics.workspace(robot)
    t1lo, t1hi = w.theta1_range
    print(f"robot {robot.name}: radial range {w.r_min:.4f} .. {w.r_max:.4f} m, "
          f"vertical range z {w.z_min:.4f} .. {w.z_max:.4f} m, "
          f"theta1 sweep {t1lo / DEG:g} .. {t1hi / DEG:g} deg")
    if args.plot:
        from ..views import plotting

        plotting.save_workspace_plot(robot, args.plot)
        print(f"wrote {args.plot}")
    return 0


def cmd_drives(args) -> int:
    from ..model import drives
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    lims = drives.drive_limits(robot)
    i_hold, v_hold = drives.quill_holding(robot)
    print(f"robot {robot.name}: drive limits at the joints (from the robot file)")
    print(f"  {'drive':<7}{'no-load speed':>18}{'stall force':>16}{'stall current':>16}")
    for d in lims:
        print(f"  {d.joint:<7}{d.no_load_speed:>12.4g} {d.unit_speed:<5}"
              f"{d.stall_force:>10.4g} {d.unit_force:<5}{d.stall_current:>12.4g} A")
    print(f"  quill holding against gravity: current {i_hold:.4g} A, voltage {v_hold:.4g} V "
          f"(PD droop {abs(v_hold) / robot.controller.kp[2] * 1e3:.4g} mm)"
          if robot.controller else
          f"  quill holding against gravity: current {i_hold:.4g} A, voltage {v_hold:.4g} V")
    return 0


def _reference_from_args(args, robot):
    from ..motion import scenarios, trajectory

    picks = sum(x is not None for x in (args.case, args.from_q, args.reference))
    if picks != 1 or (args.from_q is None) != (args.to_q is None):
        raise UserError("give exactly one of: a CASE (" + ", ".join(scenarios.PAPER_CASES)
                        + "), --from Q1 Q2 Q3 Q4 --to Q1 Q2 Q3 Q4, or --reference FILE.csv")
    if args.case is not None:
        t_move = scenarios.T_MOVE if args.t_move is None else args.t_move
        t_end = scenarios.T_END if args.t_end is None else args.t_end
        _positive(t_move, "--t-move")
        _positive(t_end, "--t-end")
        return scenarios.paper_reference(robot, args.case, mode=args.mode, t_move=t_move,
                                         t_end=t_end), args.case
    if args.reference is not None:
        ref = trajectory.read_csv(robot, args.reference)
        if args.t_end is not None:
            _positive(args.t_end, "--t-end")
            ref = _with_t_final(ref, args.t_end)
        return ref, f"reference {args.reference}"
    q0 = _joint_values(_numbers(args.from_q, ("--from Q1", "Q2", "Q3", "Q4")), args.deg)
    q1 = _joint_values(_numbers(args.to_q, ("--to Q1", "Q2", "Q3", "Q4")), args.deg)
    t_move = 1.5 if args.t_move is None else args.t_move
    _positive(t_move, "--t-move")
    t_end = t_move + 1.0 if args.t_end is None else args.t_end
    _positive(t_end, "--t-end")
    if args.mode == "step":
        return trajectory.step(robot, q0, q1, t_final=t_end), "motion"
    if t_move > t_end:
        raise UserError(f"--t-move {t_move} s is longer than --t-end {t_end} s")
    return trajectory.quintic(robot, q0, q1, t_move, t_final=t_end), "motion"


def _with_t_final(ref, t_end):
    from dataclasses import replace

    return replace(ref, t_final=float(t_end))


def _check_out_dir(path) -> None:
    """Fail before any work when the output folder cannot be one."""
    from pathlib import Path

    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"--out {path}: exists and is not a folder")


def _positive(value, name):
    if not (math.isfinite(value) and value > 0):
        raise UserError(f"{name} must be a positive number of seconds; got {value:g}")


def _run_case(robot, ref, out_dir, title, dt_out, figures=True):
    from ..views import report
    from ..sim.simulation import kinematic_run, simulate

    closed = simulate(robot, ref, dt_out=dt_out)
    kin = kinematic_run(robot, ref, t_end=closed.t[-1], dt_out=dt_out)
    if out_dir is not None:
        report.write_run(out_dir, robot, ref, closed, kin, title=title, figures=figures)
    if not closed.success:
        raise SimulationFailed(closed.message)
    return closed


class SimulationFailed(ScarasimError):
    pass


def cmd_simulate(args) -> int:
    from ..model.robot import load_robot

    _positive(args.dt_out, "--dt-out")
    _check_out_dir(args.out)
    robot = load_robot(args.robot)
    robot.require_controller()
    ref, name = _reference_from_args(args, robot)
    mode = ref.kind
    closed = _run_case(robot, ref, args.out, f"{robot.name}: {name} ({mode})", args.dt_out,
                       figures=not args.no_figures)
    if args.json:
        print(json.dumps(dict(closed.summary)))
    else:
        from ..views import report

        print(report.TABLE_HEADER)
        print(report.TABLE_UNITS)
        print(report.table_row(name, closed.summary))
        print(f"wrote {args.out}/timeseries.csv, summary.json"
              + ("" if args.no_figures else ", figures"))
    return 0


def cmd_demo(args) -> int:
    """The main job: the paper's three cases, quintic, with figures and a summary table."""
    from pathlib import Path

    from ..views import report
    from ..motion import scenarios
    from ..common.fileio import write_text
    from ..model.robot import load_robot

    _check_out_dir(args.out)
    robot = load_robot(args.robot)
    robot.require_controller()
    out = Path(args.out)
    rows, summaries = [], {}
    for mode in args.modes:
        for case in scenarios.PAPER_CASES:
            ref = scenarios.paper_reference(robot, case, mode=mode)
            name = case if mode == "quintic" else f"{case} step"
            run_dir = out / (case if mode == "quintic" else f"{case}-step")
            closed = _run_case(robot, ref, run_dir, f"{robot.name}: {name}", 1e-3)
            summaries[name] = dict(closed.summary)
            rows.append(report.table_row(name, closed.summary))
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


# --------------------------------------------------------------------------- parser

#: Feature modules under scarasim/commands/ that add their own subcommands through
#: ``register(subparsers)``.  They import heavy modules only inside their command functions.
COMMAND_MODULES: tuple[str, ...] = ("animate", "sweep", "sweep_plot", "tune", "gui", "drill", "plan", "export", "verify")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="scarasim",
                     description="Model, simulate and verify SCARA robots driven by DC servo "
                                 "motors.  SI units (rad, m) unless --deg is given.")
    parser.add_argument("--version", action="version", version="scarasim 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("robot", help="show or check a robot description")
    rsub = p.add_subparsers(dest="robot_command", metavar="ACTION", parser_class=_Parser)
    rsub.required = True
    ps = rsub.add_parser("show", help="print a robot's parameters and its D-H table")
    ps.add_argument("robot_ref", metavar="NAME|FILE", help="preset name or robot TOML file")
    ps.add_argument("--json", action="store_true", help="print the validated robot as JSON")
    ps.set_defaults(func=cmd_robot_show)
    pc = rsub.add_parser("check", help="validate a robot TOML file")
    pc.add_argument("file", metavar="FILE")
    pc.set_defaults(func=cmd_robot_check)

    p = sub.add_parser("fk", help="forward kinematics: tool pose for joint values")
    _four_positionals(p, ("Q1", "Q2", "Q3", "Q4"),
                      ("theta1 (rad, or deg with --deg)", "theta2", "d3 (m)", "theta4"))
    _robot_arg(p)
    p.add_argument("--deg", action="store_true", help="angles in degrees (d3 stays in m)")
    p.add_argument("--json", action="store_true", help="print x, y, z, phi and T as JSON")
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("ik", help="inverse kinematics: joint values for a tool pose")
    _four_positionals(p, ("X", "Y", "Z", "PHI"),
                      ("tool x (m)", "tool y (m)", "tool z (m)", "tool angle phi (rad, or deg "
                       "with --deg)"))
    _robot_arg(p)
    p.add_argument("--elbow", choices=("pos", "neg", "both"), default="both",
                   help="branch by the sign of theta2 (default: both)")
    p.add_argument("--deg", action="store_true", help="phi in and angles out in degrees")
    p.add_argument("--json", action="store_true", help="print the solutions as JSON")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("workspace", help="reachable workspace: ranges and a top-view plot")
    p.add_argument("robot", metavar="NAME|FILE", help="preset name or robot TOML file")
    p.add_argument("--plot", metavar="FILE.png", help="draw the workspace from above")
    p.set_defaults(func=cmd_workspace)

    p = sub.add_parser("drives", help="each drive's limits at its joint (no-load speed, stall)")
    p.add_argument("robot", metavar="NAME|FILE", help="preset name or robot TOML file")
    p.set_defaults(func=cmd_drives)

    p = sub.add_parser("simulate", help="closed-loop simulation of a paper case or a motion",
                       description="Simulate the closed loop of the paper's Fig. 9 and the "
                       "kinematic run; write DIR/timeseries.csv, DIR/kinematic.csv, "
                       "DIR/summary.json and figures.")
    p.add_argument("case", nargs="?", metavar="CASE", help="paper-1, paper-2 or paper-3")
    p.add_argument("--from", dest="from_q", nargs=4, metavar=("Q1", "Q2", "Q3", "Q4"),
                   help="start configuration (rad, rad, m, rad; degrees with --deg)")
    p.add_argument("--to", dest="to_q", nargs=4, metavar=("Q1", "Q2", "Q3", "Q4"),
                   help="end configuration")
    p.add_argument("--reference", metavar="FILE.csv",
                   help="joint samples with header t,q1,q2,q3,q4 (SI), interpolated smoothly")
    _robot_arg(p)
    p.add_argument("--mode", choices=("quintic", "step"), default="quintic",
                   help="quintic over --t-move then hold, or a set-point step (default quintic)")
    p.add_argument("--t-move", type=float, help="quintic duration, s (default 1.5)")
    p.add_argument("--t-end", type=float, help="simulated time, s (default 2.5 for a case)")
    p.add_argument("--dt-out", type=float, default=1e-3, help="output sample spacing, s")
    p.add_argument("--deg", action="store_true", help="--from/--to angles in degrees")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("demo", help="the main job: the paper's three cases into a folder")
    _robot_arg(p)
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    p.add_argument("--modes", nargs="+", choices=("quintic", "step"), default=["quintic", "step"],
                   help="reference modes to run (default: both)")
    p.set_defaults(func=cmd_demo)

    for name in COMMAND_MODULES:
        importlib.import_module(f"scarasim.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScarasimError as exc:
        print(f"scarasim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `scarasim ... | head`: the reader left; nothing to report
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:  # a folder that is a file, a full disk, no permission ...
        where = f": {exc.filename}" if exc.filename else ""
        print(f"scarasim {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("scarasim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
