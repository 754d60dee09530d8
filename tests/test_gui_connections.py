"""The browser tool's server under many connections: a burst of clients is answered in full,
silent connections cost no thread and are closed after the read timeout, and past the cap on
open connections a client gets a quick 503.  Outcomes are counted, never timed (generous
time-outs only); ``benchmarks/bench_gui_load.py`` prints the latencies.
"""

from __future__ import annotations

import collections
import http.client
import json
import socket
import threading
import time

import pytest

from scarasim.views.gui import server as gui_server

FK_BODY = json.dumps({"q": [0.1, 0.2, 0.0, 0.0]})


@pytest.fixture
def serve(paper):
    """Start servers over the paper robot with the given options; all are stopped afterwards."""
    started = []

    def start(**kw):
        srv = gui_server.make_server(paper, port=0, **kw)
        gui_server.serve_in_thread(srv)
        started.append(srv)
        return srv

    yield start
    for srv in started:
        srv.shutdown()
        srv.server_close()


def _fk(srv, timeout: float = 60.0) -> int:
    conn = http.client.HTTPConnection("127.0.0.1", srv.server_address[1], timeout=timeout)
    try:
        conn.request("POST", "/api/fk", body=FK_BODY, headers={"Content-Type": "application/json"})
        resp = conn.getresponse()
        answer = json.loads(resp.read())
        assert resp.status != 200 or answer["within_limits"] is True
        return resp.status
    finally:
        conn.close()


def _idle(srv, n: int) -> list[socket.socket]:
    return [socket.create_connection(("127.0.0.1", srv.server_address[1]), timeout=30)
            for _ in range(n)]


