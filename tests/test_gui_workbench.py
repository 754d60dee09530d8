"""The browser tool as a workbench (issue 20): the API's editable values, error columns,
workspace boundary and drilling jobs against the library called directly; and the page in
headless Chromium: the 3-D view's tool point against robot.fk, playback in sync, edit and
compare, drilling, export, 20,000 samples, the phone layout.

Screenshots go to pytest's tmp_path (kept by pytest for the last runs), or to the directory
named by SCARASIM_SCREENSHOTS.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from scarasim.jobs.drilling.job_file import load_job
from scarasim.jobs.drilling.run import simulate_job
from scarasim.model.kinematics import reachable_xy
from scarasim.motion import scenarios
from scarasim.sim.metrics import path_deviation
from scarasim.sim.simulation import simulate
from scarasim.views.gui import server as gui_server
from scarasim.views.gui import workbench

DEG = math.pi / 180
JOB_FILE = workbench.EXAMPLES_DIR / "drill_job.toml"
WIDE, PHONE = (1400, 900), (390, 844)


def _call(api, method, path, body=None):
    return api.handle(method, path, None if body is None else json.dumps(body).encode())


@pytest.fixture(scope="module")
def api(paper):
    return gui_server.Api(paper)


@pytest.fixture(scope="module")
def direct_job(paper):
    """The shipped job simulated by the library itself (on the paper robot, as the page)."""
    return simulate_job(load_job(JOB_FILE), robot=paper)


# --------------------------------------------------------------------------- the API


def test_parameters_are_the_robot_files_values(api, paper):
    status, ans = _call(api, "GET", "/api/parameters")
    assert status == 200 and ans["payload"] is True
    got = {f["key"]: f["value"] for f in ans["fields"]}
    assert got["payload.mass"] == 0.0 and got["payload.offset.2"] == 0.0  # none in paper.toml
    assert got["controller.kp.1"] == paper.controller.kp[0] == 600
    assert got["controller.kd.3"] == paper.controller.kd[2]
    assert got["drives.2.gear_ratio"] == paper.drives[1].gear_ratio == 220
    assert got["drives.3.worm_wheel_diameter"] == 0.03 and "drives.3.gear_ratio" not in got


def test_edited_gain_is_the_library_run_with_that_value(api, paper):
    values = {"controller.kp.1": 300.0, "drives.1.Vs": 30.0}
    status, ans = _call(api, "POST", "/api/simulate", {"case": "paper-3", "values": values})
    assert status == 200, ans
    robot = paper.with_values(values)
    direct = simulate(robot, scenarios.paper_reference(robot, "paper-3"), dt_out=2e-3)
    assert ans["summary"]["max_path_deviation_mm"] == direct.summary["max_path_deviation_mm"]
    assert ans["supply_voltage"][0] == 30.0
    c = ans["columns"]
    # the error columns: q - q_ref per sample, and the distance from the ideal path
    assert np.allclose(c["e1"], direct["q1"] - direct["q1_ref"], atol=1e-9)
    assert max(c["path_dev"]) * 1e3 == pytest.approx(direct.summary["max_path_deviation_mm"],
                                                     abs=1e-7)
    # the unedited robot gives another run (the edit did act)
    plain = simulate(paper, scenarios.paper_reference(paper, "paper-3"), dt_out=2e-3)
    assert plain.summary["max_path_deviation_mm"] != direct.summary["max_path_deviation_mm"]


def test_an_edited_payload_is_the_library_run_with_that_payload(api, paper):
    """The paper robot has no [payload]: editing one adds the section (a real plant) and the
    run equals simulate() of that robot; the quill holds the extra weight."""
    from scarasim import robot_from_dict

    status, ans = _call(api, "GET", "/api/parameters", None)
    keys = {f["key"] for f in ans["fields"]}
    assert {"payload.mass", "payload.inertia", "payload.offset.1"} <= keys and ans["payload"]
    values = {"payload.mass": 0.5, "payload.offset.1": 0.01}
    status, ans = _call(api, "POST", "/api/simulate", {"case": "paper-3", "values": values})
    assert status == 200, ans
    data = paper.to_dict()
    data["payload"] = {"mass": 0.5, "offset": [0.01, 0.0]}
    robot = robot_from_dict(data)
    direct = simulate(robot, scenarios.paper_reference(robot, "paper-3"), dt_out=2e-3)
    assert ans["summary"]["max_path_deviation_mm"] == direct.summary["max_path_deviation_mm"]
    plain = simulate(paper, scenarios.paper_reference(paper, "paper-3"), dt_out=2e-3)
    assert abs(direct["i3"][-1]) > abs(plain["i3"][-1])  # more weight on the quill drive
    status, ans = _call(api, "POST", "/api/simulate",
                        {"case": "paper-3", "values": {"payload.mass": -1.0}})
    assert status == 422 and "payload.mass" in ans["fields"]


@pytest.mark.parametrize("values, key, words", [
    ({"controller.kp.1": -5}, "controller.kp.1", "must be 3 finite numbers >= 0"),
    ({"drives.2.R": "abc"}, "drives.2.R", "must be a finite number; got 'abc'"),
    ({"geometry.L1": 0.3}, "geometry.L1", "not an editable value"),
    ({"drives.1.efficiency": 2.0}, "drives.1.efficiency", "not an editable value"),
    ([1, 2], "values", "must be an object"),
])
def test_bad_edited_values_get_a_message_per_field(api, values, key, words):
    status, ans = _call(api, "POST", "/api/simulate", {"case": "paper-3", "values": values})
    assert status == 422
    assert words in ans["fields"][key] and words in ans["error"]
    assert "\n" not in ans["error"]


def test_two_bad_values_are_named_each_beside_its_field(api):
    status, ans = _call(api, "POST", "/api/simulate", {"case": "paper-3", "values": {
        "controller.kd.2": -1, "drives.1.Vs": 0, "controller.kp.3": 100}})
    assert status == 422 and set(ans["fields"]) == {"controller.kd.2", "drives.1.Vs"}
    assert "kd" in ans["fields"]["controller.kd.2"] and "Vs" in ans["fields"]["drives.1.Vs"]


def test_workspace_boundary_is_the_reachable_region(api, paper):
    from matplotlib.path import Path as Polygon

    status, ans = _call(api, "GET", "/api/workspace")
    polys = [np.array(p) for p in ans["boundary"]]
    assert len(polys) == 2  # theta2 >= 0 and theta2 <= 0
    r = np.hypot(*np.vstack(polys).T)  # the outer and inner radii are on it
    assert r.max() == pytest.approx(0.4, abs=1e-6) and r.min() == pytest.approx(
        math.sqrt(0.25**2 + 0.15**2 + 2 * 0.25 * 0.15 * math.cos(150 * DEG)), abs=1e-6)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.42, 0.42, size=(20000, 2))
    inside = np.zeros(len(pts), bool)
    edge = np.full(len(pts), np.inf)
    for p in polys:
        inside |= Polygon(p).contains_points(pts)
        edge = np.minimum(edge, path_deviation(np.vstack([p, p[:1]]), pts))
    # away from the drawn edges by more than a chord's sagitta (0.4 m (1 - cos(0.74 deg)))
    far = edge > 1e-4
    assert far.sum() > 19000
    assert np.array_equal(inside[far], reachable_xy(paper, pts[far, 0], pts[far, 1]))


def test_jobs_are_listed_and_planned(api):
    status, ans = _call(api, "GET", "/api/jobs")
    names = [j["name"] for j in ans["jobs"]]
    assert "drill_job.toml" in names
    text = ans["jobs"][names.index("drill_job.toml")]["text"]
    assert text == JOB_FILE.read_text(encoding="utf-8")
    status, plan = _call(api, "POST", "/api/drill", {"toml": text, "plan_only": True})
    job = load_job(JOB_FILE)
    assert status == 200
    assert [(h["x"], h["y"], h["depth"]) for h in plan["holes"]] == \
        [(h.x, h.y, h.depth) for h in job.holes]
    assert plan["plate"]["surface_z"] == job.surface_z == -0.045


@pytest.mark.parametrize("text, words", [
    ("name = [", "not valid TOML"),
    ('robot = "/etc/passwd"', "give a preset name"),
    ("name = 'x'", "section [plate] missing"),
])
def test_bad_jobs_are_refused_in_one_line(api, text, words):
    status, ans = _call(api, "POST", "/api/drill", {"toml": text, "plan_only": True})
    assert status in (400, 422) and words in ans["error"] and "\n" not in ans["error"]


def test_drill_asks_no_more_of_the_server_than_a_page_may(api):
    text = JOB_FILE.read_text(encoding="utf-8")
    many = text + "".join(f"[[holes]]\nx = {0.2 + 0.001 * k}\ny = 0.1\ndepth = 0.005\n"
                          for k in range(91))
    status, ans = _call(api, "POST", "/api/drill", {"toml": many, "plan_only": True})
    assert status == 422 and "101 holes; the page runs at most 100" in ans["error"]
    fine = text + "[output]\ndt = 1e-5\n"  # 23.6 s in 2.4 million samples
    status, ans = _call(api, "POST", "/api/drill", {"toml": fine})
    assert status == 422 and "at most 120 s and 500000 samples" in ans["error"]


def test_drill_is_bounded_like_simulations(paper):
    api = gui_server.Api(paper, max_simulations=1)
    api._sim_slots.acquire()  # one drilling job or simulation running
    try:
        status, ans = _call(api, "POST", "/api/drill",
                            {"toml": JOB_FILE.read_text(encoding="utf-8")})
        assert status == 429 and "1 simulations are running" in ans["error"]
    finally:
        api._sim_slots.release()


def test_drill_answers_the_library_result(api, direct_job):
    status, ans = _call(api, "POST", "/api/drill",
                        {"toml": JOB_FILE.read_text(encoding="utf-8"), "name": "drill_job.toml"})
    assert status == 200, ans
    d = ans["drill"]
    assert d["summary"]["cycle_time_s"] == direct_job.summary["cycle_time_s"]
    assert [h["xy_error_mm"] for h in d["holes"]] == [h.xy_error_mm for h in direct_job.holes]
    assert ans["n_samples"] <= gui_server.MAX_SAMPLES < direct_job.result.t.size
    assert ans["columns"]["t"][1] == pytest.approx(direct_job.result.t[2], abs=1e-6)  # stride 2


def test_vendored_files_are_whole_and_local():
    vendor = Path(gui_server.STATIC_DIR) / "vendor"
    names = {p.name for p in vendor.iterdir()}
    assert {"three.module.min.js", "OrbitControls.js", "three-LICENSE"} <= names
    assert "MIT License" in (vendor / "three-LICENSE").read_text()
    for p in vendor.glob("*.js"):
        text = p.read_text(encoding="utf-8")
        assert "fetch(\"http" not in text and "import('http" not in text
    import hashlib

    listed = dict(line.split()[::-1] for line in (vendor / "README.txt").read_text()
                  .splitlines() if len(line.split()) == 2 and len(line.split()[0]) == 64)
    assert set(listed) == {"three.module.min.js", "OrbitControls.js", "three-LICENSE"}
    for name, digest in listed.items():  # as copied from the npm package three@0.170.0
        assert hashlib.sha256((vendor / name).read_bytes()).hexdigest() == digest, name
    assert 'const t="170"' in (vendor / "three.module.min.js").read_text()[:200]


# --------------------------------------------------------------------------- in Chromium


# the same Chromium and server as the first browser tests (module-scoped here too)
from test_gui_browser import browser, server  # noqa: E402,F401  (pytest fixtures)


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    where = os.environ.get("SCARASIM_SCREENSHOTS")
    path = Path(where) if where else tmp_path_factory.mktemp("screenshots")
    path.mkdir(parents=True, exist_ok=True)
    return path


def _open(browser, server, size):
    """A page at ``size``; every request to another host than the server is failed (and
    recorded), script errors and console errors are recorded."""
    context = browser.new_context(viewport={"width": size[0], "height": size[1]},
                                  accept_downloads=True)
    pg = context.new_page()
    pg.outside, pg.errors = [], []

    def route(r):
        if r.request.url.startswith(server.url):
            r.continue_()
        else:
            pg.outside.append(r.request.url)
            r.abort()

    context.route("**/*", route)
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    pg.on("console", lambda m: pg.errors.append(m.text) if m.type == "error" else None)
    pg.goto(server.url)
    pg.wait_for_selector("body[data-ready=true]", timeout=20000)
    return context, pg


@pytest.fixture
def page(browser, server):
    context, pg = _open(browser, server, WIDE)
    yield pg
    context.close()
    assert not pg.outside, f"requests outside the local server: {pg.outside}"
    # a 4xx answer the page shows is logged by Chromium as a failed resource: allowed
    assert not [e for e in pg.errors if "status of 4" not in e], pg.errors


def _run_sim(pg, case="paper-3", n_runs=None):
    n = n_runs if n_runs is not None else len(pg.evaluate("window.scarasim.runs()")) + 1
    pg.select_option("#sim-case", case)
    pg.click("#sim-run")
    pg.wait_for_function(f"window.scarasim.runs().length === {min(n, 4)} && "
                         "document.getElementById('sim-status').dataset.state === 'done'",
                         timeout=180_000)


def _scrub(pg, k):
    pg.evaluate(f"(() => {{ const s = document.getElementById('scrub'); s.value = '{k}'; "
                "s.dispatchEvent(new Event('input')); })()")


SNAPSHOT = """() => ({
  frame: window.scarasim.frame(), scrub: Number(document.getElementById('scrub').value),
  tool3d: window.scarasim.toolPoint(),
  top: ['cx', 'cy'].map(a => Number(document.getElementById('top-tool').getAttribute(a))),
  boxes: ['theta1', 'theta2', 'd3', 'theta4'].map(n => Number(document.getElementById(n + '-number').value)),
  readout: ['x', 'y', 'z'].map(n => Number(document.getElementById('pose-' + n).textContent)),
  cursor: state.plots['plot-joints'].cursorIndex,
})"""


def _assert_one_instant(snap, robot, result):
    """Every view, the sliders' boxes and the readout show sample snap['frame'] of result."""
    k = snap["frame"]
    assert snap["scrub"] == k and snap["cursor"] == k
    q = np.array([result[f"q{j}"][k] for j in (1, 2, 3, 4)])
    T = robot.fk(q)
    assert snap["tool3d"] == pytest.approx(T[:3, 3], abs=2e-7)  # the 3-D view: robot.fk
    assert snap["top"] == pytest.approx(T[:2, 3], abs=2e-7)
    assert snap["readout"] == pytest.approx(1e3 * T[:3, 3], abs=1.1e-3)
    shown = np.array(snap["boxes"]) * [DEG, DEG, 1e-3, DEG]
    assert shown == pytest.approx(q, abs=0.0051 * DEG)


