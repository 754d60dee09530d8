"""`scarasim sweep STUDY.toml --out DIR`: a design study run locally or on Dask (issue 9)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ._common import UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="run a design study (parameter sweep) locally or on a Dask cluster",
        description="Run every run of a study file (TOML: [study] robot, method, metrics; "
        "[scenario]; [[parameter]] key with values or range) and stream one row per run "
        "(the varied values, the metrics, status, error) to DIR/results.parquet.  A failing "
        "run is recorded and the study goes on; a killed study continues with --resume.  Runs "
        "that share a joint reference go through simulate_batch's compiled loop together, "
        "with the numbers of their one-by-one runs.  See examples/study_gear_vs_gain.toml.")
    p.add_argument("study", metavar="STUDY.toml", help="the study file")
    p.add_argument("--out", metavar="DIR", help="study folder for results.parquet, study.json "
                   "(required unless --dry-run)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: in-process for runs that go "
                   "through the batch, which uses every core; else timed, then every core "
                   "if processes pay; 1 runs in-process)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="submit to an existing Dask distributed scheduler, e.g. "
                   "tcp://10.0.0.5:8786 (its workers need scarasim installed)")
    p.add_argument("--resume", action="store_true",
                   help="continue the study in DIR: compute only the runs it lacks (a "
                   "damaged part file is set aside as *.corrupt and its runs computed again)")
    p.add_argument("--chunk-size", type=int, metavar="N",
                   help="runs per task (default: about 4 tasks per worker, at most 8 "
                   "runs, or 8 to 64 where the runs go through the batch)")
    p.add_argument("--dry-run", action="store_true",
                   help="validate the study, build every planned variant's robot (warn of "
                   "values the robot file refuses) and print the plan; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=cmd_sweep)


def _fmt(v) -> str:
    return f"{v:.5g}" if isinstance(v, float) else str(v)


def _print_plan(study, runs, check) -> None:
    """The dry run's report: the values, the metrics, the robot file's verdict, the runs."""
    # only the dry run warns: a real run records them as failed runs and lists them at the end
    if check.refused:
        print(f"scarasim sweep: warning: {check.warning(study.path)}", file=sys.stderr)
    for p in study.parameters:
        shown = (", ".join(f"{v:g}" for v in p.values) if p.values is not None
                 else f"{p.scale} uniform in [{p.low:g}, {p.high:g}], seed {study.seed}")
        print(f"  {p.key}: {shown}")
    print(f"  metrics: {', '.join(study.metrics)}")
    if not check.refused:
        print(f"  {check.summary()}")
    for r in runs[:5]:
        print(f"  run {r.index} ({r.run_id}): "
              + ", ".join(f"{k} = {v:g}" for k, v in r.values))
    if len(runs) > 5:
        print(f"  ... {len(runs) - 5} more")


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
    check = sweep.check_variants(study, runs)  # every run refused: an error, nothing run
    print(f"study {study.name}: {study.scenario.describe()} on robot {study.robot.name}, "
          f"{len(runs)} runs ({over})")
    if args.dry_run:
        _print_plan(study, runs, check)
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
    for text in outcome.warnings:
        print(f"scarasim sweep: warning: {text}", file=sys.stderr)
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
