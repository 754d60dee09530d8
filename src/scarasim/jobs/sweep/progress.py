"""The progress line of a running study."""

from __future__ import annotations

import math
import sys
import time


class Progress:
    """A progress line on a stream (stderr): runs done, failed, rate and the time left.

    On a terminal the line redraws in place; elsewhere (a log) a line every few seconds.
    """

    def __init__(self, total: int, *, stream=None, enabled: bool = True, every_s: float = 5.0):
        self.total = total
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = every_s if not self.tty else 0.1
        self.start = time.monotonic()
        self.last = -math.inf
        self.done = 0
        self.failed = 0

    def update(self, ok: int, failed: int) -> None:
        self.done += ok + failed
        self.failed += failed
        now = time.monotonic()
        if self.done >= self.total or now - self.last >= self.every_s:
            self.last = now
            self._draw(now)

    def line(self, now: float | None = None) -> str:
        now = time.monotonic() if now is None else now
        elapsed = now - self.start
        width = 24
        filled = int(width * self.done / self.total) if self.total else width
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = _clock(left) if math.isfinite(left) else "--:--"
        return (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs, "
                f"{self.failed} failed, {rate:.2f} runs/s, "
                + (f"ETA {eta}" if self.done < self.total else f"took {_clock(elapsed)}"))

    def _draw(self, now: float) -> None:
        if not self.enabled:
            return
        end = "" if self.tty and self.done < self.total else "\n"
        self.stream.write(("\r" if self.tty else "") + "sweep " + self.line(now) + end)
        self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
