"""Figures drawn in worker processes while the command goes on.

Drawing and writing a run's five figures takes longer than simulating it, and importing
matplotlib alone about as long as loading the compiled kernels.  :class:`FigureWorkers` starts
a fork server at once (multiprocessing's "forkserver"): a fresh process that imports matplotlib
and the plotting module once (:mod:`~scarasim.views.figure_preload`) while the command loads
its kernels and simulates.  The workers are forked from it when the first figure is handed over
(plain arrays: a worker never imports the simulation), so none of them imports matplotlib
again, and the command writes its CSV files meanwhile, or simulates the next case.

Workers start only where a core is free (see :func:`default_workers`).  Where there is no fork
server (Windows) or the main module is a script that each worker would import again (see
:func:`_main_is_safe_to_skip`), they are forked from this process where it runs one thread,
else spawned, each importing matplotlib as it starts.
"""

from __future__ import annotations

import os
import sys
import threading

#: Workers started by default: the figures of one run split over two cores.
DEFAULT_WORKERS = 2
#: The environment variable that sets the number of workers (0: draw in the command itself).
WORKERS_ENV = "SCARASIM_FIGURE_WORKERS"
#: The module the fork server imports before it forks the workers.
PRELOAD = "scarasim.views.figure_preload"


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
    """Import what drawing needs, so the first figure does not wait for it (spawned workers)."""
    import importlib

    importlib.import_module(PRELOAD)
    return os.getpid()


def _main_is_safe_to_skip() -> bool:
    """Whether a process started by the fork server or spawned runs nothing of this one's
    main module: ``python -m`` (multiprocessing skips a package's __main__), ``python -c``, a
    notebook or a prompt (no file), or the installed ``scarasim`` script (its main guarded).
    A script run by path is imported again by each such process, and one without the
    ``if __name__ == "__main__"`` guard would run its commands again."""
    main = sys.modules.get("__main__")
    spec_name = getattr(getattr(main, "__spec__", None), "name", "") or ""
    path = getattr(main, "__file__", None)
    return (spec_name.endswith("__main__") or path is None
            or os.path.basename(path) in ("scarasim", "scarasim.exe"))


def _context():
    """(multiprocessing context, whether its workers need warming).

    The fork server, started now with the figure modules to import, where the main module
    allows it; else fork where this process runs one thread (a fork copies other threads'
    locks in whatever state they are), else spawn."""
    import multiprocessing

    methods = multiprocessing.get_all_start_methods()
    if "forkserver" in methods and _main_is_safe_to_skip():
        from multiprocessing import forkserver

        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload([PRELOAD])
        forkserver.ensure_running()  # returns at once; the server imports while we go on
        return context, False
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork"), True
    return multiprocessing.get_context("spawn"), True


def _stop_fork_server() -> None:
    """End the fork server (its workers have ended) and wait for it: it holds matplotlib in
    memory, and its workers' CPU time then counts for the command (rusage of waited
    children).  SIGTERM ends it at once; the end of its input, multiprocessing's own way,
    would have it tear down its interpreter first (0.1-0.4 s here)."""
    import signal
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)  # (no public way to stop it)
    pid = getattr(server, "_forkserver_pid", None)
    if pid is None or not hasattr(server, "_stop"):
        return  # it ends with this process
    try:
        os.kill(pid, signal.SIGTERM)
    except OSError:
        pass  # already gone
    server._stop()  # closes its pipe, reaps it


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

            context, warm = _context()
            self._pool = ProcessPoolExecutor(self.n, mp_context=context)
            self._fork_server = not warm
            for _ in range(self.n if warm else 0):  # each start a process now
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
            if self._fork_server:
                _stop_fork_server()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
