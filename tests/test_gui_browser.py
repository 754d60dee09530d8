"""The browser tool in a real headless Chromium (issue 6), driven by Playwright.

Debian's Chromium at /usr/bin/chromium is used (``make test`` installs it).  Where it is
missing the tests are skipped, except under CI (CI=true), where they fail.  Screenshots of each
state go to test-artifacts/ at the repository root.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from scarasim.motion import scenarios
from scarasim.views.gui import server as gui_server

CHROMIUM = "/usr/bin/chromium"
ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
LAUNCH_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
               "--disable-background-networking"]
DEG = math.pi / 180


def _unavailable(why: str):
    if os.environ.get("CI") == "true":
        pytest.fail(f"browser tests cannot run under CI: {why}")
    pytest.skip(why)


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).is_file():
        _unavailable(f"{CHROMIUM} is missing (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install -e '.[test]')")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=LAUNCH_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def server(paper):
    srv = gui_server.make_server(paper, port=0)
    gui_server.serve_in_thread(srv)
    yield srv
    srv.shutdown()
    srv.server_close()


@pytest.fixture
def page(browser, server):
    """A fresh page on the tool; afterwards: every request went to the local server, and the
    page raised no script error."""
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    pg = context.new_page()
    requests, errors = [], []
    pg.on("request", lambda r: requests.append(r.url))
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    pg.goto(server.url)
    pg.wait_for_selector("body[data-ready=true]", timeout=15000)
    yield pg
    context.close()
    assert requests, "the page made no request at all"
    outside = [u for u in requests if not u.startswith(server.url)]
    assert not outside, f"requests outside the local server: {outside}"
    # a 4xx answer that the page shows is logged by Chromium as a failed resource: allowed
    assert not [e for e in errors if "status of 4" not in e], errors


def _shot(pg, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    pg.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)


def _wait_readout(pg) -> None:
    pg.wait_for_function("document.getElementById('pose-readout').dataset.state === 'ok'",
                         timeout=10000)


def _readout(pg) -> dict:
    return {k: float(pg.text_content(f"#pose-{k}")) for k in ("x", "y", "z", "phi")}


def _joint_boxes(pg, unit="deg") -> np.ndarray:
    vals = [float(pg.input_value(f"#{n}-number")) for n in ("theta1", "theta2", "d3", "theta4")]
    f = DEG if unit == "deg" else 1.0
    return np.array([vals[0] * f, vals[1] * f, vals[2] / 1000, vals[3] * f])


def _check_readout_against_fk(pg, robot, unit="deg", boxes=True):
    _wait_readout(pg)
    q = np.array(json.loads(pg.get_attribute("#pose-readout", "data-q")))  # the q shown
    # the number boxes show that q, rounded to 2 decimals (deg or mm) or 4 (rad)
    tol = [0.0051 * DEG, 0.0051 * DEG, 0.0051e-3, 0.0051 * DEG] if unit == "deg" else \
        [5.1e-5, 5.1e-5, 0.0051e-3, 5.1e-5]
    if boxes:
        assert np.all(np.abs(_joint_boxes(pg, unit) - q) <= tol), (_joint_boxes(pg, unit), q)
    T = robot.fk(q)
    phi = q[0] + q[1] + q[3]
    got = _readout(pg)
    assert got["x"] == pytest.approx(1e3 * T[0, 3], abs=1.1e-3)  # shown to 1 um
    assert got["y"] == pytest.approx(1e3 * T[1, 3], abs=1.1e-3)
    assert got["z"] == pytest.approx(1e3 * T[2, 3], abs=1.1e-3)
    assert got["phi"] == pytest.approx(phi / DEG if unit == "deg" else phi, abs=1.1e-3)
    # the drawing: the tool marker sits at the FK point in both views (world coordinates)
    top = [float(pg.get_attribute("#top-tool", a)) for a in ("cx", "cy")]
    side = [float(pg.get_attribute("#side-tool", a)) for a in ("cx", "cy")]
    assert top == pytest.approx([T[0, 3], T[1, 3]], abs=1e-9)
    assert side == pytest.approx([T[0, 3], T[2, 3]], abs=1e-9)
    return q


def test_sliders_move_the_robot_and_the_readout(page, paper):
    _check_readout_against_fk(page, paper)  # the home pose
    page.focus("#theta1-slider")
    for _ in range(15):  # 0.1 deg per step, as fast as the keyboard goes
        page.keyboard.press("ArrowRight")
    page.keyboard.press("PageUp")
    page.focus("#d3-slider")
    for _ in range(3):
        page.keyboard.press("PageUp")
    q = _check_readout_against_fk(page, paper)
    assert q[2] > 0.01 and q[0] > 1.4 * DEG  # the sliders did move
    # a mouse drag along the theta2 slider fires a burst of input events: the last one wins
    box = page.locator("#theta2-slider").bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] * 0.5, y)
    page.mouse.down()
    for k in range(1, 21):
        page.mouse.move(box["x"] + box["width"] * (0.5 + 0.015 * k), y)
    page.mouse.up()
    q = _check_readout_against_fk(page, paper)
    assert 60 * DEG < q[1] < 130 * DEG and abs(q[1] - 90 * DEG) > 1 * DEG  # moved from 90
    _shot(page, "gui_1_sliders")
    # radians: the same pose, shown in rad; a typed value is answered too
    page.check("#unit-rad")
    assert float(page.input_value("#theta2-number")) == pytest.approx(q[1], abs=1e-4)
    page.fill("#theta4-number", "0.75")
    page.dispatch_event("#theta4-number", "change")
    page.wait_for_function("JSON.parse(document.getElementById('pose-readout').dataset.q)[3] === 0.75")
    q_before = _check_readout_against_fk(page, paper, unit="rad")
    # a value outside the limits: the server's message is shown, the pose stays
    page.fill("#theta1-number", "3.5")
    page.dispatch_event("#theta1-number", "change")
    page.wait_for_function("document.getElementById('joints-error').textContent.length > 0")
    assert "theta1 = 200.5 deg outside [-175, 175] deg" in page.text_content("#joints-error")
    assert page.input_value("#theta1-number") == "3.5"  # what was typed stays, beside the message
    q_after = _check_readout_against_fk(page, paper, unit="rad", boxes=False)
    assert q_after == pytest.approx(q_before)  # the pose stays at the last accepted one
    _shot(page, "gui_2_joint_limit_error")


def test_ik_solutions_and_apply(page, paper):
    target = (0.2, 0.1, -0.03, 45 * DEG)
    page.fill("#ik-x", "200")
    page.fill("#ik-y", "100")
    page.fill("#ik-z", "-30")
    page.fill("#ik-phi", "45")
    page.click("#ik-solve")
    page.wait_for_selector("#ik-solutions:not([hidden])")
    rows = page.locator("#ik-solutions tbody tr")
    assert rows.count() == 2
    sols = paper.ik(list(target))  # the library, called here independently of the page
    for k, s in enumerate(sols):
        cells = rows.nth(k).locator("td").all_text_contents()
        assert cells[0] == s.elbow
        shown = [float(cells[1]) * DEG, float(cells[2]) * DEG, float(cells[3]) / 1e3,
                 float(cells[4]) * DEG]
        assert shown == pytest.approx(s.q.tolist(), abs=1e-4)
        assert cells[5] == "within limits"
    assert "both within the joint limits" in page.text_content("#ik-message")
    page.click("#ik-apply-neg")
    page.wait_for_function("document.getElementById('pose-readout').dataset.q === "
                           f"JSON.stringify({json.dumps(sols[1].q.tolist())})")
    _wait_readout(page)
    assert _readout(page) == pytest.approx({"x": 200.0, "y": 100.0, "z": -30.0, "phi": 45.0},
                                           abs=1e-3)
    _check_readout_against_fk(page, paper)
    _shot(page, "gui_3_ik_applied")


def test_unreachable_target_is_said_plainly(page):
    page.fill("#ik-x", "500")
    page.fill("#ik-y", "0")
    page.click("#ik-solve")
    page.wait_for_function("document.getElementById('ik-message').textContent.startsWith"
                           "('Unreachable')")
    msg = page.text_content("#ik-message")
    assert "0.1 m beyond the outer radius L1 + L2 = 0.4 m" in msg
    assert page.locator("#ik-solutions").is_hidden()
    # the target is marked where it lies, outside the shaded workspace
    assert page.get_attribute("#ik-target", "transform") == "translate(0.5 0)"
    _shot(page, "gui_4_unreachable")
    # a target above the quill: reachable, but every solution outside the limits
    page.fill("#ik-x", "250")
    page.fill("#ik-y", "150")
    page.fill("#ik-z", "50")
    page.click("#ik-solve")
    page.wait_for_selector("#ik-solutions:not([hidden])")
    assert "outside the joint limits" in page.text_content("#ik-message")
    assert page.locator("#ik-apply-pos").is_disabled() and page.locator("#ik-apply-neg").is_disabled()
    # a field that is not a number: the server's 4xx message is shown
    page.fill("#ik-x", "")
    page.click("#ik-solve")
    page.wait_for_function("document.getElementById('ik-message').classList.contains('error')")
    assert "x must be a finite number" in page.text_content("#ik-message")


def test_paper3_simulation_plots_and_playback(page, paper):
    from scarasim.sim.simulation import simulate

    page.select_option("#sim-case", "paper-3")
    page.click("#sim-run")
    page.wait_for_selector("#results:not([hidden])", timeout=180_000)  # cold numba cache: ~25 s
    assert "paper-3 (quintic): 1251 samples, ok" in page.text_content("#sim-status")
    for pid in ("plot-joints", "plot-quill", "plot-xy-time", "plot-path", "plot-currents",
                "plot-voltages"):
        n_points = page.evaluate(
            f"Math.max(...[...document.querySelectorAll('#{pid} polyline')]"
            ".map(p => p.getAttribute('points').split(' ').length))")
        assert n_points >= 500, pid
    direct = simulate(paper, scenarios.paper_reference(paper, "paper-3"), dt_out=2e-3)
    dev = page.text_content("#summary")
    assert f"{direct.summary['max_path_deviation_mm']:.3f} mm" in dev
    _shot(page, "gui_5_paper3_results")

    # playback: play, let it run, pause; the frame moves on and the robot follows the run
    page.click("#play")
    page.wait_for_timeout(700)
    page.click("#play")
    k = int(page.input_value("#scrub"))
    assert 0 < k < 1250
    assert "showing: simulation" in page.text_content("#view-mode")
    # scrub to a sample: the tool marker sits on the simulated tool point of that sample
    page.evaluate("(() => { const s = document.getElementById('scrub'); s.value = '400'; "
                  "s.dispatchEvent(new Event('input')); })()")
    assert page.text_content("#play-time").startswith("t = 0.800 s")
    top = [float(page.get_attribute("#top-tool", a)) for a in ("cx", "cy")]
    assert top == pytest.approx([direct["x"][400], direct["y"][400]], abs=2e-7)
    cursor = page.locator("#plot-joints .cursor-line")
    assert cursor.count() == 1
    _shot(page, "gui_6_paper3_playback")
    # hover readout on a plot
    box = page.locator("#plot-xy-time svg").bounding_box()
    page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5)
    assert "X:" in page.text_content("#plot-xy-time .plot-readout")
    # a bad simulation input: the API's error is shown
    page.fill("#sim-t-end", "50")
    page.click("#sim-run")
    page.wait_for_function("document.getElementById('sim-error').textContent.length > 0")
    assert "'t_end' = 50 s must be <= 20 s" in page.text_content("#sim-error")
