"""The browser tool's JSON API (issue 6): every endpoint over HTTP, with good and bad inputs."""

from __future__ import annotations

import http.client
import json
import math
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import pytest

import scarasim
from scarasim.motion import scenarios
from scarasim.views.gui import server as gui_server

SCARASIM = str(Path(sys.executable).parent / "scarasim")


class Client:
    """A tiny HTTP client for one server: returns (status, decoded JSON or text, headers)."""

    def __init__(self, url: str):
        parts = urlsplit(url)
        self.host, self.port = parts.hostname, parts.port

    def request(self, method, path, body=None, headers=None, raw=None):
        conn = http.client.HTTPConnection(self.host, self.port, timeout=180)  # cold numba cache
        hdrs = {"Content-Type": "application/json"} if body is not None or raw is not None else {}
        hdrs.update(headers or {})
        data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
        conn.request(method, path, body=data, headers=hdrs)
        resp = conn.getresponse()
        payload = resp.read()
        conn.close()
        ctype = resp.getheader("Content-Type", "")
        value = json.loads(payload) if ctype.startswith("application/json") else payload
        return resp.status, value, dict(resp.getheaders())

    def get(self, path, **kw):
        return self.request("GET", path, **kw)[:2]

    def post(self, path, body=None, **kw):
        return self.request("POST", path, body=body, **kw)[:2]


def _serve(robot, **kw):
    srv = gui_server.make_server(robot, port=0, **kw)
    gui_server.serve_in_thread(srv)
    return srv


@pytest.fixture(scope="module")
def client(paper):
    srv = _serve(paper)
    yield Client(srv.url)
    srv.shutdown()
    srv.server_close()


def _is_error(status, answer, code):
    assert status == code, answer
    assert isinstance(answer, dict) and isinstance(answer.get("error"), str) and answer["error"]
    return answer["error"]


# --------------------------------------------------------------------------- robot, cases, workspace


def test_robot_endpoint(client):
    status, r = client.get("/api/robot")
    assert status == 200
    assert r["name"] == "paper" and r["geometry"] == {"L1": 0.25, "L2": 0.15, "d1": 0.0, "d4": 0.0}
    assert r["limits"]["theta1"] == pytest.approx([-math.radians(175), math.radians(175)])
    assert r["limits"]["d3"] == [0.0, 0.075]
    # reach by hand: r_max = L1 + L2; r_min at |theta2| = 150 deg (law of cosines)
    r_min = math.sqrt(0.25 ** 2 + 0.15 ** 2 + 2 * 0.25 * 0.15 * math.cos(math.radians(150)))
    assert r["workspace"]["r_max"] == pytest.approx(0.4)
    assert r["workspace"]["r_min"] == pytest.approx(r_min)
    assert r["workspace"]["z_min"] == pytest.approx(-0.075) and r["workspace"]["z_max"] == 0.0
    assert r["can_simulate"] is True and r["supply_voltage"] == [24.0, 24.0, 24.0]
    assert r["api_limits"]["max_t_end_s"] == 20.0 and r["api_limits"]["max_samples"] == 20000
    assert scarasim.load_robot("paper").within_limits(r["home"])


def test_cases_endpoint(client):
    status, c = client.get("/api/cases")
    assert status == 200
    by_name = {x["name"]: x for x in c["cases"]}
    assert list(by_name) == ["paper-1", "paper-2", "paper-3"]
    # docs/model.md's table: paper-3 theta1 0.232 -> 2.4695, theta2 1.3521 -> 2.0944
    assert by_name["paper-3"]["q_start"][:2] == [0.232, 1.3521]
    assert by_name["paper-3"]["q_end"][:2] == [2.4695, 2.0944]
    assert c["modes"] == ["quintic", "step"] and c["t_move_s"] == 1.5 and c["t_end_s"] == 2.5


