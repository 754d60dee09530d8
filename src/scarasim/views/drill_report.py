"""The folder of a simulated drilling job: per-hole table, time series, summary and figures,
each written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from ..common.fileio import write_text
from ..jobs.drilling import JobResult, holes_csv_text, result_json


def write_outputs(result: JobResult, out_dir, *, figures: bool = True) -> list[str]:
    """Write DIR/holes.csv, DIR/summary.json, DIR/timeseries.csv, DIR/kinematic.csv and the
    figures (DIR/plate.png, DIR/workspace.png and the closed-loop set), each atomically.  Returns the names."""
    from ..sim.simulation import kinematic_run

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    write_text(out / "holes.csv", holes_csv_text(result))
    written.append("holes.csv")
    result.result.write_csv(out / "timeseries.csv")
    written.append("timeseries.csv")
    # a per-hole run keeps every stride-th sample: the kinematic series likewise
    stride = result.result.summary.get("series_stride", 1)
    kin = kinematic_run(result.job.robot, result.plan.reference, t_end=result.result.t[-1],
                        dt_out=result.job.dt_out * stride)
    kin.write_csv(out / "kinematic.csv")
    written.append("kinematic.csv")
    if figures:
        from . import drill_plotting, plotting

        written.append(drill_plotting.save_plate_figure(result, out / "plate.png"))
        written.append(drill_plotting.save_workspace_figure(result.job, out / "workspace.png"))
        written += plotting.save_case_figures(result.result, kin, result.job.robot, out,
                                              f"{result.job.name}: drilling cycle "
                                              f"({result.summary['controller']})")
    summary = result_json(result)
    summary["files"] = written + ["summary.json"]
    write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    written.append("summary.json")
    return written
