"""Run directories: time series, summary and figures of a simulation, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from ..common.fileio import write_text


def write_run(out_dir, robot, reference, closed, kinematic, *, title: str,
              figures: bool = True) -> dict:
    """Write DIR/timeseries.csv (closed loop), DIR/kinematic.csv, DIR/summary.json and the
    figures.  Returns the summary written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"title": title, "robot": robot.name, "reference": reference.kind,
               "closed_loop": dict(closed.summary)}
    write_text(out / "timeseries.csv", closed.to_csv_text())
    write_text(out / "kinematic.csv", kinematic.to_csv_text())
    if figures:
        from . import plotting

        summary["figures"] = plotting.save_case_figures(closed, kinematic, robot, out, title)
    write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


TABLE_HEADER = (f"{'case':<16}{'final err th1':>14}{'th2':>11}{'d3':>10}"
                f"{'max track th1':>14}{'th2':>10}{'path dev':>10}{'peak I':>22}{'sat. time':>20}")
TABLE_UNITS = (f"{'':<16}{'[mrad]':>14}{'[mrad]':>11}{'[mm]':>10}{'[mrad]':>14}{'[mrad]':>10}"
               f"{'[mm]':>10}{'[A] m1/m2/m3':>22}{'[s] m1/m2/m3':>20}")


def table_row(name: str, s: dict) -> str:
    peak = "/".join(f"{v:.2f}" for v in s["peak_current_a"])
    sat = "/".join(f"{v:.3f}" for v in s["saturated_time_s"])
    return (f"{name:<16}{1e3 * s['final_error_theta1_rad']:>14.2e}"
            f"{1e3 * s['final_error_theta2_rad']:>11.2e}{1e3 * s['final_error_d3_m']:>10.3f}"
            f"{1e3 * s['max_tracking_error_theta1_rad']:>14.3f}"
            f"{1e3 * s['max_tracking_error_theta2_rad']:>10.3f}"
            f"{s['max_path_deviation_mm']:>10.3f}{peak:>22}{sat:>20}")
