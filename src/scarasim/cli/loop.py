"""`scarasim loop`: one joint's loop linearized at a rest pose: margins, bandwidth, Bode plot."""

from __future__ import annotations

import json

from ._common import UserError, _check_out_dir, _robot_arg


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "loop", help="one joint's loop at a rest pose: margins, bandwidth, Bode plot",
        description="Linearize the closed loop at a rest pose (saturation inactive) and report "
                    "one joint's gain and phase margins, gain crossover and closed-loop "
                    "bandwidth; the other joints' loops stay closed. A sampled PD/PID's "
                    "zero-order hold (T/2) and computation delay (T) are included as a pure "
                    "delay; a cascade is analysed as it is sampled (each loop's rate, "
                    "zero-order hold and delay; frequencies up to the Nyquist frequency). "
                    "Needs python-control (pip install 'scarasim[control]').")
    _robot_arg(p)
    p.add_argument("--joint", type=int, required=True, choices=(1, 2, 3),
                   help="the driven joint whose loop is opened (1, 2 or 3)")
    p.add_argument("--pose", nargs=3, type=float, metavar=("THETA1", "THETA2", "D3"),
                   default=None, help="rest pose (rad, rad, m; default: the middle of the "
                                      "joint limits)")
    p.add_argument("--deg", action="store_true", help="--pose angles in degrees")
    p.add_argument("--delay", type=float, default=None, metavar="SECONDS",
                   help="loop delay in s, on the continuous loop (default: the "
                        "controller's, 0 in continuous time; a cascade: its sampled model)")
    p.add_argument("--out", metavar="DIR", help="write bode.png and loop.json into DIR")
    p.add_argument("--json", action="store_true",
                   help="print gain_margin_db, phase_margin_deg, bandwidth_hz, ... as JSON")
    p.set_defaults(func=cmd_loop)


def _pose(robot, args):
    import math

    if args.pose is None:
        return [sum(lim) / 2 for lim in (robot.limits.theta1, robot.limits.theta2,
                                          robot.limits.d3)]
    q = list(args.pose)
    if args.deg:
        q[0], q[1] = math.radians(q[0]), math.radians(q[1])
    ok = robot.within_limits(q + [0.0])
    if not bool(ok):
        raise UserError(f"--pose {q}: outside the joint limits of {robot.name}")
    return q


def cmd_loop(args) -> int:
    from ..model.robot import load_robot
    from ..sim.loop_analysis import analyze_loop

    if args.out:
        _check_out_dir(args.out)
    robot = load_robot(args.robot)
    robot.require_controller()
    report = analyze_loop(robot, args.joint, _pose(robot, args), delay_s=args.delay)
    data = report.to_dict()
    if args.out:
        from pathlib import Path

        from ..common.fileio import write_text
        from ..views.loop_plotting import save_bode

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        save_bode(report, out / "bode.png")
        write_text(out / "loop.json", json.dumps(data, indent=2) + "\n")
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    na = lambda v, fmt: "none (no crossing)" if v is None else format(v, fmt)  # noqa: E731
    print(f"robot {robot.name}, joint {report.joint} at pose {data['pose']}"
          f"{f', delay {report.delay_s:g} s' if report.delay_s else ''}"
          f"{_sampled_note(report)}")
    print(f"  phase margin   {na(data['phase_margin_deg'], '.2f')} deg at "
          f"{na(data['crossover_hz'], '.4g')} Hz")
    if data["gain_margin_db"] is None:
        print("  gain margin    infinite (the phase stays above -180 deg up to "
              f"{report.freq_hz[-1]:.4g} Hz)")
    else:
        print(f"  gain margin    {data['gain_margin_db']:.2f} dB at "
              f"{data['phase_crossover_hz']:.4g} Hz")
    print(f"  bandwidth      {na(data['bandwidth_hz'], '.4g')} Hz (closed loop, -3 dB)")
    if args.out:
        print(f"wrote {args.out}/bode.png, {args.out}/loop.json")
    return 0


def _sampled_note(report) -> str:
    if report.model != "sampled":
        return ""
    return (f", sampled cascade at {report.sample_rate_hz:g} Hz (up to its Nyquist frequency "
            f"{report.sample_rate_hz / 2:g} Hz)")
