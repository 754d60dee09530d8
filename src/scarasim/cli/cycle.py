"""`scarasim cycle`: the datasheets' standard cycle (up, across, down and back), simulated."""

from __future__ import annotations

import json

from ._common import _robot_arg


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "cycle", help="the standard SCARA cycle (25 mm up, 300 mm across, down, and back)",
        description="Plan the datasheets' standard cycle as fast as the robot's [limits] "
                    "allow (jerk-limited through ruckig when installed, else trapezoidal), "
                    "simulate it in closed loop and report the cycle time (the motion plus "
                    "the settling to +-0.02 mm at both ends), peak and RMS currents against "
                    "the drives' ratings, and the time at the supply voltage; beside the "
                    "cycle time, the robot file's [datasheet] standard_cycle_s when it gives "
                    "one, and the ratio.")
    _robot_arg(p)
    p.add_argument("--payload", type=float, default=0.0, metavar="KG",
                   help="mass on the tool axis, kg, added to the robot file's [payload] (default 0)")
    p.add_argument("--height", type=float, default=0.025, metavar="M",
                   help="up and down stroke, m (default 0.025)")
    p.add_argument("--width", type=float, default=0.3, metavar="M",
                   help="horizontal distance, m (default 0.3)")
    p.add_argument("--center", type=float, nargs=2, metavar=("X", "Y"), default=None,
                   help="middle of the horizontal move, m (default: at mid reach on the x "
                        "axis)")
    p.add_argument("--elbow", choices=("pos", "neg"), default="pos",
                   help="elbow branch at both ends (default pos)")
    p.add_argument("--dwell", type=float, default=0.6, metavar="S",
                   help="simulated wait at each end in which settling is measured (default "
                        "0.6 s)")
    p.add_argument("--json", action="store_true",
                   help="print the results as JSON (cycle_time_s, settling_time_s, "
                        "rms_current_a, datasheet_cycle_time_s, ...)")
    p.set_defaults(func=cmd_cycle)


def cmd_cycle(args) -> int:
    from ..jobs.cycle import BAND_M, standard_cycle
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    c = standard_cycle(robot, payload=args.payload, height=args.height, width=args.width,
                       center=args.center, elbow=args.elbow, dwell=args.dwell)
    d = c.to_dict()
    if args.json:
        print(json.dumps(d, indent=2))
        return 0
    print(f"robot {c.robot}: standard cycle {args.height * 1e3:g} mm up, {args.width * 1e3:g} "
          f"mm across, down, and back; payload {_payload_text(c)}; {c.planner} moves")
    print(f"  planned motion      {c.planned_motion_s:.4f} s")
    for name, s, e in zip(("far end", "home"), d["settling_times_s"], c.end_error_mm):
        print(f"  settling at {name:<8}" + (f"{s:.4f} s" if s is not None else
              f"not within ±{BAND_M * 1e3:g} mm in the dwell") + f" (error {e:.4g} mm at the "
              f"dwell's end)")
    cyc = d["cycle_time_s"]
    if cyc is None:
        print("  (a PD loop under a constant load keeps a steady error: [controller] "
              "gravity_feedforward = true, or type = \"pid\", removes it)")
    print(f"  cycle time          " + (f"{cyc:.4f} s" if cyc is not None else "- (not settled)"))
    if c.datasheet is not None:
        _print_datasheet(c)
    for j in range(3):
        rated = c.rated_current_a[j]
        verdict = "" if rated is None else (
            f"  rated {rated:g} A: {'within' if c.rms_current_a[j] <= rated else 'ABOVE'}")
        print(f"  motor {j + 1}: peak {c.peak_current_a[j]:.4g} A, RMS {c.rms_current_a[j]:.4g} "
              f"A, at the supply voltage {c.time_at_voltage_limit_s[j]:.4g} s{verdict}")
    return 0


def _print_datasheet(c) -> None:
    sheet = c.datasheet
    ratio = c.datasheet_ratio
    carried = c.payload_kg + c.file_payload_kg
    print(f"  datasheet cycle     {sheet.standard_cycle_s:.4f} s at {sheet.payload_kg:g} kg "
          f"(this run carries {carried:g} kg)"
          + (f"; simulated / datasheet = {ratio:.3f}" if ratio is not None else
             "; not compared: another payload" if not c.payloads_match else ""))
    if sheet.source:
        print(f"    source: {sheet.source}")


def _payload_text(c) -> str:
    """The payload carried, and where it comes from when the robot file has one."""
    if not c.file_payload_kg:
        return f"{c.payload_kg:g} kg"
    return (f"{c.payload_kg + c.file_payload_kg:g} kg ({c.file_payload_kg:g} kg [payload] of the "
            f"robot file + {c.payload_kg:g} kg --payload)")