def test_3d_view_tool_point_is_robot_fk(page, paper, shots):
    q = np.array(json.loads(page.get_attribute("#pose-readout", "data-q")))
    assert page.evaluate("window.scarasim.toolPoint()") == pytest.approx(
        paper.fk(q)[:3, 3].tolist(), abs=1e-12)
    page.fill("#theta1-number", "-40")
    page.dispatch_event("#theta1-number", "change")
    page.wait_for_function("JSON.parse(document.getElementById('pose-readout').dataset.q)[0] "
                           "< -0.6")
    page.fill("#d3-number", "30")
    page.dispatch_event("#d3-number", "change")
    page.wait_for_function("JSON.parse(document.getElementById('pose-readout').dataset.q)[2] "
                           "=== 0.03")
    q = np.array(json.loads(page.get_attribute("#pose-readout", "data-q")))
    assert q[0] == pytest.approx(-40 * DEG)
    assert page.evaluate("window.scarasim.toolPoint()") == pytest.approx(
        paper.fk(q)[:3, 3].tolist(), abs=1e-12)
    # the canvas is drawn (not blank): many colours in it
    colours = page.evaluate("""() => { const c = document.querySelector('#view-3d canvas');
        const g = document.createElement('canvas'); g.width = c.width; g.height = c.height;
        const x = g.getContext('2d'); x.drawImage(c, 0, 0);
        const d = x.getImageData(0, 0, g.width, g.height).data, seen = new Set();
        for (let i = 0; i < d.length; i += 4 * 7) seen.add(d[i] << 16 | d[i + 1] << 8 | d[i + 2]);
        return seen.size; }""")
    assert colours > 50
    # orbit: a drag turns the camera; the tool point stays where robot.fk puts it
    box = page.locator("#view-3d canvas").bounding_box()
    page.mouse.move(box["x"] + 100, box["y"] + 100)
    page.mouse.down()
    page.mouse.move(box["x"] + 220, box["y"] + 140, steps=8)
    page.mouse.up()
    assert page.evaluate("window.scarasim.toolPoint()") == pytest.approx(
        paper.fk(q)[:3, 3].tolist(), abs=1e-12)
    page.screenshot(path=str(shots / "wide_1_3d_view.png"))


