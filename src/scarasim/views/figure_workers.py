"""Figures drawn in worker processes while the command goes on.

Drawing and writing a run's five figures takes longer than simulating it, and importing
matplotlib alone about as long as loading the compiled kernels.  On Linux :class:`FigureWorkers`
forks this process at once (:class:`_ForkedServer`): the child, the figure server, imports
matplotlib and the plotting module (:mod:`~scarasim.views.figure_preload`) while the command
loads its kernels and simulates, then forks its workers, which draw the figures handed over
(plain arrays: they never import the simulation).  A fork shares what this process has
loaded (the interpreter, numpy): multiprocessing's fork server would start a new interpreter,
and a resource tracker, and import numpy again, 0.2-0.3 s of CPU on the cores the command
needs.

Workers start only where a core is free (see :func:`default_workers`).  Elsewhere (no fork, or
not Linux: macOS's system libraries are not safe to fork) multiprocessing's fork server is
used where the main module allows it (see :func:`_main_is_safe_to_skip`), else the workers are
spawned, each importing matplotlib as it starts.
"""

from __future__ import annotations

import itertools
import os
import sys
import threading

from ..common.machine import usable_cores

#: Workers started by default: the figures of one run split over two cores.
DEFAULT_WORKERS = 2
#: The environment variable that sets the number of workers (0: draw in the command itself).
WORKERS_ENV = "SCARASIM_FIGURE_WORKERS"
#: How long closing waits for the figure server to finish its figures before it is killed (s).
CLOSE_WAIT_S = 120.0
#: The module the fork server imports before it forks the workers.
PRELOAD = "scarasim.views.figure_preload"


def busy_cores(loadavg: str = "/proc/loadavg") -> float:
    """The tasks running now besides this one (Linux: /proc/loadavg's runnable count), else
    the 1-minute load average: the average still counts the last minute's commands (a
    benchmark's, the user's previous run) for a command that lasts a second."""
    try:
        with open(loadavg) as f:
            running = f.read().split()[3].split("/")[0]
        return max(int(running) - 1, 0)
    except (OSError, IndexError, ValueError):
        return os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0


def default_workers() -> int:
    """$SCARASIM_FIGURE_WORKERS, or DEFAULT_WORKERS where a core is free (:func:`busy_cores`
    at most the usable cores less one), else 0: on a machine already busy, workers only take
    turns with the command and add their own start-up."""
    from ..common.errors import InputError

    text = os.environ.get(WORKERS_ENV, "").strip()
    if not text:
        return DEFAULT_WORKERS if busy_cores() <= usable_cores() - 1 else 0
    if not text.isdigit() or int(text) > 64:
        raise InputError(f"{WORKERS_ENV} = {text!r}: allowed a whole number from 0 (figures "
                         "drawn by the command itself) to 64")
    return int(text)


def _can_fork_server() -> bool:
    """A figure server forked from this process: on Linux, while this process runs one Python
    thread (a fork copies other threads' locks in whatever state they are; OpenBLAS's threads,
    which Python does not see, hold none that the server uses)."""
    return (sys.platform.startswith("linux") and hasattr(os, "fork")
            and threading.active_count() == 1)


class _ForkedServer:
    """A child of this process that imports matplotlib and draws what :meth:`submit` hands
    over in ``n`` workers forked from it; each call's Future is set by a reader thread."""

    def __init__(self, n: int):
        import socket

        import numpy  # noqa: F401 - imported once, here: the server shares it

        for stream in (sys.stdout, sys.stderr):  # else the child could write it out again
            stream.flush()
        mine, theirs = socket.socketpair()
        pid = os.fork()
        if pid == 0:  # the figure server: it never returns
            mine.close()
            _serve(_Channel(theirs), n)
        theirs.close()
        self._pid = pid
        self._conn = _Channel(mine)
        self._futures: dict = {}  # key -> Future of each figure not yet drawn
        self._keys = itertools.count()
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, name="figure-results", daemon=True)
        self._reader.start()

    def submit(self, fn, *args):
        from concurrent.futures import Future

        done: Future = Future()
        done.set_running_or_notify_cancel()  # handed over: it runs to its end (never cancelled)
        with self._lock:
            key = next(self._keys)
            self._futures[key] = done
            try:
                self._conn.send((key, fn, args))
            except OSError:  # the server is gone
                self._futures.pop(key, None)
                done.set_exception(_ended())
            except BaseException:  # arguments that do not pickle, or ^C while sending
                self._futures.pop(key, None)
                raise
        return done

    def _read(self) -> None:
        """Set each Future from the server's replies; at the end of them, fail the rest (also
        when a reply cannot be read: no Future is left waiting)."""
        why = _ended()
        try:
            while True:
                key, ok, value = self._conn.recv()
                future = self._futures.pop(key)
                if ok:
                    future.set_result(value)
                else:
                    future.set_exception(value)
        except (EOFError, OSError):
            pass
        except Exception as exc:  # noqa: BLE001 - a reply that does not unpickle
            why = RuntimeError(f"a figure's result could not be read back: {exc}")
        with self._lock:
            left, self._futures = list(self._futures.values()), {}
        for future in left:
            future.set_exception(why)

    def close(self) -> None:
        """Let the server finish what it was given, then wait for it (at most CLOSE_WAIT_S:
        a server that hangs is killed, its figures failed)."""
        import signal

        with self._lock:
            try:
                self._conn.send(None)
            except OSError:
                pass  # it has ended already, or the channel broke (^C while sending)
        self._reader.join(CLOSE_WAIT_S)
        if self._reader.is_alive():
            os.kill(self._pid, signal.SIGKILL)
            self._reader.join()
        self._conn.close()
        os.waitpid(self._pid, 0)


