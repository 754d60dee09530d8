"""The browser tool's server against hostile or broken requests: every one gets a 4xx JSON
answer, the server keeps serving, and stderr stays clean (one short line a request at most).

The server runs as ``scarasim gui`` in a child process, so a request that crashes it (the
compiled kernel once segfaulted on ``t_move: 1e-300``) fails these tests instead of killing
the test run.
"""

from __future__ import annotations

import json
import re
import signal
import socket
import struct
import subprocess
import sys
import time

import pytest

FK_BODY = b'{"q": [0.1, 0.2, 0.0, 0.0]}'


def _start(stderr_path, *flags):
    proc = subprocess.Popen([sys.executable, "-m", "scarasim", "gui", "--port", "0",
                             "--no-browser", *flags], stdout=subprocess.PIPE,
                            stderr=open(stderr_path, "w"), text=True)
    line = proc.stdout.readline()
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
    assert m, line
    return proc, int(m.group(1))


def _stop(proc) -> int:
    """SIGINT; the exit status.  The server first finishes the requests in flight (a 1.6 s
    simulation whose client left, a kernel's first compile in a fresh clone): 30 s was
    exceeded once on two cores at load 6, so 120 s, still a bound on a hang."""
    proc.send_signal(signal.SIGINT)
    return proc.wait(120)


class Raw:
    """Requests written byte by byte to one server; counts the connections it opens."""

    def __init__(self, port: int):
        self.port = port
        self.connections = 0

    def connect(self, timeout: float = 180) -> socket.socket:
        self.connections += 1
        return socket.create_connection(("127.0.0.1", self.port), timeout=timeout)

    def exchange(self, data: bytes, *, half_close: bool = False) -> tuple[int, dict]:
        """Send ``data``, read the whole answer: (status, JSON body).  The answer must be JSON."""
        with self.connect() as s:
            s.sendall(data)
            if half_close:
                s.shutdown(socket.SHUT_WR)
            reply = _read_all(s)
        head, _, body = reply.partition(b"\r\n\r\n")
        assert b"Content-Type: application/json" in head, reply[:300]
        return int(head.split()[1]), json.loads(body)

    def reset_after(self, data: bytes) -> None:
        """Send ``data`` and close at once with a reset (the client is gone before the answer)."""
        s = self.connect()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        s.sendall(data)
        s.close()

    def post(self, path: str, body: bytes, **headers) -> tuple[int, dict]:
        return self.exchange(_request("POST", path, body, **headers))

    def good_fk(self) -> None:
        """The server still answers a normal request."""
        status, a = self.post("/api/fk", FK_BODY)
        assert status == 200 and a["within_limits"] is True, a


def _request(method: str, path: str, body: bytes = b"", **headers) -> bytes:
    hdrs = {"Host": "127.0.0.1", "Content-Type": "application/json",
            "Content-Length": str(len(body))}
    hdrs.update({k.replace("_", "-"): v for k, v in headers.items()})
    lines = [f"{method} {path} HTTP/1.1"] + [f"{k}: {v}" for k, v in hdrs.items()]
    return ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body


def _read_all(s: socket.socket) -> bytes:
    chunks = []
    while chunk := s.recv(65536):
        chunks.append(chunk)
    return b"".join(chunks)


def _error(status, answer, code) -> str:
    assert status == code, answer
    assert set(answer) == {"error"} and isinstance(answer["error"], str) and answer["error"]
    return answer["error"]


@pytest.fixture(scope="module")
def verbose(tmp_path_factory):
    """A ``scarasim gui --verbose`` child process; yields (Raw client, stderr path)."""
    err = tmp_path_factory.mktemp("gui") / "stderr.txt"
    proc, port = _start(err, "--verbose")
    yield Raw(port), err, proc
    if proc.poll() is None:
        _stop(proc)


@pytest.fixture
def raw(verbose):
    client, _, proc = verbose
    yield client
    assert proc.poll() is None, f"the server died (exit code {proc.returncode})"
    client.good_fk()


# --------------------------------------------------------------------------- item 1: durations


