"""Figures drawn in worker processes while the command goes on.

Drawing and writing a run's five figures takes longer than simulating it, and importing
matplotlib alone about as long as loading the compiled kernels.  :class:`FigureWorkers` starts
its processes at once, so each imports matplotlib while the command loads its kernels and
simulates; the command then hands each figure to the pool (plain arrays: a worker never
imports the simulation) and writes its CSV files meanwhile, or simulates the next case.

Workers start only where a core is free (see :func:`default_workers`); they are forked
where the process runs one thread (a command: quick, nothing to import
twice), spawned otherwise (a test runner or a notebook with threads, which a fork would copy
in whatever state their locks are).
"""

from __future__ import annotations

import os
import threading

#: Workers started by default: the figures of one run split over two cores.
DEFAULT_WORKERS = 2
#: The environment variable that sets the number of workers (0: draw in the command itself).
WORKERS_ENV = "SCARASIM_FIGURE_WORKERS"


def default_workers() -> int:
    """$SCARASIM_FIGURE_WORKERS, or DEFAULT_WORKERS where a core is free (load average below
    the cores less one), else 0: on a machine already busy, workers only take turns with the
    command and add their own start-up."""
    from ..common.errors import InputError

    text = os.environ.get(WORKERS_ENV, "").strip()
    if not text:
        busy = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
        return DEFAULT_WORKERS if busy <= (os.cpu_count() or 1) - 1 else 0
    if not text.isdigit() or int(text) > 64:
        raise InputError(f"{WORKERS_ENV} = {text!r}: allowed a whole number from 0 (figures "
                         "drawn by the command itself) to 64")
    return int(text)


def _warm() -> int:
    """Import what drawing needs, so the first figure does not wait for it."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401

    from . import plotting  # noqa: F401

    return os.getpid()


def _context():
    import multiprocessing

    return multiprocessing.get_context("fork" if threading.active_count() == 1
                                       and os.name == "posix" else "spawn")


class FigureWorkers:
    """A pool of figure-drawing processes; ``submit(fn, *args)`` returns a Future.

    With ``n`` = 0 (or one core) there are no processes: ``submit`` runs ``fn`` at once.
    Use as a context manager (it waits for the figures on the way out)."""

    def __init__(self, n: int | None = None):
        n = default_workers() if n is None else int(n)
        self.n = max(0, min(n, os.cpu_count() or 1)) if n > 0 else 0
        if self.n == 1:
            self.n = 0  # one core: a worker would only take turns with this process
        self._pool = None
        if self.n:
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(self.n, mp_context=_context())
            for _ in range(self.n):  # each start a process now, which imports matplotlib
                self._pool.submit(_warm)

    def submit(self, fn, *args):
        if self._pool is not None:
            return self._pool.submit(fn, *args)
        from concurrent.futures import Future

        done: Future = Future()
        try:
            done.set_result(fn(*args))
        except Exception as exc:  # noqa: BLE001 - raised again by done.result()
            done.set_exception(exc)
        return done

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
