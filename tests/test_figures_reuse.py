"""Case figures drawn into figures drawn before (views/plotting.py: draw_case's reuse, the
spare figures of render_case): the same pixels as new figures."""

from __future__ import annotations

import numpy as np
import pytest

from scarasim.views import plotting


@pytest.fixture(scope="module")
def cases():
    import scarasim
    from scarasim.motion import scenarios
    from scarasim.sim.simulation import kinematic_run, simulate

    robot = scarasim.load_robot("paper")
    out = {}
    for case, mode in (("paper-3", "quintic"), ("paper-2", "step")):
        ref = scenarios.paper_reference(robot, case, mode=mode)
        closed = simulate(robot, ref, dt_out=5e-3)
        kin = kinematic_run(robot, ref, t_end=closed.t[-1], dt_out=5e-3)
        out[mode] = plotting.case_data(closed, kin, robot, ref)
    return out


def _pixels(fig, dpi=60):
    fig.set_dpi(dpi)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def _without_deviation_title(data):
    closed = plotting.Columns(dict(data["closed"]), {})  # no max_path_deviation_mm
    return {**data, "closed": closed}


@pytest.mark.parametrize("first, then", [("step", "quintic"), ("quintic", "step"),
                                         ("quintic", "no title")])
def test_a_figure_drawn_again_has_the_pixels_of_a_new_one(cases, first, then):
    data = _without_deviation_title(cases["quintic"]) if then == "no title" else cases[then]
    new = {n: _pixels(f) for n, f in plotting.draw_case(data, "B").items()}
    before = plotting.draw_case(cases[first], "A")
    for fig in before.values():
        _pixels(fig)
    spares = {n[:-len(".png")]: f for n, f in before.items()}
    again = plotting.draw_case(data, "B", reuse=spares)
    assert spares == {}  # each taken
    for name, fig in again.items():
        assert fig is before[name]
        assert np.array_equal(_pixels(fig), new[name]), name


def test_render_case_draws_the_next_run_into_the_figures_it_wrote(cases, tmp_path,
                                                                   monkeypatch):
    """`demo`'s figure workers: render_case of two runs, the second drawn into the figures of
    the first, each written file decoding to the pixels of the run drawn in new figures."""
    from PIL import Image

    monkeypatch.setattr(plotting, "_SPARE", {})
    kept = {}
    for mode in ("quintic", "step"):
        out = tmp_path / mode
        out.mkdir()
        assert plotting.render_case(cases[mode], out, "t", dpi=50) == \
            [f"{n}.png" for n in plotting.CASE_FIGURES]
        assert sorted(plotting._SPARE) == sorted(plotting.CASE_FIGURES)
        kept = kept or dict(plotting._SPARE)
        for name, fig in plotting.draw_case(cases[mode], "t").items():
            with Image.open(out / name) as im:
                assert np.array_equal(np.asarray(im.convert("RGBA")), _pixels(fig, 50)), name
    assert all(plotting._SPARE[n] is kept[n] for n in kept)  # the first run's, drawn into