def test_workspace_is_the_reachable_annulus(client):
    status, w = client.get("/api/workspace")
    assert status == 200
    g = w["grid"]
    n, step, x0, y0 = g["n"], g["step"], g["x0"], g["y0"]
    mask = np.zeros((n, n), bool)
    for j, i0, i1 in g["runs"]:
        assert 0 <= i0 < i1 <= n and 0 <= j < n
        mask[j, i0:i1] = True
    centres = x0 + step * (np.arange(n) + 0.5)
    X, Y = np.meshgrid(centres, y0 - x0 + centres)
    r = np.hypot(X, Y)
    ang = np.degrees(np.arctan2(Y, X))
    r_min, r_max = w["r_min"], w["r_max"]
    # hand geometry: inside the annulus (away from its rims and from the theta1 = +-175 deg
    # cut behind the base) every cell is reachable; outside it none is
    inside = (r > r_min + step) & (r < r_max - step) & (np.abs(ang) < 165)
    outside = (r < r_min - step) | (r > r_max + step)
    assert mask[inside].all() and not mask[outside].any()
    assert inside.sum() > 0.5 * n * n * math.pi * (r_max ** 2 - r_min ** 2) / (2 * 1.05 * r_max) ** 2


# --------------------------------------------------------------------------- fk


def test_fk_by_hand(client, paper):
    q = [math.radians(30), math.radians(90), 0.02, math.radians(10)]
    status, a = client.post("/api/fk", {"q": q})
    assert status == 200
    # elbow at L1 (cos 30, sin 30); fore arm along 120 deg; tool 20 mm below the arm plane
    ex, ey = 0.25 * math.cos(math.radians(30)), 0.25 * math.sin(math.radians(30))
    x, y = ex + 0.15 * math.cos(math.radians(120)), ey + 0.15 * math.sin(math.radians(120))
    assert (a["pose"]["x"], a["pose"]["y"], a["pose"]["z"]) == pytest.approx((x, y, -0.02), abs=1e-14)
    assert a["pose"]["phi"] == pytest.approx(math.radians(130))
    assert np.allclose(a["T"], paper.fk(q), atol=1e-15)
    sk = a["skeleton"]
    assert sk["elbow"] == pytest.approx([ex, ey, 0.0], abs=1e-15)
    assert sk["wrist"] == pytest.approx([x, y, 0.0], abs=1e-15)
    assert sk["tool"] == pytest.approx([x, y, -0.02], abs=1e-15)
    assert sk["tool_axis"] == pytest.approx([math.cos(math.radians(130)), math.sin(math.radians(130))])
    assert a["q"] == q and a["within_limits"] is True


@pytest.mark.parametrize("body, code, text", [
    ({}, 400, "'q' is required"),
    ({"q": [0, 0, 0]}, 400, "list of 4 numbers"),
    ({"q": "0 0 0 0"}, 400, "list of 4 numbers"),
    ({"q": [0, "a", 0, 0]}, 400, "theta2 must be a finite number"),
    ({"q": [0, True, 0, 0]}, 400, "theta2 must be a finite number"),
    ({"q": [0, 0, None, 0]}, 400, "d3 must be a finite number"),
    ({"q": [1e9, 0, 0, 0]}, 400, "out of range"),
    ({"q": [0, 0, 0, 0], "deg": True}, 400, "unknown key 'deg'"),
    ({"q": [math.radians(200), 0, 0, 0]}, 422, "theta1 = 200 deg outside [-175, 175] deg"),
    ({"q": [0, 0, 0.1, 0]}, 422, "d3 = 0.1 m outside [0, 0.075] m"),
])
def test_fk_bad_inputs(client, body, code, text):
    assert text in _is_error(*client.post("/api/fk", body), code)


def test_fk_nan_and_malformed_bodies(client):
    assert "finite" in _is_error(*client.post("/api/fk", raw=b'{"q": [NaN, 0, 0, 0]}'), 400)
    assert "not valid JSON" in _is_error(*client.post("/api/fk", raw=b'{"q": [0, 0'), 400)
    assert "JSON object" in _is_error(*client.post("/api/fk", raw=b"[0, 0, 0, 0]"), 400)
    assert "empty body" in _is_error(*client.post("/api/fk", raw=b""), 400)
    assert "application/json" in _is_error(*client.post(
        "/api/fk", raw=b'{"q": [0, 0, 0, 0]}', headers={"Content-Type": "text/plain"}), 415)
    big = b'{"q": [0, 0, 0, 0], "pad": "' + b"x" * 70_000 + b'"}'
    assert "at most" in _is_error(*client.post("/api/fk", raw=big), 413)