def test_playback_keeps_every_view_on_one_sample(page, paper, shots):
    direct = simulate(paper, scenarios.paper_reference(paper, "paper-3"), dt_out=2e-3)
    _run_sim(page)
    for k in (0, 400, 777, 1250):  # scrub
        _scrub(page, k)
        _assert_one_instant(page.evaluate(SNAPSHOT), paper, direct)
    page.click("#play")
    snaps = []
    for _ in range(6):  # during play: each snapshot is read in one go, between frames
        page.wait_for_timeout(120)
        snaps.append(page.evaluate(SNAPSHOT))
    page.click("#play")
    frames = [s["frame"] for s in snaps]
    assert frames == sorted(frames) and frames[-1] > frames[0]  # it did play
    for s in snaps:
        _assert_one_instant(s, paper, direct)
    assert page.text_content("#pose-readout").count("mm") == 3
    page.screenshot(path=str(shots / "wide_2_playback.png"))
    # a joint slider takes over again: playback stops, the sliders drive the robot
    page.focus("#theta2-slider")
    page.keyboard.press("ArrowLeft")
    page.wait_for_function("window.scarasim.mode() === 'joints' && "
                           "document.getElementById('pose-readout').dataset.state === 'ok'")
    q = np.array(json.loads(page.get_attribute("#pose-readout", "data-q")))
    assert page.evaluate("window.scarasim.toolPoint()") == pytest.approx(
        paper.fk(q)[:3, 3].tolist(), abs=1e-12)


