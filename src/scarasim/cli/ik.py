"""`scarasim ik`: joint values for a tool pose, both elbow branches (eq. 10-27)."""

from __future__ import annotations

import json

from ._common import DEG, _fmt, _four_positionals, _numbers, _robot_arg


def register(subparsers) -> None:
    p = subparsers.add_parser("ik", help="inverse kinematics: joint values for a tool pose")
    _four_positionals(p, ("X", "Y", "Z", "PHI"),
                      ("tool x (m)", "tool y (m)", "tool z (m)", "tool angle phi (rad, or deg "
                       "with --deg)"))
    _robot_arg(p)
    p.add_argument("--elbow", choices=("pos", "neg", "both"), default="both",
                   help="branch by the sign of theta2 (default: both)")
    p.add_argument("--deg", action="store_true", help="phi in and angles out in degrees")
    p.add_argument("--json", action="store_true", help="print the solutions as JSON")
    p.set_defaults(func=cmd_ik)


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