def test_routing_errors(client):
    assert "use POST" in _is_error(*client.get("/api/fk"), 405)
    assert "no such endpoint" in _is_error(*client.get("/api/nothing"), 404)
    assert "no such page" in _is_error(*client.get("/elsewhere"), 404)
    status, answer, _ = client.request("DELETE", "/api/fk")
    assert "not supported" in _is_error(status, answer, 405)
    # a page on another site that resolves its name to 127.0.0.1 sends its own Host name
    status, answer, _ = client.request("GET", "/api/robot", headers={"Host": "evil.example:80"})
    assert "Host" in _is_error(status, answer, 403)
    status, answer, _ = client.request("GET", "/api/robot", headers={"Host": "localhost:1"})
    assert status == 200


# --------------------------------------------------------------------------- ik


def test_ik_both_solutions(client, paper):
    target = [0.25, 0.15, -0.01, 0.0]
    status, a = client.post("/api/ik", {"target": target})
    assert status == 200 and a["reachable"] is True and a["message"] == ""
    pos, neg = a["solutions"]
    assert (pos["elbow"], neg["elbow"]) == ("pos", "neg")
    # by hand: elbow at (0.25, 0) with the fore arm straight up (theta2 = 90 deg); then
    # theta4 = phi - theta1 - theta2 = -90 deg and d3 = -z
    assert pos["q"] == pytest.approx([0.0, math.pi / 2, 0.01, -math.pi / 2], abs=1e-12)
    for s in (pos, neg):
        assert s["within_limits"] is True and s["violations"] == []
        assert paper.tool_pose(s["q"]) == pytest.approx(target, abs=1e-12)
        assert [s["pose"][k] for k in "x y z phi".split()] == pytest.approx(target, abs=1e-12)


def test_ik_unreachable_and_outside_limits(client):
    status, a = client.post("/api/ik", {"target": [0.5, 0.15, 0.0, 0.0]})
    assert status == 200 and a["reachable"] is False and a["solutions"] == []
    r = math.hypot(0.5, 0.15)
    assert f"{r - 0.4:.4g} m beyond the outer radius" in a["message"]
    status, a = client.post("/api/ik", {"target": [0.05, 0.0, 0.0, 0.0]})
    assert a["reachable"] is False and "inside the inner radius" in a["message"]
    # z = +50 mm is above the quill's top (d3 = -0.05 m): reachable in x-y, outside the limits
    status, a = client.post("/api/ik", {"target": [0.25, 0.15, 0.05, 0.0]})
    assert status == 200 and a["reachable"] is True
    assert [s["within_limits"] for s in a["solutions"]] == [False, False]
    assert all("d3 = -0.05 m outside [0, 0.075] m" in s["violations"] for s in a["solutions"])
    assert "every solution breaks a joint limit" in a["message"]


@pytest.mark.parametrize("body, text", [
    ({}, "'target' is required"),
    ({"target": [0.1, 0.2, 0.0]}, "list of 4 numbers"),
    ({"target": [0.1, "y", 0.0, 0.0]}, "y must be a finite number"),
    ({"target": [0.1, 0.2, 1e6, 0.0]}, "out of range"),
    ({"target": [0.1, 0.2, 0.0, 0.0], "elbow": "pos"}, "unknown key"),
])
def test_ik_bad_inputs(client, body, text):
    assert text in _is_error(*client.post("/api/ik", body), 400)


# --------------------------------------------------------------------------- simulate