def test_edit_values_compare_runs(page, paper, shots):
    page.fill("#edit-controller-kp-1", "-5")
    page.fill("#edit-drives-2-gear_ratio", "")  # emptied: no number
    page.click("#sim-run")
    page.wait_for_function("document.getElementById('sim-error').textContent.length > 0")
    assert "kp" in page.text_content("#edit-controller-kp-1-error")
    assert "must be a finite number" in page.text_content("#edit-drives-2-gear_ratio-error")
    assert page.text_content("#sim-error") == \
        "refused robot values: controller.kp.1, drives.2.gear_ratio (see the messages beside them)"
    page.screenshot(path=str(shots / "wide_3_field_errors.png"), full_page=True)
    page.fill("#edit-controller-kp-1", "300")  # typing clears that field's stale message
    assert page.text_content("#edit-controller-kp-1-error") == ""
    assert page.text_content("#edit-drives-2-gear_ratio-error") != ""
    page.fill("#edit-drives-2-gear_ratio", "220")
    _run_sim(page, n_runs=1)
    page.click("#edit-reset")
    _run_sim(page, n_runs=2)
    edited = paper.with_values({"controller.kp.1": 300})
    for robot, run in ((edited, 1), (paper, 2)):
        d = simulate(robot, scenarios.paper_reference(robot, "paper-3"), dt_out=2e-3)
        text = page.text_content(f"#runs li[data-run='{run}']")
        assert f"max path deviation {d.summary['max_path_deviation_mm']:.3f} mm" in text
    assert "kp.1 = 300" in page.text_content("#runs li[data-run='1']")
    for pid in ("plot-deviation", "plot-errors", "plot-joints", "plot-currents", "plot-path"):
        legend = page.text_content(f"#{pid} .plot-legend")
        assert "(run 1)" in legend and "(run 2)" in legend, pid
    for n in (3, 4, 5):  # at most four runs are kept
        _run_sim(page, case="paper-1", n_runs=n)
    assert [r.split(":")[0] for r in page.evaluate("window.scarasim.runs()")] == \
        ["run 2", "run 3", "run 4", "run 5"]
    page.screenshot(path=str(shots / "wide_4_compare.png"))


