"""`scarasim sweep-plot DIR`: figures of a design study (issue 9)."""

from __future__ import annotations

from pathlib import Path

from ._common import UserError, _figure_args, _figure_file


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep-plot", help="plot a study: metric against a parameter, heatmap, Pareto front",
        description="Figures of a study folder (PNG, SVG or PDF by --figure-format, written "
        "atomically into DIR/plots/ unless --out): with one varied parameter, each metric "
        "against it; with two, a heatmap per metric (the best cell outlined where one alone "
        "is best); with --pareto M1 M2, the runs in the plane of two metrics with their "
        "Pareto front (both minimized).  Axes are named with their units.")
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
    p.add_argument("--out", metavar="FILE.png", help="write the one figure to this file (its "
                   "suffix that of --figure-format)")
    _figure_args(p, 120)
    p.set_defaults(func=cmd_sweep_plot)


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
        _figure_file(args.out, args.figure_format, "--out")
        jobs = [(Path(args.out),) + jobs[0][1:]]
    for path, draw, kwargs, size in jobs:
        if args.out is None:
            path = path.with_suffix("." + args.figure_format)
        sp.save(draw, path, title=title, size=size, dpi=args.dpi, **kwargs)
        print(f"wrote {path}")
    return 0


def _scenario_text(sc: dict) -> str:
    if sc.get("kind") == "paper":
        return f"{sc['case']} ({sc['mode']})"
    if sc.get("kind") == "drilling":
        return f"drilling job {Path(sc.get('job_path') or '').name}"
    return f"motion ({sc.get('mode')}, {sc.get('t_move'):g} s)"
