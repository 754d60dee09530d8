"""`scarasim verify`: scarasim against Pinocchio and MuJoCo, one row per check."""

from __future__ import annotations

import json
import math

from ._common import _robot_arg


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "verify", help="check kinematics, dynamics and closed loop against Pinocchio and MuJoCo",
        description="Export the robot as URDF and MJCF, load them in Pinocchio and MuJoCo, and "
                    "compare: forward kinematics, inverse and forward dynamics at random states, "
                    "a passive motion, the paper cases in closed loop (scarasim's drives around "
                    "MuJoCo's dynamics) and the drives against MuJoCo's dcmotor.  Prints one "
                    "row per check with the largest difference and its tolerance.  Exit status "
                    "0 if every check passes, 1 if any fails, 2 on a user error (or when the "
                    "engines are not installed: pip install 'scarasim[engines]').")
    _robot_arg(p)
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random configurations and states (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument("--fmu", action="store_true",
                   help="also export the FMI 2.0 FMU and check it with FMPy (validation, its "
                        "right-hand side, the paper cases; needs pip install 'scarasim[fmu]' "
                        "and a C compiler, else the rows are skipped)")
    p.set_defaults(func=cmd_verify)


def _plain(x):
    return None if isinstance(x, float) and not math.isfinite(x) else x


def cmd_verify(args) -> int:
    from ..engines import verify
    from ..common.progress import Bar
    from ..model.robot import load_robot

    robot = load_robot(args.robot)
    # a clock, not a count: run_checks reports no check as it finishes
    with Bar(None, "verify", enabled=not args.quiet) as bar:
        bar.note(f"robot {robot.name} against Pinocchio and MuJoCo")
        extra = {"groups": verify.GROUPS} if args.fmu else {}
        rows = verify.run_checks(robot, seed=args.seed, **extra)
    ok = verify.all_passed(rows)
    if args.json:
        print(json.dumps({
            "robot": robot.name, "source": robot.source, "seed": args.seed, "passed": ok,
            "summary": verify.summary(rows),
            "checks": [{k: _plain(v) for k, v in r.to_dict().items()} for r in rows],
        }, indent=2))
    else:
        print(f"scarasim against Pinocchio and MuJoCo: robot '{robot.name}' ({robot.source}), "
              f"seed {args.seed}")
        print(verify.format_table(rows))
        print(verify.summary(rows))
    return 0 if ok else 1