def test_drilling_job(page, paper, direct_job, shots):
    page.wait_for_function("document.querySelectorAll('#holes-top .hole').length === 10")
    cx = page.eval_on_selector_all("#holes-top .hole", "els => els.map(e => [Number("
                                   "e.getAttribute('cx')), Number(e.getAttribute('cy'))])")
    assert cx == [[h.x, h.y] for h in direct_job.job.holes]
    page.click("#drill-run")
    page.wait_for_selector("#drill-holes:not([hidden])", timeout=300_000)
    rows = page.locator("#drill-holes tbody tr")
    assert rows.count() == 10
    for k, h in enumerate(direct_job.holes):
        cells = rows.nth(k).locator("td").all_text_contents()
        assert int(cells[0]) == h.number
        assert float(cells[4]) == pytest.approx(1e3 * h.xy_error_mm, abs=1e-4)
        assert float(cells[5]) == pytest.approx(1e3 * h.depth_error_mm, abs=1e-3)
        assert cells[7] == "ok"
    cycle = direct_job.summary["cycle_time_s"]
    assert f"{cycle:.3f} s" in page.text_content("#drill-summary")
    assert "10 of 10" in page.text_content("#drill-summary")
    assert page.evaluate("window.scarasim.runs()")[-1].startswith("run 1: drilling plate-10")
    page.screenshot(path=str(shots / "wide_5_drilling.png"), full_page=True)
    # a file with an error: the server's message, and the holes are gone
    page.set_input_files("#drill-file", files=[{"name": "bad.toml", "mimeType": "text/plain",
                                                "buffer": b"name = 'x'\n[plate]\nsurface_z = 9\n"}])
    page.wait_for_function("document.getElementById('drill-error').textContent.length > 0")
    assert "bad.toml" in page.text_content("#drill-error")
    assert page.locator("#holes-top .hole").count() == 0