def test_simulate_paper3_matches_the_library(client, paper):
    from scarasim.sim.simulation import simulate

    status, a = client.post("/api/simulate", {"case": "paper-3"})
    assert status == 200 and a["success"] is True and a["reference"] == "quintic"
    c = a["columns"]
    assert a["n_samples"] == 1251 == len(c["t"])  # 2.5 s at the default 2 ms, both ends
    assert c["t"][-1] == pytest.approx(2.5)
    direct = simulate(paper, scenarios.paper_reference(paper, "paper-3"), dt_out=2e-3)
    for name, tol in (("q1", 1e-6), ("q2", 1e-6), ("x", 1e-7), ("y", 1e-7), ("i1", 1e-5),
                      ("v3", 1e-4)):
        assert np.allclose(c[name], direct[name], atol=tol, rtol=0), name
    assert a["summary"]["max_path_deviation_mm"] == pytest.approx(
        direct.summary["max_path_deviation_mm"], rel=1e-9)
    # drawing columns by hand: elbow = L1 (cos q1, sin q1); flange = d1 - d3
    q1 = np.array(c["q1"])
    assert np.allclose(c["elbow_x"], 0.25 * np.cos(q1), atol=2e-7)
    assert np.allclose(c["elbow_y"], 0.25 * np.sin(q1), atol=2e-7)
    assert np.allclose(c["flange_z"], -np.array(c["q3"]), atol=2e-7)
    # the paper's end configuration, reached: tool at FK(2.4695, 2.0944)
    end = paper.fk([2.4695, 2.0944, 0.0, 0.0])
    assert (c["x"][-1], c["y"][-1]) == pytest.approx((end[0, 3], end[1, 3]), abs=1e-6)
    assert a["ideal_path"]["x"][-1] == pytest.approx(end[0, 3], abs=1e-7)
    assert a["supply_voltage"] == [24.0, 24.0, 24.0]


def test_simulate_motion_between_two_poses(client):
    q0 = [0.0, 1.0, 0.0, 0.0]
    q1 = [0.5, 1.5, 0.02, 0.3]
    status, a = client.post("/api/simulate", {"from": q0, "to": q1, "mode": "step",
                                              "t_end": 0.6, "dt_out": 0.005})
    assert status == 200 and a["reference"] == "step" and a["n_samples"] == 121
    c = a["columns"]
    assert [c[f"q{j}_ref"][-1] for j in (1, 2, 3, 4)] == pytest.approx(q1)
    assert c["q1"][0] == pytest.approx(0.0) and c["q4"][-1] == pytest.approx(0.3)


@pytest.mark.parametrize("body, code, text", [
    ({"case": "paper-3", "t_end": 30}, 400, "'t_end' = 30 s must be <= 20 s"),
    ({"case": "paper-3", "t_end": 5, "dt_out": 1e-4}, 400, "50001 samples; at most 20000"),
    ({"case": "paper-3", "t_end": -1}, 400, "must be > 0"),
    ({"case": "paper-3", "t_end": "long"}, 400, "'t_end' must be a finite number"),
    ({"case": "paper-3", "t_move": 3, "t_end": 2}, 400, "longer than 't_end'"),
    ({"case": "paper-9"}, 400, "'case' must be one of paper-1, paper-2, paper-3"),
    ({"case": "paper-3", "mode": "cubic"}, 400, "'mode' must be one of quintic, step"),
    ({"case": "paper-3", "from": [0, 1, 0, 0]}, 400, "either 'case'"),
    ({}, 400, "either 'case'"),
    ({"from": [0, 1, 0, 0]}, 400, "needs both 'from' and 'to'"),
    ({"from": [0, 1, 0, 0], "to": [0, 3, 0, 0]}, 422, "'to' is outside the joint limits"),
    ({"case": "paper-3", "kp": [1, 2, 3]}, 400, "unknown key 'kp'"),
])
def test_simulate_bad_inputs(client, body, code, text):
    assert text in _is_error(*client.post("/api/simulate", body), code)


def test_kinematics_only_robot(cobra):
    srv = _serve(cobra)
    try:
        c = Client(srv.url)
        status, r = c.get("/api/robot")
        assert r["can_simulate"] is False and r["geometry"]["d1"] == 0.387
        status, a = c.post("/api/fk", {"q": [0.0, 0.0, 0.1, 0.0]})
        assert a["pose"]["z"] == pytest.approx(0.287)  # d1 - d3
        assert "no inertial data" in _is_error(*c.post("/api/simulate", {"case": "paper-3"}), 422)
    finally:
        srv.shutdown()
        srv.server_close()


