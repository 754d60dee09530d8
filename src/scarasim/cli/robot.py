"""`scarasim robot show|check`: a robot's parameters and D-H table; validate a file."""

from __future__ import annotations

import json

from ._common import DEG, _Parser


def register(subparsers) -> None:
    p = subparsers.add_parser("robot", help="show or check a robot description")
    rsub = p.add_subparsers(dest="robot_command", metavar="ACTION", parser_class=_Parser)
    rsub.required = True
    ps = rsub.add_parser("show", help="print a robot's parameters and its D-H table")
    ps.add_argument("robot_ref", metavar="NAME|FILE", help="preset name or robot TOML file")
    ps.add_argument("--json", action="store_true", help="print the validated robot as JSON")
    ps.set_defaults(func=cmd_robot_show)
    pc = rsub.add_parser("check", help="validate a robot TOML file")
    pc.add_argument("file", metavar="FILE")
    pc.set_defaults(func=cmd_robot_check)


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
    print("D-H table (standard convention; the tool row is a fixed flip, see docs/model.md):")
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
        line = f"controller: {c.type.upper()}, kp = {list(c.kp)}, kd = {list(c.kd)}"
        if c.type == "pid":
            line += f", ki = {list(c.ki)}, anti-windup {c.anti_windup}"
            line += f" (kb = {list(c.kb)})" if c.anti_windup == "back-calculation" else ""
        flags = [n for n, on in (("gravity", c.gravity_feedforward),
                                 ("force", c.force_feedforward)) if on]
        print(line + (f"; feed-forward of {' and '.join(flags)}" if flags else ""))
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
    for warning in robot.warnings:
        print(f"warning: {warning}")
    if robot.warnings:
        print(f"{len(robot.warnings)} warning(s): the file is valid, but check these values")
    return 0
