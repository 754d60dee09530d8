"""The HTTP side of the browser tool: the request handler and a server with bounded resources.

:mod:`.server` holds the JSON API; this module carries its requests and answers.

* :class:`Handler` reads a request (a strict ``Content-Length`` of at most ``MAX_BODY_BYTES``),
  hands ``/api/`` calls to ``api.handle`` and serves the static page.  Every refusal, those of
  http.server itself included, is a JSON ``{"error": ...}``; a client that goes away before
  its answer is no error; ``--verbose`` logs one short line per request.
* :class:`BoundedServer` listens with a backlog of ``REQUEST_QUEUE_SIZE`` (a burst of clients
  waits in the kernel instead of being reset), keeps the connections that have sent nothing
  yet in one waiting room (a selector, no thread each) and closes those still silent after
  ``read_timeout``; ``max_handlers`` worker threads answer; every later read on a connection,
  and every 16 kB piece of an answer, times out after ``read_timeout`` too (a stalled client
  is dropped, a slow one is not); a request must arrive whole within ``request_deadline``;
  past ``max_connections`` open connections a client gets a 503 at once.
"""

from __future__ import annotations

import collections
import heapq
import json
import math
import mimetypes
import queue
import selectors
import socket
import sys
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path
from urllib.parse import urlsplit

STATIC_DIR = Path(__file__).with_name("static")

MAX_BODY_BYTES = 64 * 1024
READ_TIMEOUT_S = 10.0  # a connection silent this long (before or within its request) is closed
#: a whole request (line, headers, body) must arrive within this, however it trickles in: a
#: byte every few seconds never trips READ_TIMEOUT_S but must not hold a handler for long
REQUEST_DEADLINE_S = 30.0
MAX_HANDLERS = 64  # worker threads answering requests
MAX_CONNECTIONS = 512  # open connections (waiting, queued, being answered); then 503
#: refused connections kept open for a moment so that their client reads the 503 (no thread
#: each, a file descriptor); past this many a refused connection is closed at once
MAX_LINGERING = 512
REQUEST_QUEUE_SIZE = 256  # listen backlog (socketserver's default of 5 resets a burst)
MAX_DISCARD_BYTES = 16 * 2 ** 20  # of a refused body still arriving, read and dropped
SEND_PIECE_BYTES = 16 * 1024  # an answer is sent in pieces: the time-out bounds each one
MAX_LOG_CHARS = 200
MAX_ECHO_CHARS = 80  # of a path or header shown back in an error message


class Refused(Exception):
    """A request refused before it reaches the API: HTTP status and message."""

    def __init__(self, status: int, message: str, *, body_unread: bool = False):
        super().__init__(message)
        self.status, self.message = int(status), message
        self.body_unread = body_unread  # the client may still be sending its body


def _shorten(text: str) -> str:
    return text if len(text) <= MAX_ECHO_CHARS else text[:MAX_ECHO_CHARS] + "..."


# --------------------------------------------------------------------------- the handler


