"""`scarasim export urdf|mjcf|fmu`: the robot as a URDF, a MuJoCo MJCF or an FMI 2.0 FMU."""

from __future__ import annotations

from ._common import UserError, _emit, _robot_arg

FMU_KINDS = ("model-exchange", "co-simulation", "both")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="write the robot as URDF (Pinocchio, ROS 2), MJCF (MuJoCo) or an FMU",
        description="Write the robot's bodies, joints (axes, limits), inertias, rotor armature "
                    "(Jr k^2), motor friction (joint damping B k^2) and a 'tool' frame equal to "
                    "eq. 5's tool frame, as URDF or MuJoCo MJCF.  The MJCF has one actuator per "
                    "drive.  'fmu' writes an FMI 2.0 FMU of the closed loop (rigid body, drives, "
                    "clamp, controller) with its C sources and a binary built by the system C "
                    "compiler.  Written to stdout, or atomically to --out (required for fmu).")
    p.add_argument("format", choices=("urdf", "mjcf", "fmu"), help="file format")
    _robot_arg(p)
    p.add_argument("--out", metavar="FILE", help="write to FILE (atomically) instead of stdout")
    p.add_argument("--actuators", choices=("dcmotor", "motor", "none"), default=None,
                   help="MJCF only: 'dcmotor' (MuJoCo >= 3.12 DC motor with the robot's PD "
                        "and voltage clamp; default), 'motor' (force actuators, any MuJoCo) or "
                        "'none'")
    p.add_argument("--ros2-control", action="store_true",
                   help="URDF only: a <ros2_control> block (placeholder hardware plugin, a "
                        "joint per drive with a command interface and position and velocity "
                        "state interfaces) instead of the ROS 1 <transmission> elements; with "
                        "--out, the YAML side file is written beside it as NAME.drives.yaml")
    p.add_argument("--command-interface", choices=("position", "velocity", "effort"),
                   default=None, help="URDF with --ros2-control: the joints' command "
                                      "interface (default effort)")
    p.add_argument("--side-file", metavar="FILE",
                   help="URDF only: write the YAML side file (rotor inertias, gear ratios, "
                        "motor constants, gains: what URDF cannot carry) to FILE")
    p.add_argument("--kind", choices=FMU_KINDS, default=None,
                   help="FMU only: FMI 2.0 model exchange (default; the importing tool's "
                        "solver integrates it), co-simulation (built-in fixed-step Runge-Kutta "
                        "4, parameter cs_step) or both")
    p.add_argument("--sources-only", action="store_true",
                   help="FMU only: C sources and modelDescription.xml, no binary (no C "
                        "compiler needed; the importing tool compiles it)")
    p.add_argument("--case", choices=("paper-1", "paper-2", "paper-3"), default=None,
                   help="FMU only: the paper case whose start and end poses are the start "
                        "values of the built-in quintic's parameters q0_*, q1_* (default "
                        "paper-1)")
    p.set_defaults(func=cmd_export)


def _refuse_options(args) -> None:
    """Options that do not apply to the chosen format."""
    fmu_only = [f"--{n.replace('_', '-')}" for n in ("kind", "sources_only", "case")
                if getattr(args, n) not in (None, False)]
    if args.format != "fmu" and fmu_only:
        raise UserError(f"{', '.join(fmu_only)} applies to fmu only")
    urdf_only = [f"--{n.replace('_', '-')}" for n in ("ros2_control", "command_interface",
                                                       "side_file")
                 if getattr(args, n) not in (None, False)]
    if args.format != "urdf" and urdf_only:
        raise UserError(f"{', '.join(urdf_only)} applies to urdf only")
    if args.command_interface is not None and not args.ros2_control:
        raise UserError("--command-interface needs --ros2-control")
    if args.format != "mjcf" and args.actuators is not None:
        raise UserError("--actuators applies to mjcf only (URDF has <transmission> "
                        "elements for the drives; the FMU has the drives' equations)")


def cmd_export(args) -> int:
    from ..engines import export
    from ..model.robot import load_robot

    _refuse_options(args)
    robot = load_robot(args.robot)
    if args.format == "fmu":
        return _export_fmu(robot, args)
    if args.format == "urdf":
        return _export_urdf(robot, args)
    if robot.plant is not None and robot.plant.drive4 is not None:
        if args.actuators is not None:
            raise UserError("--actuators: a real plant ([drives.4]) is exported with one "
                            "motor actuator per drive (its shaft torque)")
        text = export.plant_mjcf(robot)  # payload body, 4th actuator, every rotor's armature
        _emit(text, args.out, f"MJCF of the real plant, robot '{robot.name}'")
        return 0
    text = export.mjcf(robot, actuators=args.actuators or "dcmotor")
    _emit(text, args.out, f"MJCF, robot '{robot.name}'")
    return 0


def _export_urdf(robot, args) -> int:
    from pathlib import Path

    from ..engines import export, export_ros2

    if args.ros2_control:
        text = export_ros2.urdf_ros2(robot, args.command_interface or "effort")
    else:
        text = export.urdf(robot)
    side = args.side_file
    if side is None and args.ros2_control and args.out is not None:
        side = str(Path(args.out).with_suffix(".drives.yaml"))
    side_text = export_ros2.side_file(robot) if side is not None else None
    _emit(text, args.out, f"URDF, robot '{robot.name}'"
          + (", ros2_control" if args.ros2_control else ""))
    if side_text is not None:
        _emit(side_text, side, "YAML side file: rotors, gear ratios, motor constants, gains")
    return 0


def _export_fmu(robot, args) -> int:
    from ..engines import fmu

    if args.out is None:
        raise UserError("an FMU is a zip archive: give --out FILE.fmu")
    kind = args.kind or "model-exchange"
    try:
        names = fmu.build_fmu(robot, args.out, kind=kind, sources_only=args.sources_only,
                              case=args.case or "paper-1")
    except OSError as exc:
        raise UserError(f"cannot write {args.out}: {exc.strerror or exc}") from None
    binary = [n for n in names if n.startswith("binaries/")]
    print(f"wrote {args.out} (FMI 2.0 FMU, {kind}, robot '{robot.name}'; "
          f"{binary[0] if binary else 'sources only'})")
    return 0