def test_export_csv_svg_png(page, paper, shots):
    direct = simulate(paper, scenarios.paper_reference(paper, "paper-3"), dt_out=2e-3)
    _run_sim(page)
    with page.expect_download() as dl:
        page.click("#export-csv")
    rows = list(csv.reader(io.StringIO(Path(dl.value.path()).read_text())))
    assert rows[0][:4] == ["t [s]", "q1 [rad]", "q2 [rad]", "q3 [m]"]
    assert len(rows) == 1 + direct.t.size
    for k in (0, 300, 1250):
        assert float(rows[1 + k][1]) == pytest.approx(direct["q1"][k], abs=1e-6)
        assert float(rows[1 + k][9]) == pytest.approx(direct["x"][k], abs=1e-7)
    with page.expect_download() as dl:
        page.click("#plot-deviation .export-svg")
    svg = Path(dl.value.path()).read_text()
    assert dl.value.suggested_filename.endswith(".svg") and svg.startswith("<svg")
    import xml.etree.ElementTree as ET

    root = ET.fromstring(svg)
    assert len(root.findall(".//{http://www.w3.org/2000/svg}polyline")) >= 1
    assert "path deviation" in svg and "stroke:" in svg  # legend drawn in, styles inlined
    with page.expect_download() as dl:
        page.click("#plot-currents .export-png")
    png = Path(dl.value.path()).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    (shots / "export_currents.png").write_bytes(png)


def test_20000_samples_are_drawn_decimated_with_their_peaks(page, paper):
    page.fill("#sim-dt", "0.12502")  # ms: 2.5 s in 19998 steps
    _run_sim(page)
    n = page.evaluate("state.sim.n_samples")
    assert 19_000 < n <= 20_000
    for pid in ("plot-currents", "plot-voltages", "plot-joints", "plot-deviation"):
        got = page.evaluate(f"""() => {{
          const p = state.plots['{pid}'], s = p._s, ser = p.series[0];
          const line = document.querySelector('#{pid} polyline.plot-line');
          const ys = line.getAttribute('points').split(' ').map(v => Number(v.split(',')[1]));
          const data = ser.y.filter(v => v !== null).map(s.sy);
          return {{points: ys.length, ymin: Math.min(...ys), ymax: Math.max(...ys),
                   dmin: Math.min(...data), dmax: Math.max(...data), pw: s.pw}}; }}""")
        assert got["points"] <= 4 * got["pw"] + 4, pid  # a few per pixel column
        assert got["ymin"] == pytest.approx(got["dmin"], abs=0.01), pid  # peaks kept
        assert got["ymax"] == pytest.approx(got["dmax"], abs=0.01), pid