class Handler(BaseHTTPRequestHandler):
    """One connection, one request (HTTP/1.0): the page's files and the JSON API."""

    server_version = "scarasim-gui/1"
    # answers to a request line too broken to name its version get a status line and headers
    # too (http.server assumes HTTP/0.9 there and sends the bare body)
    default_request_version = "HTTP/1.0"
    api = None  # the JSON API (server.Api); set on the subclass that make_server builds
    quiet: bool = True
    allowed_hosts: tuple[str, ...] | None = None

    def handle(self):
        self._answered = False
        try:
            super().handle()
        except (ConnectionError, TimeoutError) as exc:  # the client left, or stopped reading
            self.close_connection = True
            if not self._answered:
                self.log_message('"%s" dropped: %s', getattr(self, "requestline", ""),
                                 type(exc).__name__)

    def handle_one_request(self):
        # a watchdog ends the reading of a request that trickles in for too long: shutting the
        # socket's read side makes the blocked read return, and the request fails as cut off
        self._cut = False
        self._watch = self.server.deadlines.add(self.server.request_deadline, self._cut_off)
        try:
            super().handle_one_request()
        finally:
            self._watch.cancel()

    def _request_read(self) -> None:
        """The request has arrived whole: the deadline no longer applies (the answer may take
        as long as a simulation does)."""
        self._watch.cancel()

    def _cut_off(self) -> None:
        self._cut = True
        self.close_connection = True
        try:
            self.connection.shutdown(socket.SHUT_RD)
        except OSError:  # already closed
            pass

    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        if not self.quiet:
            super().log_message("%s", (format % args)[:MAX_LOG_CHARS])

    def send_error(self, code, message=None, explain=None):
        """http.server's own refusals (a bad request line, headers too long, ...) as JSON."""
        self.close_connection = True
        text = message or self.responses.get(code, ("error",))[0]
        self._json(code, {"error": text[:MAX_LOG_CHARS]})

    # -- answers -----------------------------------------------------------------------------

    def _send(self, status: int, payload: bytes, content_type: str) -> None:
        self._answered = True
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(payload)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.end_headers()
        if self.command != "HEAD":
            # a socket time-out bounds a whole sendall; a slow link (a 4 MB answer at 50 kB/s)
            # is fine as long as every piece leaves in time: only a stalled client is dropped
            view = memoryview(payload)
            for start in range(0, len(view), SEND_PIECE_BYTES):
                self.wfile.write(view[start:start + SEND_PIECE_BYTES])

    def _json(self, status: int, answer: dict) -> None:
        self._send(status, json.dumps(answer, separators=(",", ":")).encode(),
                   "application/json; charset=utf-8")

    def _answer(self, respond) -> None:
        """Run ``respond(path)``; a :class:`Refused` on the way becomes its JSON error."""
        try:
            if not self._host_ok():
                raise Refused(HTTPStatus.FORBIDDEN, "unexpected Host header")
            respond(self._path())
        except Refused as exc:
            self.close_connection = True
            self._json(exc.status, {"error": exc.message})
            if exc.body_unread:
                self._discard_input()

    def _discard_input(self) -> None:
        """Let a client that sends its whole body before reading finish sending (up to
        MAX_DISCARD_BYTES, for 1 s), so that it reads the refusal rather than a reset."""
        deadline = time.monotonic() + 1.0
        left = MAX_DISCARD_BYTES
        try:
            self.connection.shutdown(socket.SHUT_WR)  # the answer is complete
            self.connection.settimeout(0.2)
            while left > 0 and time.monotonic() < deadline:
                chunk = self.connection.recv(min(left, 65536))
                if not chunk:
                    break
                left -= len(chunk)
        except OSError:  # timed out or reset: done either way
            pass

    def _host_ok(self) -> bool:
        """Refuse other Host names when serving loopback (a DNS-rebinding page elsewhere)."""
        if self.allowed_hosts is None:
            return True
        host = (self.headers.get("Host") or "").strip().lower()
        if host.startswith("["):  # [::1]:port
            host = host[1:].split("]", 1)[0]
        else:
            host = host.rsplit(":", 1)[0]
        return host in self.allowed_hosts

    def _path(self) -> str:
        try:
            return urlsplit(self.path).path
        except ValueError:  # e.g. "http://[x/": an absolute URL with a broken host part
            raise Refused(HTTPStatus.BAD_REQUEST,
                          f"malformed request target {_shorten(self.path)!r}") from None

    # -- methods -----------------------------------------------------------------------------

    def do_GET(self):  # noqa: N802 - http.server's naming
        self._request_read()  # no body
        self._answer(self._get)

    do_HEAD = do_GET

    def do_POST(self):  # noqa: N802
        self._answer(self._post)

    def _refuse(self):
        self._json(HTTPStatus.METHOD_NOT_ALLOWED, {"error": f"{self.command} is not supported"})

    do_PUT = do_DELETE = do_PATCH = _refuse

    def _get(self, path: str) -> None:
        if path.startswith("/api/"):
            return self._json(*self.api.handle("GET", path))
        if path in ("/", "/index.html"):
            return self._static("index.html")
        if path.startswith("/static/"):
            return self._static(path[len("/static/"):])
        if path == "/favicon.ico":
            return self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
        raise Refused(HTTPStatus.NOT_FOUND, f"no such page: {_shorten(path)}")

    def _post(self, path: str) -> None:
        body = self._read_body()
        ctype = (self.headers.get("Content-Type") or "").split(";")[0].strip().lower()
        if path.startswith("/api/") and ctype != "application/json":
            # a JSON content type makes a cross-site form post impossible without CORS
            raise Refused(HTTPStatus.UNSUPPORTED_MEDIA_TYPE,
                          "send the request body as application/json")
        self._json(*self.api.handle("POST", path, body))

    def _read_body(self) -> bytes:
        """The body, exactly ``Content-Length`` bytes; a missing, false or huge length refused."""
        if "Transfer-Encoding" in self.headers:
            raise Refused(HTTPStatus.LENGTH_REQUIRED,
                          "send the request body with a Content-Length (no Transfer-Encoding)",
                          body_unread=True)
        text = self.headers.get("Content-Length", "0").strip()
        if not (text.isascii() and text.isdigit()):
            raise Refused(HTTPStatus.BAD_REQUEST, "Content-Length must be a whole number of "
                          f"bytes; got {_shorten(text)!r}", body_unread=True)
        if len(text) > 12 or int(text) > MAX_BODY_BYTES:  # refused before reading any of it
            raise Refused(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                          f"request body of {_shorten(text)} bytes; at most {MAX_BODY_BYTES}",
                          body_unread=True)
        length = int(text)
        try:
            body = self.rfile.read(length)
            self._request_read()
        except TimeoutError:
            raise Refused(HTTPStatus.REQUEST_TIMEOUT, f"the request body ({length} bytes "
                          f"announced) stopped arriving for {self.connection.gettimeout():g} s") \
                from None
        if len(body) < length and self._cut:
            raise Refused(HTTPStatus.REQUEST_TIMEOUT, f"the request did not arrive whole within "
                          f"{self.server.request_deadline:g} s ({len(body)} of {length} body "
                          "bytes)")
        if len(body) < length:
            raise Refused(HTTPStatus.BAD_REQUEST, f"the request body ended after {len(body)} "
                          f"of the {length} bytes its Content-Length announced")
        return body

    def _static(self, name: str) -> None:
        base = STATIC_DIR.resolve()
        try:
            target = (base / name).resolve()
            found = "\x00" not in name and base in target.parents and target.is_file()
        except (OSError, ValueError):  # a NUL byte, a name too long for the file system
            found = False
        if not found:
            raise Refused(HTTPStatus.NOT_FOUND, f"no such file: {_shorten(name)}")
        ctype = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        if ctype.startswith("text/") or ctype in ("application/javascript",
                                                  "text/javascript"):
            ctype += "; charset=utf-8"
        self._send(HTTPStatus.OK, target.read_bytes(), ctype)