@pytest.mark.parametrize("body, text", [
    ({"case": "paper-3", "t_move": 1e-300}, "'t_move' = 1e-300 s must be >= 0.001 s"),
    ({"case": "paper-3", "mode": "step", "t_move": 1e-300}, "'t_move' = 1e-300 s must be >= 0.001 s"),
    ({"case": "paper-3", "t_move": 5e-4, "t_end": 5e-4}, "'t_move' = 0.0005 s must be >= 0.001 s"),
    ({"case": "paper-3", "t_move": 1e-3, "t_end": 1e-300}, "'t_end' = 1e-300 s must be >= 0.001 s"),
    ({"case": "paper-3", "t_move": 0}, "'t_move' = 0 s must be > 0"),
    ({"case": "paper-3", "dt_out": 5e-324}, "'dt_out' = 4.94066e-324 s must be >= 1e-05 s"),
    ({"case": "paper-3", "dt_out": 1e-6}, "'dt_out' = 1e-06 s must be >= 1e-05 s"),
    ({"case": "paper-3", "t_end": 5, "dt_out": 2}, "'dt_out' = 2 s must be <= 1 s"),
    # at least two intervals: dt_out <= t_end / 2
    ({"case": "paper-3", "t_move": 0.4, "t_end": 0.5, "dt_out": 0.3},
     "'dt_out' = 0.3 s must be <= 0.25 s (allowed 1e-05 s to min(1 s, t_end / 2))"),
    ({"from": [0, 1, 0, 0], "to": [0.1, 1, 0, 0], "t_move": 1e-300, "t_end": 1},
     "'t_move' = 1e-300 s must be >= 0.001 s (allowed 0.001 s to 20 s)"),
])
def test_durations_below_the_physical_floor_are_refused(raw, body, text):
    assert text in _error(*raw.post("/api/simulate", json.dumps(body).encode()), 400)


def test_durations_at_the_floor_simulate(raw):
    # the smallest move and end time allowed, and the default dt_out shrunk to t_end / 2
    # (2 ms would leave a single interval): samples at 0, 1 and 2 ms
    status, a = raw.post("/api/simulate", b'{"case": "paper-3", "t_move": 0.002, "t_end": 0.002}')
    assert status == 200 and a["success"] is True, a
    assert a["n_samples"] == 3 and a["columns"]["t"] == pytest.approx([0.0, 0.001, 0.002])
    status, a = raw.post("/api/simulate", b'{"case": "paper-3", "t_move": 0.001, "t_end": 0.001, '
                                          b'"dt_out": 1e-5}')
    assert status == 200 and a["success"] is True and a["n_samples"] == 101, a


def test_robot_endpoint_publishes_the_duration_limits(raw):
    status, r = raw.exchange(_request("GET", "/api/robot"))
    assert status == 200
    assert r["api_limits"]["min_duration_s"] == 1e-3
    assert r["api_limits"]["dt_out_range_s"] == [1e-5, 1.0]


# --------------------------------------------------------------------------- item 2: bad requests


def test_huge_integers_are_a_bad_number_not_a_crash(raw):
    big = b"9" * 400
    assert "theta1 must be a finite number" in _error(
        *raw.post("/api/fk", b'{"q": [' + big + b", 0, 0, 0]}"), 400)
    assert "'t_end' must be a finite number" in _error(
        *raw.post("/api/simulate", b'{"case": "paper-3", "t_end": ' + big + b"}"), 400)
    assert "target': x must be a finite number" in _error(
        *raw.post("/api/ik", b'{"target": [-' + big + b", 0, 0, 0]}"), 400)
    # the refusal shows the value shortened, not 400 digits
    assert len(_error(*raw.post("/api/fk", b'{"q": [' + big + b", 0, 0, 0]}"), 400)) < 200


def test_deeply_nested_json_is_refused(raw):
    deep = b"[" * 30_000 + b"]" * 30_000
    assert "nested too deeply" in _error(*raw.post("/api/fk", deep), 400)
    deep_q = b'{"q": ' + b"[" * 900 + b"]" * 900 + b"}"  # parses, but is no joint vector
    assert "list of 4 numbers" in _error(*raw.post("/api/fk", deep_q), 400)


def test_non_utf8_body_is_refused(raw):
    assert "not UTF-8" in _error(*raw.post("/api/fk", b'{"q": "\xff\xfe"}'), 400)