def _wait_until(condition, timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            return False
        time.sleep(0.02)
    return True


def test_200_concurrent_fk_requests_are_all_answered(serve):
    srv = serve()
    n = 200
    start = threading.Barrier(n)
    outcomes = collections.Counter()
    lock = threading.Lock()

    def client():
        start.wait()
        try:
            outcome = _fk(srv)
        except OSError as exc:  # a reset or a refused connection: the bug this guards
            outcome = type(exc).__name__
        with lock:
            outcomes[outcome] += 1

    threads = [threading.Thread(target=client) for _ in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert outcomes == {200: n}
    assert _wait_until(lambda: srv.open_connections == 0)


def test_silent_connections_hold_no_thread_and_block_nobody(serve):
    srv = serve(read_timeout=60)
    threads_before = threading.active_count()
    idle = _idle(srv, 300)
    try:
        assert _wait_until(lambda: srv.open_connections == 300), srv.open_connections
        # the waiting room holds them: no thread per connection (a handler or the deadline
        # watcher starting meanwhile is allowed; 300 threads are not)
        assert threading.active_count() - threads_before <= gui_server.MAX_HANDLERS + 1
        assert _fk(srv) == 200  # answered while the 300 are still open
        assert srv.open_connections >= 300  # (the fk connection may not be released yet)
    finally:
        for s in idle:
            s.close()
    assert _wait_until(lambda: srv.open_connections == 0), srv.open_connections


def test_silent_connections_are_closed_after_the_read_timeout(serve):
    srv = serve(read_timeout=0.5)
    idle = _idle(srv, 50)
    for s in idle:
        assert s.recv(1) == b""  # the server closed it (else: socket.timeout after 30 s)
        s.close()
    assert _wait_until(lambda: srv.open_connections == 0), srv.open_connections
    assert _fk(srv) == 200


def test_requests_stalled_midway_free_their_handler(serve):
    """Both handlers of a 2-handler server are held by requests stalled after their first
    line; they are dropped at the read timeout and the queued request is answered."""
    srv = serve(read_timeout=0.5, max_handlers=2)
    stalled = _idle(srv, 2)
    for s in stalled:
        s.sendall(b"GET /api/robot HTTP/1.1\r\n")
    assert _fk(srv) == 200
    for s in stalled:
        assert s.recv(1) == b""
        s.close()


def test_a_body_that_stops_arriving_gets_408(serve):
    srv = serve(read_timeout=0.5)
    with socket.create_connection(("127.0.0.1", srv.server_address[1]), timeout=30) as s:
        s.sendall(b"POST /api/fk HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json"
                  b"\r\nContent-Length: 100\r\n\r\n" + FK_BODY.encode())
        reply = b"".join(iter(lambda: s.recv(65536), b""))
    head, _, body = reply.partition(b"\r\n\r\n")
    assert head.split()[1] == b"408", reply
    assert "100 bytes" in json.loads(body)["error"]
    assert _fk(srv) == 200


def test_connections_past_the_cap_get_a_quick_503(serve):
    srv = serve(read_timeout=60, max_connections=10)
    idle = _idle(srv, 10)
    try:
        assert _wait_until(lambda: srv.open_connections == 10)
        for _ in range(50):  # each client reads the refusal (not a reset: its request is read)
            conn = http.client.HTTPConnection("127.0.0.1", srv.server_address[1], timeout=30)
            conn.request("POST", "/api/fk", body=FK_BODY,
                         headers={"Content-Type": "application/json"})
            resp = conn.getresponse()
            assert resp.status == 503 and resp.getheader("Retry-After") == "1"
            assert "10 connections" in json.loads(resp.read())["error"]
            conn.close()
    finally:
        for s in idle:
            s.close()
    assert _wait_until(lambda: srv.open_connections == 0)
    assert _fk(srv) == 200


def test_make_server_refuses_nonsense_limits(paper):
    for kw in ({"read_timeout": 0}, {"max_handlers": 0}, {"max_connections": 0},
               {"read_timeout": float("nan")}, {"request_deadline": -1.0}):
        with pytest.raises(ValueError):
            gui_server.make_server(paper, port=0, **kw)


@pytest.fixture
def small_send_buffers(monkeypatch):
    """Accepted sockets get a 4 kB send buffer: the kernel cannot take a whole answer at once,
    as on a slow link."""
    from scarasim.views.gui import transport

    accept = transport.BoundedServer.process_request

    def process_request(self, request, client_address):
        request.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
        accept(self, request, client_address)

    monkeypatch.setattr(transport.BoundedServer, "process_request", process_request)


def _send_simulate(s: socket.socket, **body) -> None:
    data = json.dumps(body).encode()
    s.sendall(b"POST /api/simulate HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
              b"application/json\r\nContent-Length: %d\r\n\r\n%s" % (len(data), data))


def test_a_big_answer_to_a_slow_steady_reader_arrives_whole(serve, small_send_buffers):
    """The read time-out (0.5 s) bounds each piece of an answer, not the whole: a 2.5 MB
    answer read 64 kB at most every 20 ms (so over more than 39 x 20 ms) arrives whole."""
    srv = serve(read_timeout=0.5)
    with socket.create_connection(("127.0.0.1", srv.server_address[1]), timeout=180) as s:
        _send_simulate(s, case="paper-3", dt_out=2e-4)
        chunks = [s.recv(65536)]  # the simulation has run once the answer starts
        while chunks[-1]:
            time.sleep(0.02)
            chunks.append(s.recv(65536))
    head, _, payload = b"".join(chunks).partition(b"\r\n\r\n")
    assert head.split()[1] == b"200" and len(chunks) > 40
    answer = json.loads(payload)
    assert answer["n_samples"] == 12501 and len(answer["columns"]["q1"]) == 12501


def test_a_client_that_stops_reading_is_dropped(serve, small_send_buffers):
    """A client that reads nothing of its answer holds the only handler until the read
    time-out; then it is dropped and the next request is answered."""
    srv = serve(read_timeout=0.5, max_handlers=1)
    with socket.create_connection(("127.0.0.1", srv.server_address[1]), timeout=180) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        _send_simulate(s, case="paper-3", dt_out=2e-4)
        assert _fk(srv, timeout=180) == 200
        # what the kernels hold still arrives, then the end (the FIN waits behind that data)
        received = b"".join(iter(lambda: s.recv(65536), b""))
    assert 0 < len(received) < 2_000_000  # cut: not the whole 2.5 MB answer


def test_the_help_states_the_limits_the_server_uses():
    import subprocess
    import sys

    from scarasim.views.gui import transport

    text = " ".join(subprocess.run([sys.executable, "-m", "scarasim", "gui", "--help"],
                                   capture_output=True, text=True, check=True).stdout.split())
    assert f"a connection silent for {transport.READ_TIMEOUT_S:g} s is closed" in text
    assert f"a request must arrive whole within {transport.REQUEST_DEADLINE_S:g} s" in text
    assert f"{transport.MAX_HANDLERS} requests are answered at once" in text
    assert f"past {transport.MAX_CONNECTIONS} open connections a client gets 503" in text


def _trickle(sock, data: bytes, every: float, stop) -> None:
    """Send ``data`` a byte at a time, ``every`` s apart, until done or the server closes."""
    for byte in data:
        if stop.is_set():
            return
        try:
            sock.sendall(bytes([byte]))
        except OSError:
            return
        time.sleep(every)


@pytest.mark.parametrize("part", ["headers", "body"])
def test_a_request_trickling_in_is_cut_off_at_the_request_deadline(serve, part):
    """A byte every 0.2 s never trips the 1 s read time-out, but the whole request must arrive
    within the 1.5 s deadline: the handler is freed and the connection closed well before
    the trickle would end (about 8 s)."""
    import threading

    srv = serve(read_timeout=1.0, request_deadline=1.5, max_handlers=1)
    head = (b"POST /api/fk HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            b"Content-Length: " + str(len(FK_BODY)).encode() + b"\r\n\r\n")
    with socket.create_connection(("127.0.0.1", srv.server_address[1]), timeout=30) as s:
        if part == "body":
            s.sendall(head)
        data = (head if part == "headers" else b"") + FK_BODY.encode()
        stop = threading.Event()
        sender = threading.Thread(target=_trickle, args=(s, data, 0.2, stop), daemon=True)
        start = time.monotonic()
        sender.start()
        reply = b"".join(iter(lambda: s.recv(65536), b""))
        took = time.monotonic() - start
        stop.set()
    assert 1.4 < took < 6.0, took  # cut at the deadline, not at the end of the trickle
    if part == "body":  # the headers came whole: the refusal says why
        head_, _, body = reply.partition(b"\r\n\r\n")
        assert head_.split()[1] == b"408", reply
        assert "did not arrive whole within 1.5 s" in json.loads(body)["error"]
    assert _fk(srv) == 200  # the only handler is free again


def test_a_slow_answer_is_not_cut_by_the_request_deadline(serve):
    """The deadline covers the request only: an answer that takes longer (a 20 s simulation,
    10,000 samples) still arrives whole."""
    srv = serve(request_deadline=0.02)
    conn = http.client.HTTPConnection("127.0.0.1", srv.server_address[1], timeout=60)
    start = time.monotonic()
    conn.request("POST", "/api/simulate", headers={"Content-Type": "application/json"},
                 body=json.dumps({"case": "paper-3", "t_end": 20.0, "dt_out": 0.002}))
    resp = conn.getresponse()
    answer = json.loads(resp.read())
    took = time.monotonic() - start
    conn.close()
    assert resp.status == 200 and answer["success"] is True and answer["n_samples"] == 10001
    assert took > 0.02  # the answer did outlast the deadline
