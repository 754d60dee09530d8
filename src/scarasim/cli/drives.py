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
    lims = drives.joint_drive_limits(robot)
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
    if robot.plant is not None:
        _print_plant(robot)
    return 0


def _print_plant(robot) -> None:
    """The plant options of each drive (docs/model.md section 12)."""
    print("  plant options (docs/model.md 12); torques at the motor shaft, speeds at the motor:")
    print(f"  {'drive':<7}{'stiffness':>12}{'backlash':>10}{'coulomb':>9}{'breakaway':>10}"
          f"{'I limit':>9}{'I rated':>9}{'w rated':>9}")
    n = 4 if robot.plant.drive4 is not None else 3
    for j, e in enumerate(robot.plant.extras[:n], 1):
        cells = [e.stiffness, e.backlash, e.coulomb, e.breakaway, e.current_limit,
                 e.rated_current, e.rated_speed]
        text = "".join(f"{'-' if c is None else f'{c:.4g}':>{w}}"
                       for c, w in zip(cells, (12, 10, 9, 10, 9, 9, 9)))
        print(f"  {j:<7}{text}")