def test_a_running_simulation_blocks_neither_requests_nor_the_cap(paper, monkeypatch):
    """With one simulation slot taken by a run held open, fk still answers at once and a
    second simulation is refused with 429; the first then completes normally."""
    from scarasim.sim import simulation

    release, entered = threading.Event(), threading.Event()
    real = simulation.simulate

    def held(*args, **kwargs):
        entered.set()
        assert release.wait(30)
        return real(*args, **kwargs)

    monkeypatch.setattr(simulation, "simulate", held)
    srv = _serve(paper, max_simulations=1)
    try:
        c = Client(srv.url)
        answers = {}
        worker = threading.Thread(target=lambda: answers.update(
            first=c.post("/api/simulate", {"case": "paper-1", "t_end": 0.5, "t_move": 0.4})))
        worker.start()
        assert entered.wait(30)
        start = time.perf_counter()
        status, a = c.post("/api/fk", {"q": [0.1, 0.2, 0.0, 0.0]})
        assert status == 200 and time.perf_counter() - start < 2.0
        assert "running already" in _is_error(*c.post("/api/simulate", {"case": "paper-2"}), 429)
        assert worker.is_alive()
        release.set()
        worker.join(180)  # the first simulation compiles the kernel (~25 s, cold cache)
        status, a = answers["first"]
        assert status == 200 and a["success"] is True and a["n_samples"] == 251
        monkeypatch.setattr(simulation, "simulate", real)
        assert c.post("/api/simulate", {"case": "paper-2", "t_end": 0.2, "t_move": 0.1})[0] == 200
    finally:
        release.set()
        srv.shutdown()
        srv.server_close()


# --------------------------------------------------------------------------- static files


def test_static_files_are_local(client):
    status, html, headers = client.request("GET", "/")
    assert status == 200 and headers["Content-Type"].startswith("text/html")
    html = html.decode()
    refs = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert refs and all(r.startswith("/static/") for r in refs), refs
    for ref in refs:
        status, body, headers = client.request("GET", ref)
        assert status == 200 and len(body) > 100, ref
    static = Path(gui_server.STATIC_DIR)
    for f in static.iterdir():
        if not f.is_file():  # vendor/: tests/test_gui_workbench.py checks those
            continue
        text = f.read_text(encoding="utf-8")
        # the only absolute URL allowed is the SVG namespace name, which is never fetched
        urls = set(re.findall(r"https?://[^\s\"'`)]+", text)) - {"http://www.w3.org/2000/svg"}
        assert not urls, (f.name, urls)
    assert client.request("GET", "/static/../server.py")[0] == 404
    assert client.request("GET", "/static/%2e%2e/server.py")[0] == 404
    assert client.request("GET", "/static/nothing.js")[0] == 404


# --------------------------------------------------------------------------- the command


def test_gui_command_serves_and_stops():
    p = subprocess.Popen([SCARASIM, "gui", "--port", "0", "--no-browser"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()
        m = re.search(r"(http://127\.0\.0\.1:\d+/)", line)
        assert m, line
        status, r = Client(m.group(1)).get("/api/robot")
        assert status == 200 and r["name"] == "paper"
    finally:
        p.send_signal(signal.SIGINT)
        rc = p.wait(20)
    assert rc == 0 and "stopped" in p.stderr.read()


def test_gui_command_errors():
    run = lambda *a: subprocess.run([SCARASIM, "gui", "--no-browser", *a], capture_output=True,  # noqa: E731
                                    text=True, timeout=60)
    p = run("--port", "70000")
    assert p.returncode == 2 and "allowed 0" in p.stderr
    p = run("--robot", "no-such-robot", "--port", "0")
    assert p.returncode == 2 and "no such file" in p.stderr and "Traceback" not in p.stderr
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        p = run("--port", str(s.getsockname()[1]))
    assert p.returncode == 2 and "cannot serve" in p.stderr and "Traceback" not in p.stderr
