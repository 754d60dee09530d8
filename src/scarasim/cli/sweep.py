"""`scarasim sweep`, `scarasim sweep-plot`, `scarasim tune`: design studies (issue 9)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from .main import UserError, _positive, _robot_arg


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="run a design study (parameter sweep) locally or on a Dask cluster",
        description="Run every run of a study file (TOML: [study] robot, method, metrics; "
        "[scenario]; [[parameter]] key with values or range) and stream one row per run "
        "(the varied values, the metrics, status, error) to DIR/results.parquet.  A failing "
        "run is recorded and the study goes on; a killed study continues with --resume.  See "
        "examples/study_gear_vs_gain.toml.")
    p.add_argument("study", metavar="STUDY.toml", help="the study file")
    p.add_argument("--out", metavar="DIR", help="study folder for results.parquet, study.json "
                   "(required unless --dry-run)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: every core; 1 runs in-process)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="submit to an existing Dask distributed scheduler, e.g. "
                   "tcp://10.0.0.5:8786 (its workers need scarasim installed)")
    p.add_argument("--resume", action="store_true",
                   help="continue the study in DIR: compute only the runs it lacks")
    p.add_argument("--chunk-size", type=int, metavar="N",
                   help="runs per task (default: about 4 tasks per worker, at most 8 runs)")
    p.add_argument("--dry-run", action="store_true",
                   help="validate the study and print its plan; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=cmd_sweep)

    p = subparsers.add_parser(
        "sweep-plot", help="plot a study: metric against a parameter, heatmap, Pareto front",
        description="Figures of a study folder (PNG, written atomically into DIR/plots/ unless "
        "--out): with one varied parameter, each metric against it; with two, a heatmap per "
        "metric (the best cell outlined); with --pareto M1 M2, the runs in the plane of two "
        "metrics with their Pareto front (both minimized).")
    p.add_argument("dir", metavar="DIR", help="a study folder written by `scarasim sweep`")
    p.add_argument("--metric", action="append", metavar="NAME",
                   help="metric to plot (repeatable; default: every metric of the study)")
    p.add_argument("--x", metavar="KEY", help="parameter on the x axis (default: the first)")
    p.add_argument("--y", metavar="KEY",
                   help="parameter on the y axis: a heatmap (default: the second, if any)")
    p.add_argument("--lines", action="store_true",
                   help="with two or more parameters: the metric against --x, one line per "
                   "value of the others, instead of a heatmap")
    p.add_argument("--pareto", nargs=2, metavar=("M1", "M2"),
                   help="Pareto front of two metrics, both minimized (e.g. "
                   "max_path_deviation_mm peak_current_a.1)")
    p.add_argument("--out", metavar="FILE.png", help="write the one figure to this file")
    p.set_defaults(func=cmd_sweep_plot)

    p = subparsers.add_parser(
        "tune", help="optimise gains (or any robot values) for a scenario with scipy",
        description="Minimize a summary metric of a scenario over robot-file values "
        "(scipy.optimize within bounds; log-scaled where the lower bound is > 0) and report "
        "the best values found with the metric before and after.")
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
    _robot_arg(p)
    p.add_argument("--mode", choices=("quintic", "step"), default="quintic",
                   help="reference of a paper case (default quintic; a study file has its own)")
    p.add_argument("--t-move", type=float, help="quintic duration of a paper case, s (default 1.5)")
    p.add_argument("--t-end", type=float, help="simulated time of a paper case, s (default 2.5)")
    p.add_argument("--dt-out", type=float, default=1e-3,
                   help="output sample spacing the metric is read off, s, of a paper case "
                   "(default 1e-3)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_tune)


# --------------------------------------------------------------------------- sweep


def _fmt(v) -> str:
    return f"{v:.5g}" if isinstance(v, float) else str(v)


def cmd_sweep(args) -> int:
    from ..jobs import sweep

    if args.out is None and not args.dry_run:
        raise UserError("--out DIR is required (or --dry-run to only check the study)")
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers must be >= 1; got {args.workers}")
    if args.workers is not None and args.dask:
        raise UserError("give --workers (local processes) or --dask ADDRESS, not both")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise UserError(f"--chunk-size must be >= 1; got {args.chunk_size}")
    study = sweep.load_study(args.study)
    runs = sweep.plan_runs(study)
    if study.method == "grid":
        over = "grid over " + " x ".join(f"{p.key} ({len(p.values)})" for p in study.parameters)
    else:
        over = f"{study.method} of " + ", ".join(study.keys)
    print(f"study {study.name}: {study.scenario.describe()} on robot {study.robot.name}, "
          f"{len(runs)} runs ({over})")
    if args.dry_run:
        for p in study.parameters:
            shown = (", ".join(f"{v:g}" for v in p.values) if p.values is not None
                     else f"{p.scale} uniform in [{p.low:g}, {p.high:g}], seed {study.seed}")
            print(f"  {p.key}: {shown}")
        print(f"  metrics: {', '.join(study.metrics)}")
        for r in runs[:5]:
            print(f"  run {r.index} ({r.run_id}): "
                  + ", ".join(f"{k} = {v:g}" for k, v in r.values))
        if len(runs) > 5:
            print(f"  ... {len(runs) - 5} more")
        return 0
    out = Path(args.out)
    try:
        outcome = sweep.run_study(study, out, workers=args.workers, dask_address=args.dask,
                                  resume=args.resume, chunk_size=args.chunk_size,
                                  progress=not args.quiet)
    except KeyboardInterrupt:
        saved = len(sweep.read_results(out)) if out.is_dir() else 0
        print(f"\nscarasim sweep: interrupted; {saved} of {len(runs)} runs are saved in {out}; "
              "continue with --resume", file=sys.stderr)
        return 130
    print(f"computed {outcome.computed} runs on {outcome.where} in {outcome.seconds:.1f} s"
          + (f"; {outcome.reused} from before" if outcome.reused else ""))
    ok = [r for r in outcome.rows if r["status"] == "ok"]
    failed = [r for r in outcome.rows if r["status"] != "ok"]
    print(f"{len(outcome.rows)} of {outcome.planned} runs recorded: {len(ok)} ok, "
          f"{len(failed)} failed")
    for r in failed[:5]:
        vals = ", ".join(f"{k} = {r[k]:g}" for k in study.keys)
        print(f"  failed: {vals}: {r['error'][:200]}")
    if len(failed) > 5:
        print(f"  ... {len(failed) - 5} more failed runs (see the error column)")
    first = study.metrics[0]
    best = sorted((r for r in ok if math.isfinite(r[first])), key=lambda r: r[first])[:3]
    if best:
        print(f"best by {first}:")
        for r in best:
            print("  " + ", ".join(f"{k} = {r[k]:g}" for k in study.keys) + " -> "
                  + ", ".join(f"{m} = {_fmt(r[m])}" for m in study.metrics))
    print(f"wrote {out / sweep.RESULTS_FILE}")
    if outcome.lost:
        print("lost to worker errors (not recorded; run again with --resume):")
        for text in outcome.lost[:5]:
            print(f"  {text[:300]}")
        return 1
    return 0


# --------------------------------------------------------------------------- sweep-plot


def _safe_name(text: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in text)


def cmd_sweep_plot(args) -> int:
    from ..jobs import sweep

    record = sweep.read_study_record(args.dir)
    keys = [p["key"] for p in record["parameters"]]
    metrics = list(record["metrics"])
    rows = sweep.read_results(args.dir)
    if not rows:
        raise UserError(f"{args.dir}: no finished runs yet")
    for name in args.metric or []:
        if name not in metrics:
            raise UserError(f"--metric {name}: not a metric of this study; have: "
                            f"{', '.join(metrics)}")
    for option, value in (("--x", args.x), ("--y", args.y)):
        if value is not None and value not in keys:
            raise UserError(f"{option} {value}: not a parameter of this study; have: "
                            f"{', '.join(keys)}")
    for name in args.pareto or []:
        if name not in metrics:
            raise UserError(f"--pareto {name}: not a metric of this study; have: "
                            f"{', '.join(metrics)}")
    x = args.x or keys[0]
    others = [k for k in keys if k != x]
    y = args.y or (others[0] if others and not args.lines else None)
    if args.lines and args.y:
        raise UserError("--lines draws against --x only; drop --y")
    if y == x:
        raise UserError(f"--x and --y are both {x}")

    from ..views import sweep_plotting as sp

    title = f"study {record['name']}: {_scenario_text(record['scenario'])}"
    n_failed = sum(r["status"] != "ok" for r in rows)
    title += f"\n{len(rows)} runs, {n_failed} failed"
    jobs = []  # (path, draw, kwargs, size)
    plots = Path(args.dir) / "plots"
    if args.pareto:
        m1, m2 = args.pareto
        jobs.append((plots / f"pareto_{_safe_name(m1)}_{_safe_name(m2)}.png", sp.plot_pareto,
                     dict(rows=rows, metric_a=m1, metric_b=m2, keys=keys), (7.5, 5.5)))
    if args.metric or not args.pareto:
        for m in args.metric or metrics:
            if y is None:
                jobs.append((plots / f"{_safe_name(m)}_vs_{_safe_name(x)}.png",
                             sp.plot_metric_vs_parameter,
                             dict(rows=rows, key=x, metric=m, others=others), (7.5, 4.8)))
            else:
                jobs.append((plots / f"heatmap_{_safe_name(m)}.png", sp.plot_heatmap,
                             dict(rows=rows, key_x=x, key_y=y, metric=m), (7.5, 5.5)))
    if args.out is not None:
        if len(jobs) != 1:
            raise UserError(f"--out names one file but {len(jobs)} figures are asked for; "
                            "pick one with --metric (or --pareto alone), or drop --out")
        if not args.out.lower().endswith(".png"):
            raise UserError(f"--out {args.out}: must end in .png")
        jobs = [(Path(args.out),) + jobs[0][1:]]
    for path, draw, kwargs, size in jobs:
        sp.save(draw, path, title=title, size=size, **kwargs)
        print(f"wrote {path}")
    return 0


def _scenario_text(sc: dict) -> str:
    if sc.get("kind") == "paper":
        return f"{sc['case']} ({sc['mode']})"
    if sc.get("kind") == "drilling":
        return f"drilling job {Path(sc.get('job_path') or '').name}"
    return f"motion ({sc.get('mode')}, {sc.get('t_move'):g} s)"


# --------------------------------------------------------------------------- tune


def cmd_tune(args) -> int:
    from ..motion import scenarios
    from ..jobs import sweep, tune
    from ..model.robot import load_robot

    if args.budget < 1:
        raise UserError(f"--budget must be >= 1 simulation; got {args.budget}")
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
    result = tune.tune(robot, scenario, keys, args.objective, bounds=bounds,
                       method=args.method, budget=args.budget, seed=args.seed,
                       maximize=args.maximize, job=job)
    if args.json:
        print(json.dumps({
            "scenario": name, "objective": result.objective, "method": result.method,
            "maximize": args.maximize, "evaluations": result.n_evaluations,
            "keys": list(result.keys), "bounds": [list(b) for b in result.bounds],
            "before": dict(zip(result.keys, result.x_start)),
            "best": dict(zip(result.keys, result.x_best)),
            "objective_before": result.f_start, "objective_best": result.f_best,
            "message": result.message}))
        return 0
    goal = "maximize" if args.maximize else "minimize"
    print(f"tune {name} on robot {robot.name}: {goal} {result.objective}, {result.method}, "
          f"{result.n_evaluations} simulations")
    width = max(len(k) for k in result.keys) + 2
    print(f"  {'value':<{width}}{'before':>12}{'best':>12}   bounds")
    for k, a, b, (lo, hi) in zip(result.keys, result.x_start, result.x_best, result.bounds):
        print(f"  {k:<{width}}{a:>12.5g}{b:>12.5g}   [{lo:g}, {hi:g}]")
    change = 100.0 * result.improvement
    print(f"  {result.objective}: {result.f_start:.6g} -> {result.f_best:.6g} "
          f"({change:+.1f} %)")
    if result.message:
        print(f"  note: {result.message}")
    print("  robot-file lines with the best values:")
    for line in _robot_file_lines(robot, result.keys, result.x_best):
        print(f"    {line}")
    return 0


def _robot_file_lines(robot, keys, values) -> list[str]:
    """TOML lines that set the tuned values: ``[controller] kp = [a, b, c]`` (the untuned
    entries of a list keep the robot's values)."""
    data = robot.to_dict()
    lines: dict[str, object] = {}
    for key, value in zip(keys, values):
        parts = key.split(".")
        if parts[-1].isdigit():
            table, name, index = parts[:-2], parts[-2], int(parts[-1])
            node = data
            for part in table:
                node = node[part]
            current = lines.setdefault((".".join(table), name), list(node[name]))
            current[index - 1] = value
        else:
            lines[(".".join(parts[:-1]), parts[-1])] = value
    out = []
    for (table, name), value in lines.items():
        shown = ("[" + ", ".join(f"{v:.6g}" for v in value) + "]" if isinstance(value, list)
                 else f"{value:.6g}")
        out.append((f"[{table}] " if table else "") + f"{name} = {shown}")
    return out
