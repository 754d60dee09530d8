"""The progress of a running study: a bar on a terminal, one closing line elsewhere."""

from __future__ import annotations

import math
import sys
import time

from ...common.progress import Bar


class Progress:
    """Runs done, failed, rate and the time left, on a stream (stderr).

    On a terminal (or with ``SCARASIM_PROGRESS=always``) a bar redraws in place; elsewhere (a
    log) nothing while the study runs, and one line, :meth:`line`, when the last run is in.
    """

    def __init__(self, total: int, *, stream=None, enabled: bool = True):
        self.total = total
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.bar = Bar(total, "sweep", "run", stream=self.stream, enabled=enabled)
        self.start = time.monotonic()
        self.done = 0
        self.failed = 0

    def update(self, ok: int, failed: int) -> None:
        self.done += ok + failed
        self.failed += failed
        self.bar.note(f"{self.failed} failed")
        self.bar.advance(ok + failed)
        if self.done >= self.total:
            self.finish()

    def finish(self) -> None:
        """Close the bar; without one, write the closing line (for the log)."""
        if self.enabled and not self.bar.shown:
            self.stream.write("sweep " + self.line() + "\n")
            self.stream.flush()
        self.bar.close()
        self.enabled = False  # once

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


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