def _ended() -> RuntimeError:
    return RuntimeError("the figure server process ended before drawing the figure")


class _Channel:
    """Pickled objects over a socket, each after its length (multiprocessing's Connection
    does the same, but importing it costs the command 15 ms before its kernels)."""

    _HEAD = 8

    def __init__(self, sock):
        self._sock = sock
        self._broken = False

    def send(self, obj) -> None:
        """One message.  Interrupted part-way (^C), the channel is shut for writing: the other
        end then reads its end instead of waiting for the rest, and sends fail from then on."""
        import pickle
        import socket

        if self._broken:
            raise OSError("the figure channel broke while a message was being sent")
        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)  # (fails: nothing sent)
        try:
            self._sock.sendall(len(data).to_bytes(self._HEAD, "little") + data)
        except BaseException:
            self._broken = True
            try:
                self._sock.shutdown(socket.SHUT_WR)
            except OSError:
                pass
            raise

    def recv(self):
        """The next object; EOFError once the other end is closed."""
        import pickle

        return pickle.loads(self._exactly(int.from_bytes(self._exactly(self._HEAD), "little")))

    def _exactly(self, n: int) -> bytearray:
        buf = bytearray(n)
        view, got = memoryview(buf), 0
        while got < n:
            k = self._sock.recv_into(view[got:])
            if k == 0:
                raise EOFError("the other end closed")
            got += k
        return buf

    def close(self) -> None:
        self._sock.close()


def _serve(conn, n: int) -> None:
    """The figure server's life: import the figure modules, fork ``n`` workers, hand each
    job on and send its result back; end (without the interpreter's teardown) at the end of
    the jobs or of the command."""
    import importlib
    import signal
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # ^C is for the command to handle
        try:
            importlib.import_module(PRELOAD)
        except Exception:  # noqa: BLE001 - each figure then reports it (no matplotlib ...)
            pass
        lock = threading.Lock()
        with ProcessPoolExecutor(n, mp_context=get_context("fork"), initializer=_worker_start,
                                 initargs=(conn,)) as pool:
            pool.submit(os.getpid)  # the workers forked now, not when the data comes
            while (job := _next_job(conn)) is not None:
                key, fn, args = job
                pool.submit(fn, *args).add_done_callback(
                    lambda f, key=key: _reply(conn, lock, key, f))
    except BaseException:  # noqa: BLE001 - the command sees the end of the replies
        code = 1
    finally:
        os._exit(code)


def _worker_start(conn) -> None:
    """In each worker: let go of the command's socket (the command sees its end when the server
    ends), and end with the server (else a server killed leaves its workers waiting)."""
    conn.close()
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _next_job(conn):
    try:
        return conn.recv()
    except (EOFError, OSError):  # the command ended
        return None


def _reply(conn, lock, key, future) -> None:
    error = future.exception()
    with lock:
        try:
            conn.send((key, error is None, future.result() if error is None else error))
        except (OSError, ValueError):
            pass  # the command is gone
        except Exception as exc:  # noqa: BLE001 - a result or an error that does not pickle
            what = "the figure's result" if error is None else f"{type(error).__name__}: {error}"
            try:
                conn.send((key, False, RuntimeError(f"{what} did not pickle ({exc})")))
            except (OSError, ValueError):
                pass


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
        self._fork_server = False
        if self.n and _can_fork_server():
            self._pool = _ForkedServer(self.n)
        elif self.n:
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
        if isinstance(self._pool, _ForkedServer):
            self._pool.close()
        elif self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            if self._fork_server:
                _stop_fork_server()
        self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
