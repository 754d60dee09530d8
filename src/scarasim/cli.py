"""The `scarasim` command line: a thin layer over the library.

Exit status: 0 on success, 2 on a user error (one line on stderr, no traceback), 1 when a check
(`verify`) fails.  Heavy modules are imported inside the commands that need them, so that
`scarasim fk` starts fast.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .errors import ScarasimError

DEG = math.pi / 180.0


class UserError(ScarasimError):
    """A bad command-line argument found after parsing."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (usage is one `--help` away)."""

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


def _robot_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="paper", metavar="NAME|FILE",
                   help="robot preset name or robot TOML file (default: paper)")


def _fmt(v: float) -> str:
    return f"{v:.10g}"


# --------------------------------------------------------------------------- commands


def cmd_robot_show(args) -> int:
    from . import kinematics
    from .robot import load_robot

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
    from .robot import load_robot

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
    from .robot import load_robot

    robot = load_robot(args.robot)
    q = _joint_values(_numbers(args.q, ("Q1", "Q2", "Q3", "Q4")), args.deg)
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
    from .robot import load_robot

    robot = load_robot(args.robot)
    x, y, z, phi = _numbers(args.target, ("X", "Y", "Z", "PHI"))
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
    from . import kinematics
    from .robot import load_robot

    robot = load_robot(args.robot)
    w = kinematics.workspace(robot)
    t1lo, t1hi = w.theta1_range
    print(f"robot {robot.name}: radial range {w.r_min:.4f} .. {w.r_max:.4f} m, "
          f"vertical range z {w.z_min:.4f} .. {w.z_max:.4f} m, "
          f"theta1 sweep {t1lo / DEG:g} .. {t1hi / DEG:g} deg")
    if args.plot:
        from . import plotting

        plotting.save_workspace_plot(robot, args.plot)
        print(f"wrote {args.plot}")
    return 0


# --------------------------------------------------------------------------- parser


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
    p.add_argument("q", nargs=4, metavar=("Q1", "Q2", "Q3", "Q4"),
                   help="theta1 theta2 d3 theta4 (rad, rad, m, rad; degrees with --deg)")
    _robot_arg(p)
    p.add_argument("--deg", action="store_true", help="angles in degrees (d3 stays in m)")
    p.add_argument("--json", action="store_true", help="print x, y, z, phi and T as JSON")
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("ik", help="inverse kinematics: joint values for a tool pose")
    p.add_argument("target", nargs=4, metavar=("X", "Y", "Z", "PHI"),
                   help="tool position in m and tool angle phi (rad; degrees with --deg)")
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

    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScarasimError as exc:
        print(f"scarasim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("scarasim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
