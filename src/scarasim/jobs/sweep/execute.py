"""Running a study's runs: in-process, on a local process pool or on an existing Dask
scheduler, with the results streamed to the study folder as they arrive."""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ...common.errors import InputError, ScarasimError
from .batched import mostly_batched, run_chunk
from .plan import (Study, _chunks, batch_chunk_size, default_chunk_size, plan_runs,
                   planned_count)
from .progress import Progress
from .run import RunSetup
from .store import (STUDY_COPY, STUDY_RECORD, _ResultStore, folder_lock, prepare_folder,
                    results_schema)

DASK_CONNECT_TIMEOUT_S = 10.0  # give up on an unreachable scheduler after this long
WORKER_START_S = 1.5  # a spawned worker's start: imports and the kernels from numba's cache
AUTO_PROBE_RUNS = 2  # runs timed in-process before deciding how many processes to start


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent_pid:  # the study process died (e.g. SIGKILL): stop too
            os._exit(0)


def _worker_init(parent_pid: int) -> None:
    import signal

    # one thread per worker process: the processes are the parallelism (set before the
    # compiled kernels load, whose parallel parts would otherwise start a thread per core)
    for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                 "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the study process's to handle
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def auto_workers(n_runs: int, seconds_per_run: float, cores: int) -> int:
    """Local processes worth starting for ``n_runs`` more runs: 1 (in-process) unless the
    serial time exceeds twice :data:`WORKER_START_S`; else as many as save time, up to the
    cores.  With p processes the runs take about WORKER_START_S + n t / p.

    >>> auto_workers(35, 0.017, 2), auto_workers(400, 0.017, 2), auto_workers(30, 0.34, 8)
    (1, 2, 8)
    """
    serial = n_runs * seconds_per_run
    if serial <= 2.0 * WORKER_START_S or cores <= 1:
        return 1
    # p minimizing START + serial / p over 2..cores, and only if it beats the serial run
    best = min(range(2, cores + 1), key=lambda p: WORKER_START_S * (1 + 0.1 * p) + serial / p)
    return best if WORKER_START_S * (1 + 0.1 * best) + serial / best < serial else 1


def local_workers() -> int:
    """Cores this process may use."""
    from ...common.machine import usable_cores

    return usable_cores()


def _execute_local(chunks, setup: RunSetup, workers: int,
                   on_rows: Callable[[list[dict]], None]) -> list[str]:
    workers = min(workers, len(chunks))
    if workers <= 1:
        for chunk in chunks:
            on_rows(run_chunk(chunk, setup))
        return []
    import concurrent.futures as cf
    import multiprocessing

    # spawn, not fork: the study process has loaded numba (whose parallel kernels use OpenMP,
    # which does not survive a fork); a fresh worker loads the kernels from numba's disk cache
    ctx = multiprocessing.get_context("spawn")
    lost: list[str] = []
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                                initargs=(os.getpid(),)) as pool:
        futures = {pool.submit(run_chunk, chunk, setup): chunk for chunk in chunks}
        try:
            for fut in cf.as_completed(futures):
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001 - a dead worker: report, go on
                    lost.append(f"{len(futures[fut])} runs: {type(exc).__name__}: {exc}")
                    continue
                on_rows(rows)
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
    return lost


def _dask_client(address: str):
    """A distributed.Client connected to an existing scheduler (one-line error if not)."""
    try:
        from distributed import Client
    except ImportError:
        raise ScarasimError("--dask needs dask.distributed: pip install 'scarasim[sweep]'") \
            from None
    try:
        return Client(address, timeout=f"{DASK_CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ScarasimError(f"cannot reach the Dask scheduler at {address}: "
                            f"{type(exc).__name__}: {exc}") from None


def _dask_task(chunk, setup: RunSetup) -> list[dict]:
    """A chunk on a Dask worker, on one core: the worker's task slots (and its fellow workers)
    are the parallelism, as local worker processes run with one numba thread."""
    try:
        import numba
    except ImportError:  # pragma: no cover - NUMBA_DISABLE_JIT runs
        return run_chunk(chunk, setup)
    before = numba.get_num_threads()
    numba.set_num_threads(1)  # this thread's parallel loops only
    try:
        return run_chunk(chunk, setup)
    finally:
        numba.set_num_threads(before)


def _execute_dask(chunks, setup: RunSetup, client,
                  on_rows: Callable[[list[dict]], None]) -> list[str]:
    from distributed import as_completed

    lost: list[str] = []
    shared = client.scatter(setup, broadcast=True)
    futures = client.map(_dask_task, chunks, setup=shared, pure=False)
    sizes = {f.key: len(c) for f, c in zip(futures, chunks)}
    try:
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker-side failure
                lost.append(f"{sizes[fut.key]} runs: {type(exc).__name__}: {exc}")
                continue
            on_rows(rows)
    except BaseException:
        client.cancel(futures)
        raise
    return lost