def test_nul_bytes_and_odd_paths(raw):
    for path in (b"/static/a\x00b", b"/static/app.js\x00.png", b"/static/a%00b"):
        status, a = raw.exchange(b"GET " + path + b" HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        assert "no such file" in _error(status, a, 404)
    # an absolute target that urlsplit cannot parse
    status, a = raw.exchange(b"GET http://[x/ HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
    assert "request target" in _error(status, a, 400)
    # a 60 kB path: refused, and the message does not echo all of it
    status, a = raw.exchange(_request("GET", "/" + "a" * 60_000))
    assert len(_error(status, a, 404)) < 200


def test_http_level_refusals_are_json(raw):
    assert "Bad request syntax" in _error(*raw.exchange(b"GET / / HTTP/1.1\r\n\r\n"), 400)
    assert "Bad request syntax" in _error(*raw.exchange(b"GARBAGE\r\n\r\n"), 400)
    assert "Bad request version" in _error(*raw.exchange(b"GET / HTTP/x.y\r\n\r\n"), 400)
    assert _error(*raw.exchange(b"GET /" + b"a" * 70_000 + b" HTTP/1.1\r\n\r\n"), 414)
    long_header = b"GET / HTTP/1.1\r\nX-Pad: " + b"x" * 70_000 + b"\r\n\r\n"
    assert _error(*raw.exchange(long_header), 431)
    assert "Unsupported method" in _error(*raw.exchange(b"BREW /api/fk HTTP/1.1\r\n\r\n"), 501)


def test_content_length_that_lies(raw):
    # announces 100 bytes, sends 27 and ends: the body is short, not a hang
    data = _request("POST", "/api/fk", FK_BODY, Content_Length="100")
    assert "ended after 27 of the 100 bytes" in _error(*raw.exchange(data, half_close=True), 400)
    for bad in ("-5", "12abc", "1_5", "+27", " "):
        data = _request("POST", "/api/fk", FK_BODY, Content_Length=bad)
        assert "Content-Length" in _error(*raw.exchange(data), 400), bad
    data = _request("POST", "/api/fk", FK_BODY, Content_Length="9" * 400)
    assert "at most 65536" in _error(*raw.exchange(data), 413)
    data = _request("POST", "/api/fk", b"1b\r\n" + FK_BODY + b"\r\n0\r\n\r\n",
                    Transfer_Encoding="chunked")
    assert "Content-Length" in _error(*raw.exchange(data), 411)


def test_a_huge_body_is_refused_before_it_is_read(raw):
    """100 MB announced: the 413 comes after the first 64 kB, without waiting for the rest."""
    with raw.connect(timeout=30) as s:
        s.sendall(_request("POST", "/api/fk", b"x" * 65536, Content_Length=str(10 ** 8)))
        reply = _read_all(s)
    head, _, body = reply.partition(b"\r\n\r\n")
    assert int(head.split()[1]) == 413
    assert "at most 65536" in json.loads(body)["error"]


def test_a_client_sending_a_big_body_blindly_reads_the_413(raw):
    """http.client sends all of a body before it reads: the server lets it finish (up to
    16 MiB, discarded) so that it sees the refusal instead of a broken pipe."""
    import http.client

    for size in (2 ** 20, 10 * 2 ** 20):
        conn = http.client.HTTPConnection("127.0.0.1", raw.port, timeout=60)
        raw.connections += 1
        conn.request("POST", "/api/fk", body=b"x" * size, headers={"Content-Type": "application/json"})
        resp = conn.getresponse()
        assert resp.status == 413 and "at most 65536" in json.loads(resp.read())["error"]
        conn.close()


def test_clients_that_go_away_before_the_answer(raw):
    """Reset right after the request (the answer hits a closed socket), or mid-request."""
    requests = [_request("POST", "/api/fk", FK_BODY),
                _request("POST", "/api/simulate", b'{"case": "paper-1", "t_end": 1.6}'),
                _request("GET", "/api/workspace"),
                _request("POST", "/api/fk", FK_BODY)[:-5],
                b"GET /api/rob"]
    for data in requests:
        raw.reset_after(data)
    time.sleep(1.0)  # the server meets the resets while answering


def test_stderr_has_one_short_line_per_request_and_no_traceback(verbose):
    client, err, proc = verbose
    client.good_fk()
    assert _stop(proc) == 0
    lines = err.read_text().splitlines()
    assert "Traceback" not in err.read_text()
    assert lines[-1] == "scarasim gui: stopped"
    assert all(len(line) < 240 for line in lines), max(lines, key=len)
    assert 0 < len(lines) - 1 <= client.connections, (len(lines), client.connections)


def test_quiet_server_writes_nothing_for_bad_requests(tmp_path):
    proc, port = _start(tmp_path / "stderr.txt")
    try:
        raw = Raw(port)
        raw.post("/api/fk", b'{"q": [' + b"9" * 400 + b", 0, 0, 0]}")
        raw.post("/api/fk", b"[" * 30_000 + b"]" * 30_000)
        raw.exchange(b"GET /static/a\x00b HTTP/1.1\r\n\r\n")
        raw.exchange(b"GET / / HTTP/1.1\r\n\r\n")
        for _ in range(3):
            raw.reset_after(_request("GET", "/api/workspace"))
        time.sleep(1.0)
        raw.good_fk()
    finally:
        rc = _stop(proc)
    assert rc == 0
    assert (tmp_path / "stderr.txt").read_text() == "scarasim gui: stopped\n"
