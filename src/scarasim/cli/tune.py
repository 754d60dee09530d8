"""`scarasim tune CASE|STUDY.toml`: gains (or any robot values) optimised for a scenario
(issue 9)."""

from __future__ import annotations

import json

from ._common import UserError, _positive, _robot_arg


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tune", help="optimise gains (or any robot values) for a scenario with scipy",
        description="Minimize a summary metric of a scenario over robot-file values "
        "(scipy.optimize within bounds; log-scaled where the lower bound is > 0) and report "
        "the best values found with the metric before and after, and the robot-file lines "
        "(TOML) that set them.  Values the objective does not see (a probe of +-5 % first) "
        "stay at the robot's.")
    p.add_argument("case", metavar="CASE|STUDY.toml",
                   help="a paper case (paper-1, paper-2, paper-3) or a study file whose "
                   "[study] robot and [scenario] are used")
    p.add_argument("--params", required=True, metavar="KEYS",
                   help="comma-separated dotted keys; a list stands for all its entries "
                   "(controller.kp,controller.kd = six gains)")
    p.add_argument("--objective", required=True, metavar="METRIC",
                   help="summary metric to minimize, e.g. max_path_deviation_mm, "
                   "peak_current_a.1, supply_energy_j, settling_time_s")
    p.add_argument("--maximize", action="store_true", help="maximize the objective instead")
    p.add_argument("--bounds", nargs="+", default=[], metavar="KEY=LOW:HIGH",
                   help="bounds per key (a list key's apply to each entry; a more specific "
                   "key wins); default: the robot's value / 4 .. * 4")
    p.add_argument("--method", choices=("powell", "nelder-mead", "l-bfgs-b", "de"),
                   default="powell", help="scipy method (de: differential evolution, seeded; "
                   "default powell)")
    p.add_argument("--budget", type=int, default=60, metavar="N",
                   help="most simulations to spend (default 60)")
    p.add_argument("--seed", type=int, default=0, help="seed of differential evolution")
    p.add_argument("--probe", type=float, default=0.05, metavar="FRACTION",
                   help="first move each value by +-FRACTION (2 simulations each, in the "
                   "budget) and freeze at the robot's value those the objective does not see "
                   "(default 0.05; 0: tune every value)")
    _robot_arg(p)
    p.add_argument("--mode", choices=("quintic", "step"), default="quintic",
                   help="reference of a paper case (default quintic; a study file has its own)")
    p.add_argument("--t-move", type=float, help="quintic duration of a paper case, s (default 1.5)")
    p.add_argument("--t-end", type=float, help="simulated time of a paper case, s (default 2.5)")
    p.add_argument("--dt-out", type=float, default=1e-3,
                   help="output sample spacing the metric is read off, s, of a paper case "
                   "(default 1e-3)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=cmd_tune)


def cmd_tune(args) -> int:
    from ..motion import scenarios
    from ..jobs import sweep, tune
    from ..common.progress import Bar
    from ..model.robot import load_robot

    if args.budget < 1:
        raise UserError(f"--budget must be >= 1 simulation; got {args.budget}")
    if not 0.0 <= args.probe < 1.0:
        raise UserError(f"--probe must be >= 0 and < 1 (a fraction of each value); "
                        f"got {args.probe:g}")
    _positive(args.dt_out, "--dt-out")
    job = None
    if args.case in scenarios.PAPER_CASES:
        t_move = scenarios.T_MOVE if args.t_move is None else args.t_move
        t_end = scenarios.T_END if args.t_end is None else args.t_end
        _positive(t_move, "--t-move")
        _positive(t_end, "--t-end")
        if args.mode == "quintic" and t_move > t_end:
            raise UserError(f"--t-move {t_move:g} s is longer than --t-end {t_end:g} s")
        robot = load_robot(args.robot)
        scenario = sweep.Scenario(kind="paper", case=args.case, mode=args.mode, t_move=t_move,
                                  t_end=t_end, dt_out=args.dt_out)
        name = f"{args.case} ({args.mode})"
    elif args.case.endswith(".toml"):
        if args.robot != "paper" or args.t_move is not None or args.t_end is not None:
            raise UserError("with a study file the robot and the scenario are the study's: "
                            "drop --robot, --t-move and --t-end")
        study = sweep.load_study(args.case)
        robot, scenario, job = study.robot, study.scenario, study.job
        name = f"{study.scenario.describe()} of study {study.name}"
    else:
        raise UserError(f"CASE '{args.case}': a paper case ({', '.join(scenarios.PAPER_CASES)}) "
                        "or a study file (.toml)")
    keys = [k.strip() for k in args.params.split(",") if k.strip()]
    bounds = tune.parse_bounds(args.bounds)
    # counts simulations against the budget; a search that converges early ends the bar full
    with Bar(args.budget, f"tune {name}", unit="sim", enabled=not args.quiet) as bar:
        bar.note(args.method)
        result = tune.tune(robot, scenario, keys, args.objective, bounds=bounds,
                           method=args.method, budget=args.budget, seed=args.seed,
                           maximize=args.maximize, job=job, probe=args.probe,
                           on_run=bar.advance)
        bar.finish()
    if args.json:
        print(json.dumps({
            "scenario": name, "objective": result.objective, "method": result.method,
            "maximize": args.maximize, "evaluations": result.n_evaluations,
            "keys": list(result.keys), "bounds": [list(b) for b in result.bounds],
            "before": dict(zip(result.keys, result.x_start)),
            "best": dict(zip(result.keys, result.x_best)),
            "objective_before": result.f_start, "objective_best": result.f_best,
            "frozen": list(result.frozen), "message": result.message}))
        return 0
    goal = "maximize" if args.maximize else "minimize"
    print(f"tune {name} on robot {robot.name}: {goal} {result.objective}, {result.method}, "
          f"{result.n_evaluations} simulations")
    width = max(len(k) for k in result.keys) + 2
    print(f"  {'value':<{width}}{'before':>12}{'best':>12}   bounds")
    for k, a, b, (lo, hi) in zip(result.keys, result.x_start, result.x_best, result.bounds):
        mark = "   frozen" if k in result.frozen else ""
        print(f"  {k:<{width}}{a:>12.5g}{b:>12.5g}   [{lo:g}, {hi:g}]{mark}")
    change = 100.0 * result.improvement
    print(f"  {result.objective}: {result.f_start:.6g} -> {result.f_best:.6g} "
          f"({change:+.1f} %)")
    for note in result.notes:
        print(f"  note: {note}")
    print("  robot-file lines with the best values (TOML, to paste over the robot file):")
    print(_robot_file_toml(robot, result.keys, result.x_best), end="")
    return 0


def _robot_file_toml(robot, keys, values) -> str:
    """TOML that sets the tuned values: top-level keys first, then a table per section
    (``[controller]``, ``[drives.1]`` ...); a list is written whole, its untuned entries at
    the robot's values.  Numbers in full (repr): pasted, they give the tuned result exactly."""
    data = robot.to_dict()
    tables: dict[str, dict[str, object]] = {}
    for key, value in zip(keys, values):
        parts = key.split(".")
        if parts[-1].isdigit():  # an entry of a list: the whole list
            path, name, index = parts[:-2], parts[-2], int(parts[-1])
            node = data
            for part in path:
                node = node[part]
            entries = tables.setdefault(".".join(path), {}).setdefault(name, list(node[name]))
            entries[index - 1] = float(value)
        else:
            tables.setdefault(".".join(parts[:-1]), {})[parts[-1]] = float(value)
    lines = [f"{name} = {_toml_value(v)}" for name, v in tables.pop("", {}).items()]
    for table, entries in tables.items():
        lines.append(f"[{table}]")
        lines += [f"{name} = {_toml_value(v)}" for name, v in entries.items()]
    return "".join(line + "\n" for line in lines)


def _toml_value(value) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(float(value))
