"""The drilling CLI on hole programs (exit status, FILE:LINE errors as one line) and the plate
figure's rules: true scale, a fixed error-vector scale, failing bars in another colour, µm,
no Python list in the title, the worst holes listed, and the workspace figure."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from matplotlib.colors import to_hex

from scarasim.cli.main import main
from scarasim.jobs import drilling
from scarasim.views import drill_plotting

matplotlib.use("Agg")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def example():
    return drilling.simulate_job(drilling.load_job(EXAMPLES / "drill_job.toml"))


def test_plate_figure_rules(example):
    fig = drill_plotting.plate_figure(example)
    plate, ax_xy, ax_dep = fig.axes
    assert "[" not in plate.get_title() and "given order" in plate.get_title()
    assert ax_xy.get_ylabel() == "x-y error [µm]" and ax_dep.get_ylabel() == "|depth error| [µm]"
    assert plate.get_aspect() == 1.0  # true scale
    labels = [t.get_text() for t in plate.get_legend().get_texts()]
    assert any(f"x {drill_plotting.ERROR_SCALE:g} (1 µm drawn as 1 mm" in t for t in labels)
    # the quiver draws each error at ERROR_SCALE, in mm on the plate
    q = [c for c in plate.collections if hasattr(c, "U")][0]
    h = example.holes[0]
    assert q.U[0] == pytest.approx(h.x_error_mm * drill_plotting.ERROR_SCALE)
    assert q.V[0] == pytest.approx(h.y_error_mm * drill_plotting.ERROR_SCALE)
    # the plate fills its axes: the view has the box's aspect (true scale, no empty band)
    xs = [1e3 * h.x for h in example.job.holes]
    fig.canvas.draw()
    x0, x1 = plate.get_xlim()
    y0, y1 = plate.get_ylim()
    assert x0 <= min(xs) and x1 >= max(xs)
    box = plate.get_window_extent()
    assert (x1 - x0) / (y1 - y0) == pytest.approx(box.width / box.height, rel=1e-3)


def test_failing_bars_are_red_and_the_worst_listed(example):
    job = dataclasses.replace(example.job, tol_xy_mm=5e-7, tol_depth_mm=1.0)
    holes = tuple(dataclasses.replace(h, number=k + 1) for k, h in
                  enumerate(example.holes * 4))  # 40 holes: beyond LABEL_ALL_UP_TO
    job = dataclasses.replace(job, holes=tuple(
        dataclasses.replace(j, number=k + 1) for k, j in enumerate(job.holes * 4)))
    result = dataclasses.replace(example, job=job, holes=holes)
    fig = drill_plotting.plate_figure(result)
    plate, ax_xy, _ = fig.axes
    fails = [h.xy_error_mm > job.tol_xy_mm for h in holes]
    colors = [to_hex(p.get_facecolor()) for p in ax_xy.patches]
    assert colors == [drill_plotting.FAIL_COLOR if f else "#2ca02c" for f in fails]
    assert 0 < sum(fails) < len(fails)
    listed = [t.get_text() for t in plate.get_legend().get_texts() if t.get_text().startswith(
        "hole ")]
    assert len(listed) == drill_plotting.N_WORST
    worst = max(holes, key=lambda h: h.xy_error_mm)
    assert listed[0].startswith(f"hole {worst.number}: ")


def test_workspace_figure_draws_every_hole():
    job = drilling.load_job(EXAMPLES / "pcb_board_job.toml")
    fig = drill_plotting.workspace_figure(job)
    line = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "256 holes"][0]
    np.testing.assert_allclose(line.get_xdata(), [h.x for h in job.holes])


def test_cli_program_error_is_one_line(tmp_path, capsys):
    (tmp_path / "p.nc").write_text("G21\nT1 M06\nG81 X0 Y0 R2 Z-3\nG76\n")
    text = (EXAMPLES / "part_bracket_job.toml").read_text().replace('"part_bracket.nc"', '"p.nc"')
    (tmp_path / "job.toml").write_text(text)
    rc = main(["drill", str(tmp_path / "job.toml"), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert f"{tmp_path / 'p.nc'}:4: G76: unknown code" in err


def test_cli_program_job_runs_and_splits_the_cycle(tmp_path, capsys):
    (tmp_path / "b.drl").write_text("M48\nINCH,TZ\nT01C0.0315\n%\nT01\nX0Y0\nX0.6\nM30\n")
    text = (EXAMPLES / "pcb_board_job.toml").read_text().replace('"pcb_board.drl"', '"b.drl"')
    text = text.split("[[tools]]")[0] + "[[tools]]\ntool = 1\ndepth = 0.0018\n[controller]\n" \
        'type = "pid"\n'
    (tmp_path / "job.toml").write_text(text)
    rc = main(["drill", str(tmp_path / "job.toml"), "--out", str(tmp_path / "o"), "--quiet",
               "--json"])
    import json

    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["n_holes"] == 2 and out["simulation"] == "per-hole"
    split = out["time_split_s"]
    assert sum(split.values()) == pytest.approx(out["cycle_time_s"])
    assert split["dwell"] == pytest.approx(2 * 0.3) and split["tool_change"] == 0.0
    assert abs(out["holes"][1]["x"] - out["holes"][0]["x"]) == pytest.approx(
        0.6 * 0.0254 * np.cos(np.radians(5.0)))
    assert not (tmp_path / "o" / "plate.png").exists()  # figures only with --figures
