"""`scarasim fk`: the tool pose for joint values (eq. 5)."""

from __future__ import annotations

import json
import sys

from ._common import DEG, _fmt, _four_positionals, _joint_values, _numbers, _robot_arg


def register(subparsers) -> None:
    p = subparsers.add_parser("fk", help="forward kinematics: tool pose for joint values")
    _four_positionals(p, ("Q1", "Q2", "Q3", "Q4"),
                      ("theta1 (rad, or deg with --deg)", "theta2", "d3 (m)", "theta4"))
    _robot_arg(p)
    p.add_argument("--deg", action="store_true", help="angles in degrees (d3 stays in m)")
    p.add_argument("--json", action="store_true", help="print x, y, z, phi and T as JSON")
    p.set_defaults(func=cmd_fk)


def cmd_fk(args) -> int:
    from ..model.kinematics import limit_violations
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    q = _joint_values(_numbers([args.Q1, args.Q2, args.Q3, args.Q4],
                               ("Q1", "Q2", "Q3", "Q4")), args.deg)
    T = robot.fk(q)
    x, y, z = T[0, 3], T[1, 3], T[2, 3]
    phi = q[0] + q[1] + q[3]
    violations = limit_violations(robot, q)
    for v in violations:  # the pose is computed all the same: fk is defined everywhere
        print(f"scarasim fk: warning: {v} (outside the joint limits)", file=sys.stderr)
    if args.json:
        print(json.dumps({"x": x, "y": y, "z": z, "phi": phi / DEG if args.deg else phi,
                          "T": T.tolist(), "within_limits": not violations,
                          **({"violations": list(violations)} if violations else {})}))
        return 0
    unit = "deg" if args.deg else "rad"
    print(f"x = {_fmt(x)} m\ny = {_fmt(y)} m\nz = {_fmt(z)} m\n"
          f"phi = {_fmt(phi / DEG if args.deg else phi)} {unit}")
    print("T =")
    for row in T:
        print("  [" + "  ".join(f"{v: .9f}" for v in row) + "]")
    return 0
