"""`scarasim plan joint|line|arc`: a trajectory planned within the joint limits.

Heavy modules (numpy, scipy, the kernel) are imported inside the commands.
"""

from __future__ import annotations

import json
import math

from ._common import DEG, UserError, _joint_values, _numbers, _Parser, _positive, _robot_arg


def _write_samples(path, reference, dt: float) -> int:
    import numpy as np

    from ..common.fileio import write_text

    from ..sim.checks import MAX_SAMPLES

    T = float(reference.breaks[-1])
    if not T / dt <= MAX_SAMPLES:
        raise UserError(f"--dt {dt:g} s over {T:g} s gives {T / dt:.3g} samples; at most "
                        f"{MAX_SAMPLES:.0e} (a larger --dt)")
    n = max(2, int(math.ceil(T / dt)) + 1)
    t = np.linspace(0.0, T, n)
    q = reference.evaluate(t)[0]
    lines = ["t,q1,q2,q3,q4"] + [",".join(f"{v:.12g}" for v in (tk, *qk)) for tk, qk in zip(t, q)]
    write_text(path, "\n".join(lines) + "\n")
    return n


def _report_plan(args, robot, reference, extra: dict) -> int:
    from ..motion import trajectory

    vmax, amax = trajectory.peak_rates(reference)
    info = {"kind": reference.kind, "duration_s": float(reference.breaks[-1]),
            "q_start": [float(v) for v in reference.q_start],
            "q_end": [float(v) for v in reference.q_end],
            "peak_velocity": [float(v) for v in vmax],
            "peak_acceleration": [float(v) for v in amax], **extra}
    lim_v, lim_a = robot.limits.velocity, robot.limits.acceleration
    if lim_v is not None:
        info["velocity_limit"] = list(lim_v)
        info["acceleration_limit"] = list(lim_a)
    if args.out:
        _positive(args.dt, "--dt")
        info["samples"] = _write_samples(args.out, reference, args.dt)
        info["file"] = args.out
    if args.json:
        print(json.dumps(info))
        return 0
    print(f"{info['kind']} reference: duration {info['duration_s']:.6g} s")
    for name, key in (("peak |q'|", "peak_velocity"), ("peak |q''|", "peak_acceleration")):
        lim = info.get("velocity_limit" if key == "peak_velocity" else "acceleration_limit")
        text = ", ".join(f"{v:.4g}" + (f"/{lim[j]:g}" if lim else "")
                         for j, v in enumerate(info[key]))
        print(f"  {name:<11} (theta1, theta2, d3, theta4; SI{', limit after /' if lim else ''}): "
              f"{text}")
    for k, v in extra.items():
        print(f"  {k}: {v}")
    if args.out:
        print(f"wrote {args.out} ({info['samples']} samples every {args.dt:g} s; "
              f"use: scarasim simulate --reference {args.out} --out DIR)")
    return 0


def _q(values, deg: bool, name: str) -> list[float]:
    return _joint_values(_numbers(values, (f"{name} Q1", "Q2", "Q3", "Q4")), deg)


def cmd_plan_joint(args) -> int:
    import numpy as np

    from ..motion import trajectory
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    points = [_q(args.from_q, args.deg, "--from")]
    for via in args.via or []:
        points.append(_q(via, args.deg, "--via"))
    points.append(_q(args.to_q, args.deg, "--to"))
    if args.t_move is not None:
        _positive(args.t_move, "--t-move")
    if len(points) == 2:
        ref = trajectory.point_to_point(robot, points[0], points[1], profile=args.profile,
                                        t_move=args.t_move)
    else:
        durations = None
        if args.t_move is not None:
            seg = np.linalg.norm(np.diff(np.array(points), axis=0), axis=1)
            durations = args.t_move * seg / seg.sum()
        ref = trajectory.via_points(robot, points, profile=args.profile, durations=durations)
    return _report_plan(args, robot, ref, {"profile": args.profile, "points": len(points)})


def cmd_plan_line(args) -> int:
    from ..motion import cartesian
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    start = _numbers(args.start, ("--from X", "Y", "Z", "PHI"))
    end = _numbers(args.end, ("--to X", "Y", "Z", "PHI"))
    if args.deg:
        start[3] *= DEG
        end[3] *= DEG
    if args.duration is not None:
        _positive(args.duration, "--duration")
    plan = cartesian.line(robot, start, end, elbow=args.elbow, scaling=args.scaling,
                          duration=args.duration)
    return _report_plan(args, robot, plan.reference, _plan_extra(plan))