# --------------------------------------------------------------------------- the server


def _check_limits(read_timeout, max_handlers, max_connections, request_deadline) -> None:
    for name, s in (("read_timeout", read_timeout), ("request_deadline", request_deadline)):
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) \
                or s <= 0:
            raise ValueError(f"{name} must be a number of seconds > 0; got {s!r}")
    for name, n in (("max_handlers", max_handlers), ("max_connections", max_connections)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"{name} must be a whole number >= 1; got {n!r}")


class BoundedServer(HTTPServer):
    """An HTTP server whose threads, connections and waits are bounded (module docstring)."""

    request_queue_size = REQUEST_QUEUE_SIZE

    def __init__(self, address, handler, *, read_timeout: float = READ_TIMEOUT_S,
                 max_handlers: int = MAX_HANDLERS, max_connections: int = MAX_CONNECTIONS,
                 request_deadline: float = REQUEST_DEADLINE_S):
        _check_limits(read_timeout, max_handlers, max_connections, request_deadline)
        super().__init__(address, handler)
        self.read_timeout = float(read_timeout)
        self.request_deadline = float(request_deadline)
        self.max_connections = max_connections
        self._open = 0
        self._open_lock = threading.Lock()
        self._ready: queue.SimpleQueue = queue.SimpleQueue()  # (socket, address) to answer
        self._room = _WaitingRoom(self._ready.put, self._release, self.read_timeout)
        self.deadlines = _Deadlines()
        self._workers = [threading.Thread(target=self._work, name=f"scarasim-gui-{k}",
                                          daemon=True) for k in range(max_handlers)]
        for worker in self._workers:
            worker.start()

    @property
    def open_connections(self) -> int:
        """Connections accepted and not closed yet: waiting, queued or being answered."""
        return self._open

    def process_request(self, request, client_address):
        """serve_forever's hand-off of an accepted connection: to the waiting room, or 503."""
        with self._open_lock:
            full = self._open >= self.max_connections
            self._open += not full
        if full:
            return self._refuse_busy(request)
        request.settimeout(self.read_timeout)
        self._room.add(request, client_address)

    def _refuse_busy(self, request) -> None:
        body = json.dumps({"error": f"the server has {self.max_connections} connections open "
                                    "already; try again in a moment"}).encode()
        head = ("HTTP/1.0 503 Service Unavailable\r\nContent-Type: application/json; "
                f"charset=utf-8\r\nContent-Length: {len(body)}\r\nRetry-After: 1\r\n\r\n")
        try:
            request.setblocking(False)  # a few bytes into an empty send buffer
            request.sendall(head.encode() + body)
            request.shutdown(socket.SHUT_WR)
        except OSError:
            return request.close()
        if self._room.refused_count() >= MAX_LINGERING:
            return request.close()  # a flood: no lingering either
        self._room.add(request, None, _WaitingRoom.REFUSED)

    def _work(self) -> None:
        while (item := self._ready.get()) is not None:
            request, client_address = item
            try:
                self.finish_request(request, client_address)
            except Exception:  # a bug in answering: one line, and the worker goes on
                self.handle_error(request, client_address)
            finally:
                self._release(request)

    def _release(self, request) -> None:
        self.shutdown_request(request)
        with self._open_lock:
            self._open -= 1

    def handle_error(self, request, client_address):
        exc = sys.exc_info()[1]
        print(f"scarasim gui: answering {client_address[0]} failed: {type(exc).__name__}: "
              f"{str(exc)[:MAX_LOG_CHARS]}", file=sys.stderr)

    def server_close(self):
        super().server_close()
        if not hasattr(self, "_room"):  # binding failed: TCPServer.__init__ closes at once
            return
        self._room.close()
        self.deadlines.close()
        for _ in self._workers:
            self._ready.put(None)


