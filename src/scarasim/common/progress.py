"""Progress bars on stderr (tqdm), one look for every long command.

A bar draws only when its stream is a terminal, so logs, pipes and captured output stay
clean.  The environment variable ``SCARASIM_PROGRESS`` overrides that: ``always`` draws on any
stream (how the tests see a bar), ``never`` draws on none.
"""

from __future__ import annotations

import os
import sys
import threading

ENV = "SCARASIM_PROGRESS"
MODES = ("auto", "always", "never")
#: How often a bar redraws by itself while one long step runs (its clock keeps moving).
TICK_S = 0.5


def is_terminal(stream) -> bool:
    return bool(getattr(stream, "isatty", lambda: False)())


def shows_on(stream) -> bool:
    """Whether a bar draws on ``stream``: a terminal, unless ``SCARASIM_PROGRESS`` says."""
    mode = os.environ.get(ENV, "auto").strip().lower()
    if mode == "always":
        return True
    if mode == "never":
        return False
    return is_terminal(stream)


class Bar:
    """A tqdm bar of ``total`` units (None: a clock only), or nothing when it does not show.

    ``advance`` counts finished units; ``note`` names the step now running.  While shown, a
    timer redraws it every :data:`TICK_S`, so a single long step still shows time passing.
    Use it as a context manager (or call :meth:`close`).
    """

    def __init__(self, total: int | None, desc: str, unit: str = "it", *, stream=None,
                 enabled: bool = True):
        self.stream = sys.stderr if stream is None else stream
        self.shown = enabled and shows_on(self.stream)
        self._bar = _tqdm(total, desc, unit, self.stream) if self.shown else None
        self._stop = threading.Event()
        if self._bar is not None:
            threading.Thread(target=self._tick, daemon=True).start()

    def advance(self, n: int = 1) -> None:
        if self._bar is not None and n:
            self._bar.update(n)

    def note(self, text: str) -> None:
        if self._bar is not None:
            self._bar.set_postfix_str(text)

    def finish(self) -> None:
        """The work ended before ``total`` (a search that converged): the bar ends full."""
        if self._bar is not None and self._bar.total is not None:
            self._bar.total = self._bar.n
            self._bar.refresh()

    def close(self) -> None:
        self._stop.set()
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _tick(self) -> None:
        while not self._stop.wait(TICK_S):
            bar = self._bar
            if bar is not None:
                bar.refresh()

    def __enter__(self) -> "Bar":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _tqdm(total, desc, unit, stream):
    from tqdm import tqdm

    # a clock only (no total): the description, the step and the time, no rate of "units"
    fmt = None if total is not None else "{desc}{postfix} [{elapsed}]"
    return tqdm(total=total, desc=desc, unit=unit, file=stream, leave=True, mininterval=0.1,
                dynamic_ncols=True, bar_format=fmt)