def cmd_plan_arc(args) -> int:
    from ..motion import cartesian
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    start = _numbers(args.start, ("--from X", "Y", "Z", "PHI"))
    center = _numbers(args.center, ("--center CX", "CY"))
    (sweep,) = _numbers([args.sweep], ("--sweep",))
    if args.deg:
        start[3] *= DEG
        sweep *= DEG
    if args.duration is not None:
        _positive(args.duration, "--duration")
    plan = cartesian.arc(robot, start, center, sweep, elbow=args.elbow, scaling=args.scaling,
                         duration=args.duration)
    return _report_plan(args, robot, plan.reference, _plan_extra(plan))


def _plan_extra(plan) -> dict:
    return {"path": plan.path.describe(), "elbow": plan.elbow, "scaling": plan.scaling,
            "knots": plan.n_knots, "max_deviation_m": plan.max_deviation_m}


_JOINTS = ("Q1", "Q2", "Q3", "Q4")
_POSE = ("X", "Y", "Z", "PHI")


def _four(parser, flag: str, dest: str, names, help: str, **kwargs) -> None:
    """An option taking four values (a configuration or a pose)."""
    parser.add_argument(flag, dest=dest, nargs=4, metavar=names, help=help, **kwargs)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="plan a trajectory within the joint limits (joint, line, arc)",
        description="Plan a reference within the robot's [limits] velocity and acceleration "
        "and print its duration and peak rates; --out writes samples t,q1,q2,q3,q4 for "
        "`scarasim simulate --reference`.")
    sub = p.add_subparsers(dest="plan_kind", metavar="KIND", required=True, parser_class=_Parser)

    def common(q, duration_name: str, duration_help: str) -> None:
        _robot_arg(q)
        q.add_argument(duration_name, type=float, default=None, metavar="S", help=duration_help)
        q.add_argument("--deg", action="store_true", help="angles in degrees")
        q.add_argument("--out", metavar="FILE.csv", help="write the reference samples")
        q.add_argument("--dt", type=float, default=1e-3, help="sample spacing of --out, s")
        q.add_argument("--json", action="store_true", help="print the plan as JSON")

    q = sub.add_parser("joint", help="synchronized joint move, optionally through via points",
                       description="All joints start and finish together; without --t-move "
                       "the fastest motion within the limits.  With --via the path passes "
                       "the via points without stopping (quintic: through them; trapezoidal: "
                       "linear segments with parabolic blends near them).")
    _four(q, "--from", "from_q", _JOINTS, "start (rad, rad, m, rad)", required=True)
    _four(q, "--to", "to_q", _JOINTS, "end", required=True)
    _four(q, "--via", "via", _JOINTS, "a via point (repeat for more)", action="append")
    q.add_argument("--profile", choices=("trapezoidal", "quintic"), default="trapezoidal",
                   help="velocity profile (default trapezoidal)")
    common(q, "--t-move", "total duration, s (default: the fastest within the limits)")
    q.set_defaults(func=cmd_plan_joint)

    for kind, func in (("line", cmd_plan_line), ("arc", cmd_plan_arc)):
        q = sub.add_parser(kind, help=f"tool point along a {'straight line' if kind == 'line' else 'circular arc'}",
                           description="Cartesian path through IK on one elbow branch, "
                           "time-scaled within the joint limits; refused before planning, "
                           "with the first offending point, when it leaves the workspace, "
                           "crosses a singularity or breaks a joint limit.")
        _four(q, "--from", "start", _POSE, "start pose (m, rad)", required=True)
        if kind == "line":
            _four(q, "--to", "end", _POSE, "end pose (m, rad)", required=True)
        else:
            q.add_argument("--center", nargs=2, required=True, metavar=("CX", "CY"),
                           help="centre of the arc (m)")
            q.add_argument("--sweep", required=True, metavar="ANGLE",
                           help="turn about the centre, rad (degrees with --deg); > 0 "
                                "counter-clockwise from above")
        q.add_argument("--elbow", choices=("pos", "neg"), default="pos",
                       help="IK branch by the sign of theta2 (default pos)")
        q.add_argument("--scaling", choices=("quintic", "trapezoidal"), default="quintic",
                       help="time scaling along the path (default quintic)")
        common(q, "--duration", "duration, s (default: the fastest within the limits)")
        q.set_defaults(func=func)