class _Deadline:
    """One watched deadline; :meth:`cancel` before it passes and its action never runs."""

    __slots__ = ("when", "action", "cancelled")

    def __init__(self, when: float, action):
        self.when, self.action, self.cancelled = when, action, False

    def cancel(self) -> None:
        self.cancelled = True

    def __lt__(self, other: "_Deadline") -> bool:
        return self.when < other.when


class _Deadlines:
    """Actions due at deadlines, run by one thread for the whole server (not one per request,
    as threading.Timer would start)."""

    def __init__(self):
        self._heap: list[_Deadline] = []
        self._wake = threading.Condition()
        self._closed = False
        threading.Thread(target=self._run, name="scarasim-gui-deadlines", daemon=True).start()

    def add(self, seconds: float, action) -> _Deadline:
        entry = _Deadline(time.monotonic() + seconds, action)
        with self._wake:
            heapq.heappush(self._heap, entry)
            if self._heap[0] is entry:
                self._wake.notify()
        return entry

    def close(self) -> None:
        with self._wake:
            self._closed = True
            self._wake.notify()

    def _run(self) -> None:
        while True:
            with self._wake:
                while not self._closed and (not self._heap or self._heap[0].cancelled
                                            or self._heap[0].when > time.monotonic()):
                    if self._heap and self._heap[0].cancelled:
                        heapq.heappop(self._heap)
                        continue
                    wait = self._heap[0].when - time.monotonic() if self._heap else None
                    self._wake.wait(wait)
                if self._closed:
                    return
                due = heapq.heappop(self._heap)
            due.action()