@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_study` did: planned runs, runs found from before, runs computed now,
    failed runs (all of them), chunks lost to dead workers, the results rows, warnings
    (damaged part files set aside)."""

    planned: int
    reused: int
    computed: int
    failed: int
    lost: tuple[str, ...]
    seconds: float
    where: str
    rows: tuple[dict, ...] = field(repr=False, default=())
    warnings: tuple[str, ...] = ()


def run_study(study: Study, out_dir: str | os.PathLike, *, workers: int | None = None,
              dask_address: str | None = None, resume: bool = False,
              chunk_size: int | None = None, progress: bool = True,
              stream=None) -> SweepOutcome:
    """Compute the study's runs and stream them to ``out_dir/results.parquet``.

    Parameters
    ----------
    study : from :func:`scarasim.jobs.sweep.study.load_study`
    out_dir : the study folder (created); it also gets study.json and a copy of the study file
    workers : local processes (1 runs in-process; default: in-process for a study whose runs
        go through the batch (batched.py), whose compiled loop uses every core; else the first
        runs are timed in-process, then :func:`auto_workers` decides, up to every core this
        process may use)
    dask_address : ``tcp://host:port`` of an existing Dask scheduler instead of local processes
        (its workers must have scarasim installed)
    resume : continue a study folder, computing only the runs it lacks
    chunk_size : runs per task (default :func:`scarasim.jobs.sweep.plan.batch_chunk_size` for
        a batched study, else :func:`scarasim.jobs.sweep.plan.default_chunk_size`)

    Returns
    -------
    SweepOutcome.  A failing run is a row with status "failed"; it never stops the study.

    Notes
    -----
    Local workers are started with multiprocessing's "spawn" (the compiled kernels' OpenMP
    does not survive a fork), so a script calling this with ``workers > 1`` needs the usual
    ``if __name__ == "__main__":`` guard.  Runs in flight when the process is killed are lost
    (at most one chunk per worker) and computed again by ``resume``.
    """
    out_dir = Path(out_dir)
    if workers is not None:
        workers = int(workers)
        if workers < 1:
            raise InputError(f"workers must be >= 1; got {workers}")
    if chunk_size is not None and chunk_size < 1:
        raise InputError(f"chunk size must be >= 1; got {chunk_size}")
    with folder_lock(out_dir):
        had = prepare_folder(study, out_dir, resume=resume)
        # connect before writing anything: a wrong address leaves the folder as it was
        client = _dask_client(dask_address) if dask_address else None
        try:
            return _run_study(study, out_dir, had, client, dask_address, workers, chunk_size,
                              progress, stream)
        finally:
            if client is not None:
                client.close()


def _run_study(study: Study, out_dir: Path, had: bool, client, dask_address, workers,
               chunk_size, progress, stream) -> SweepOutcome:
    from ...common.fileio import write_text

    schema = results_schema(study.keys, study.metrics)
    store = _ResultStore(out_dir, schema)
    warnings = store.load_existing() if had else []
    if store.unfolded:  # a killed study's parts: fold them now
        store.fold()
    rec = study.record()
    rec["fingerprint"] = study.fingerprint
    rec["planned_runs"] = planned_count(study)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text(out_dir / STUDY_RECORD, json.dumps(rec, indent=2, default=str) + "\n")
    if study.text:
        write_text(out_dir / STUDY_COPY, study.text)

    runs = plan_runs(study)
    todo = [r for r in runs if r.run_id not in store.rows]
    reused = len(runs) - len(todo)
    if client is not None:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    else:
        n_workers = local_workers() if workers is None else workers
    batched = mostly_batched(study.setup, todo)
    if batched and client is None and workers is None:
        n_workers = 1  # the batch's compiled loop and path pass already use every core
    size = chunk_size or (batch_chunk_size if batched else default_chunk_size)(len(todo),
                                                                               n_workers)
    bar = Progress(len(todo), stream=stream, enabled=progress and bool(todo))
    counts = {"computed": 0, "failed": 0}

    def on_rows(rows: list[dict]) -> None:
        store.add(rows)
        failed = sum(r["status"] != "ok" for r in rows)
        counts["computed"] += len(rows)
        counts["failed"] += failed
        bar.update(len(rows) - failed, failed)

    start = time.monotonic()
    try:
        if client is not None:
            lost = _execute_dask(_chunks(todo, size), study.setup, client, on_rows)
            where = f"Dask scheduler {dask_address}"
        else:
            note = ""
            if batched and workers is None:
                note = " (in-process: the batched runs use every core)"
            elif workers is None and n_workers > 1 and todo:
                # time a few runs here, then start processes only if they pay for themselves
                head, todo = todo[:AUTO_PROBE_RUNS], todo[AUTO_PROBE_RUNS:]
                clock = time.perf_counter()
                on_rows(run_chunk(head, study.setup))
                per_run = (time.perf_counter() - clock) / len(head)
                n_workers = auto_workers(len(todo), per_run, n_workers)
                if n_workers == 1:
                    note = (f" (in-process: {len(head) + len(todo)} runs of "
                            f"{per_run * 1e3:.2g} ms do not pay for starting processes)")
            chunks = _chunks(todo, size)
            n_workers = min(n_workers, max(1, len(chunks)))  # no idle processes to start
            lost = _execute_local(chunks, study.setup, n_workers, on_rows)
            where = f"{n_workers} local worker{'s' if n_workers > 1 else ''}{note}"
    finally:
        store.fold()  # everything received is in results.parquet, also on Ctrl-C
    rows = tuple(sorted(store.rows.values(), key=lambda r: r["index"]))
    return SweepOutcome(planned=len(runs), reused=reused, computed=counts["computed"],
                        failed=sum(r["status"] != "ok" for r in rows), lost=tuple(lost),
                        seconds=time.monotonic() - start, where=where, rows=rows,
                        warnings=tuple(warnings))
