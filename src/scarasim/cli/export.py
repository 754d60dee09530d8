"""`scarasim export urdf|mjcf`: the robot as a URDF or MuJoCo MJCF file."""

from __future__ import annotations

from ._common import UserError, _emit, _robot_arg


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="write the robot as URDF (Pinocchio, ROS) or MJCF (MuJoCo)",
        description="Write the robot's bodies, joints (axes, limits), inertias, rotor armature "
                    "(Jr k^2), motor friction (joint damping B k^2) and a 'tool' frame equal to "
                    "eq. 5's tool frame, as URDF or MuJoCo MJCF.  The MJCF has one actuator per "
                    "drive.  Written to stdout, or atomically to --out.")
    p.add_argument("format", choices=("urdf", "mjcf"), help="file format")
    _robot_arg(p)
    p.add_argument("--out", metavar="FILE", help="write to FILE (atomically) instead of stdout")
    p.add_argument("--actuators", choices=("dcmotor", "motor", "none"), default=None,
                   help="MJCF only: 'dcmotor' (MuJoCo >= 3.12 DC motor with the robot's PD "
                        "and voltage clamp; default), 'motor' (force actuators, any MuJoCo) or "
                        "'none'")
    p.set_defaults(func=cmd_export)


def cmd_export(args) -> int:
    from ..engines import export
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    if args.format == "urdf":
        if args.actuators is not None:
            raise UserError("--actuators applies to mjcf only (URDF has <transmission> "
                            "elements for the drives)")
        text = export.urdf(robot)
    else:
        text = export.mjcf(robot, actuators=args.actuators or "dcmotor")
    _emit(text, args.out, f"{args.format.upper()}, robot '{robot.name}'")
    return 0
