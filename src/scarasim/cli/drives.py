"""`scarasim drives`: each drive's limits at its joint and the quill's holding current."""

from __future__ import annotations



def register(subparsers) -> None:
    p = subparsers.add_parser("drives", help="each drive's limits at its joint (no-load speed, stall)")
    p.add_argument("robot", metavar="NAME|FILE", help="preset name or robot TOML file")
    p.set_defaults(func=cmd_drives)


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