class _WaitingRoom:
    """Connections that wait for their client, watched by one thread with one selector (no
    thread each).  Two kinds, each closed when it has waited its time-out:

    * ``NEW`` connections go to ``ready`` (for a worker) at their first bytes; still silent
      after ``timeout`` s they are closed by ``drop``;
    * ``REFUSED`` ones (a 503 written) have what their client still sends read and dropped,
      so that it reads the refusal rather than a reset; closed at its end or after 1 s.
    """

    NEW, REFUSED = "new", "refused"
    LINGER_S = 1.0

    def __init__(self, ready, drop, timeout: float):
        self._ready = ready
        self._close = {self.NEW: drop, self.REFUSED: socket.socket.close}
        self._timeout = {self.NEW: timeout, self.REFUSED: self.LINGER_S}
        # kind -> {socket: (deadline, address)}: one time-out a kind, so oldest first
        self._waiting: dict[str, dict] = {self.NEW: {}, self.REFUSED: {}}
        self._arrivals: collections.deque = collections.deque()  # thread-safe appends
        self._selector = selectors.DefaultSelector()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_w.setblocking(False)
        self._selector.register(self._wake_r, selectors.EVENT_READ)
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="scarasim-gui-waiting",
                                        daemon=True)
        self._thread.start()

    def add(self, sock, address, kind: str = NEW) -> None:
        self._arrivals.append((sock, address, kind))
        self._wake()

    def refused_count(self) -> int:
        return len(self._waiting[self.REFUSED])

    def close(self) -> None:
        self._closed = True
        self._wake()
        self._thread.join(10)

    def _wake(self) -> None:
        try:
            self._wake_w.send(b"\0")
        except OSError:  # the pipe is full (a wake-up is pending anyway) or closed
            pass

    def _run(self) -> None:
        while not self._closed:
            for key, _ in self._selector.select(self._next_timeout()):
                if key.fileobj is self._wake_r:
                    self._wake_r.recv(4096)
                elif key.data == self.NEW:
                    self._ready((key.fileobj, self._leave(key.fileobj, self.NEW)))
                else:
                    self._discard(key.fileobj)
            self._admit()
            self._expire(time.monotonic())
        self._admit()
        self._expire(math.inf)
        self._selector.close()
        self._wake_r.close()
        self._wake_w.close()

    def _next_timeout(self) -> float | None:
        deadlines = [next(iter(w.values()))[0] for w in self._waiting.values() if w]
        return max(0.0, min(deadlines) - time.monotonic()) if deadlines else None

    def _admit(self) -> None:
        while self._arrivals:
            sock, address, kind = self._arrivals.popleft()
            self._selector.register(sock, selectors.EVENT_READ, kind)
            self._waiting[kind][sock] = (time.monotonic() + self._timeout[kind], address)

    def _expire(self, now: float) -> None:
        for kind, waiting in self._waiting.items():
            for sock, (deadline, _) in list(waiting.items()):
                if deadline > now:
                    break  # the rest came later
                self._leave(sock, kind)
                self._close[kind](sock)

    def _discard(self, sock) -> None:
        try:
            more = sock.recv(65536)
        except OSError:
            more = b""
        if not more:  # the client has closed its side: done
            self._leave(sock, self.REFUSED)
            sock.close()

    def _leave(self, sock, kind: str):
        self._selector.unregister(sock)
        return self._waiting[kind].pop(sock)[1]