def test_stale_messages_go_when_their_input_changes(page):
    page.fill("#sim-t-end", "50")
    page.click("#sim-run")
    page.wait_for_function("document.getElementById('sim-error').textContent.length > 0")
    page.fill("#sim-t-end", "2.5")
    assert page.text_content("#sim-error") == ""
    page.fill("#ik-x", "")
    page.click("#ik-solve")
    page.wait_for_function("document.getElementById('ik-message').classList.contains('error')")
    page.fill("#ik-x", "250")
    assert page.text_content("#ik-message") == ""
    page.fill("#theta1-number", "500")
    page.dispatch_event("#theta1-number", "change")
    page.wait_for_function("document.getElementById('joints-error').textContent.length > 0")
    page.fill("#theta1-number", "10")
    assert page.text_content("#joints-error") == ""


def test_workspace_is_a_vector_boundary(page, server):
    d = page.get_attribute("#workspace", "d")
    boundary = gui_server.Api(server.api.robot).handle("GET", "/api/workspace")[1]["boundary"]
    assert d.count("M") == len(boundary) == 2 and d.count("Z") == 2
    assert d.count("L") == sum(len(p) - 1 for p in boundary)
    assert "h" not in d and "v" not in d  # no raster cells


def test_phone_layout_has_no_horizontal_scroll(browser, server, shots):
    context, pg = _open(browser, server, PHONE)
    try:
        fits = "document.documentElement.scrollWidth <= innerWidth"
        assert pg.evaluate(fits)
        pg.screenshot(path=str(shots / "phone_1_start.png"), full_page=True)
        _run_sim(pg, n_runs=1)
        pg.wait_for_function("document.querySelectorAll('#holes-top .hole').length === 10")
        assert pg.evaluate(fits)
        # every control lies inside the screen's width, so it can be reached by scrolling down
        outside = pg.evaluate("""[...document.querySelectorAll('button, input, select')]
          .filter(e => e.offsetParent !== null)
          .filter(e => { const r = e.getBoundingClientRect(); return r.left < -1 || r.right > innerWidth + 1; })
          .map(e => e.id || e.className)""")
        assert outside == []
        pg.screenshot(path=str(shots / "phone_2_results.png"), full_page=True)
        pg.screenshot(path=str(shots / "phone_3_viewport.png"))
        assert pg.evaluate("window.scarasim.toolPoint()") is not None
    finally:
        context.close()
    assert not pg.outside, pg.outside
    assert not [e for e in pg.errors if "status of 4" not in e], pg.errors


def test_wide_layout_shows_plots_above_the_fold(page, shots):
    _run_sim(page, n_runs=1)
    box = page.locator("#plot-deviation svg").bounding_box()
    assert box["width"] >= 440 and box["height"] >= 230  # today's were about 280 x 150
    assert box["y"] < WIDE[1]  # begins above the fold at 1400 x 900
    assert page.evaluate("document.documentElement.scrollWidth <= innerWidth")
    # linked cursors: hovering one time plot shows the same time on the others
    page.mouse.move(box["x"] + 0.6 * box["width"], box["y"] + 0.5 * box["height"])
    t_hover = float(page.text_content("#plot-deviation .plot-readout").split()[2])
    for pid in ("plot-xy-time", "plot-errors", "plot-currents"):
        readout = page.text_content(f"#{pid} .plot-readout")
        assert readout.startswith(f"t = {t_hover:.3f}"), (pid, readout)
        assert page.locator(f"#{pid} .hover-line").count() == 1
    page.screenshot(path=str(shots / "wide_6_layout.png"))
