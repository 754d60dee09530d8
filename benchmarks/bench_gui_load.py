"""Load on the browser tool's server: bursts of 200 concurrent `POST /api/fk` requests.

Prints how many were answered (200 OK) and the p50 / p99 / max latency of the answered ones,
for `scarasim gui` and, in the same run, for a plain `python -m http.server` peer serving a
1 kB static file (a ThreadingHTTPServer with socketserver's listen backlog of 5).  Both serve
from their own process on loopback; the clients are threads of this one, each timing one
request from the burst's start to the last byte of its answer.
"""

from __future__ import annotations

import http.client
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

CLIENTS = 200
ROUNDS = 3
FK_BODY = b'{"q": [0.1, 0.2, 0.0, 0.0]}'


def _start(cmd: list[str]) -> tuple[subprocess.Popen, int]:
    """Start a server process; its port from the first line it prints."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    line = proc.stdout.readline()
    m = re.search(r"127\.0\.0\.1[: ]+(?:port )?(\d+)", line)
    if not m:
        proc.kill()
        raise SystemExit(f"no port in the server's first line: {line!r}")
    return proc, int(m.group(1))


def _one(port: int, method: str, path: str, body: bytes | None) -> str:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.request(method, path, body=body, headers={"Content-Type": "application/json"})
        resp = conn.getresponse()
        resp.read()
        return str(resp.status)
    except OSError as exc:  # reset, refused, timed out
        return type(exc).__name__
    finally:
        conn.close()


def burst(port: int, method: str, path: str, body: bytes | None) -> list[tuple[str, float]]:
    """CLIENTS requests released at once: (outcome, seconds) each."""
    gate = threading.Barrier(CLIENTS + 1)
    results: list[tuple[str, float]] = []
    lock = threading.Lock()

    def client():
        gate.wait()
        t0 = time.perf_counter()
        outcome = _one(port, method, path, body)
        with lock:
            results.append((outcome, time.perf_counter() - t0))

    threads = [threading.Thread(target=client) for _ in range(CLIENTS)]
    for t in threads:
        t.start()
    gate.wait()
    for t in threads:
        t.join(120)
    return results


def _report(name: str, results: list[tuple[str, float]]) -> None:
    ok = sorted(dt for outcome, dt in results if outcome == "200")
    others = sorted({o for o, _ in results} - {"200"})
    failed = ", ".join(f"{sum(o == x for o, _ in results)} {x}" for x in others) or "none"
    if ok:
        p99 = ok[min(len(ok) - 1, int(0.99 * len(ok)))]
        times = f"{1e3 * statistics.median(ok):>8.0f}{1e3 * p99:>8.0f}{1e3 * ok[-1]:>8.0f}"
    else:
        times = f"{'-':>8}{'-':>8}{'-':>8}"
    print(f"{name:<34}{len(ok):>5} of {len(results):<6}{times}   {failed}", flush=True)


def _machine() -> str:
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                if line.startswith("model name")), platform.processor())
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"{cpu}, {os.cpu_count()} cores, load average {load}"


def main() -> int:
    print(f"machine: {_machine()}")
    print(f"{ROUNDS} bursts of {CLIENTS} concurrent requests each, loopback")
    with tempfile.TemporaryDirectory() as folder:
        Path(folder, "answer.json").write_bytes(b"[" + b"0.123456789, " * 78 + b"0]")
        servers = {
            "scarasim gui  POST /api/fk": (
                [sys.executable, "-u", "-m", "scarasim", "gui", "--port", "0", "--no-browser"],
                ("POST", "/api/fk", FK_BODY)),
            "http.server   GET 1 kB file": (
                [sys.executable, "-u", "-m", "http.server", "0", "--bind", "127.0.0.1",
                 "--directory", folder], ("GET", "/answer.json", None)),
        }
        print(f"{'server, request':<34}{'answered':<13}{'p50':>6}{'p99':>8}{'max':>8} ms   "
              "failed")
        for name, (cmd, request) in servers.items():
            proc, port = _start(cmd)
            try:
                _one(port, *request)  # warm up: imports, first answer
                for _ in range(ROUNDS):
                    _report(name, burst(port, *request))
                    time.sleep(0.5)
            finally:
                proc.terminate()
                proc.wait(30)
    print(f"after: load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"target: {CLIENTS} of {CLIENTS} answered, p99 under 1 s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
