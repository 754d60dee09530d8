"""A study folder on disk: the results table and its part files, study.json, the lock; the
results read back.

Crash safety: each finished chunk of runs is written at once as ``DIR/parts/part-*.parquet``
(temporary name, then rename), and the parts are folded into ``DIR/results.parquet`` (again
renamed into place) every couple of seconds and at the end, after which the folded parts are
deleted.  A SIGKILL at any moment leaves every run whose result reached the study process in
``results.parquet`` or in a part file; :func:`read_results` merges both, and ``resume=True``
computes only the runs whose id (a hash of the parameter values) is missing.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import socket
import time
from pathlib import Path
from typing import Any, Sequence

from ...common.errors import ScarasimError
from .plan import Study, _canonical_json
from .study import StudyError

CONSOLIDATE_EVERY_S = 2.0  # how often the part files are folded into results.parquet
RESULTS_FILE = "results.parquet"
PARTS_DIR = "parts"
STUDY_RECORD = "study.json"
STUDY_COPY = "study.toml"  # the study file as given, beside its results
LOCK_FILE = ".lock"


def _pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise ScarasimError("sweeps write Parquet and need pyarrow: "
                            "pip install 'scarasim[sweep]'") from None
    return pyarrow


def results_schema(keys: Sequence[str], metrics: Sequence[str]):
    """The pyarrow schema of a study's results table, in column order."""
    pa = _pyarrow()
    fields = [pa.field("run_id", pa.string()), pa.field("index", pa.int64())]
    fields += [pa.field(k, pa.float64()) for k in keys]
    fields += [pa.field(m, pa.float64()) for m in metrics]
    fields += [pa.field("status", pa.string()), pa.field("error", pa.string()),
               pa.field("wall_time_s", pa.float64()), pa.field("computed_at", pa.float64()),
               pa.field("worker", pa.string())]
    return pa.schema(fields)


def _write_table(path: Path, rows: list[dict], schema) -> None:
    from ...common.fileio import atomic_path

    pa = _pyarrow()
    table = pa.Table.from_pylist(rows, schema=schema)
    with atomic_path(path) as tmp:
        pa.parquet.write_table(table, tmp)


def _part_files(out_dir: Path) -> list[Path]:
    parts = out_dir / PARTS_DIR
    return sorted(parts.glob("part-*.parquet")) if parts.is_dir() else []


RESUME_COMMAND = "`scarasim sweep STUDY.toml --out DIR --resume`"


class DamagedFileError(StudyError):
    """A Parquet file of a study folder cannot be read: truncated, damaged, or not a results
    table.  The message says how to recover: its runs are simply computed again."""

    def __init__(self, path: Path, reason: str):
        self.path, self.reason = path, reason
        way_out = (f"move it aside and run {RESUME_COMMAND}" if path.name == RESULTS_FILE
                   else f"move it aside ({RESUME_COMMAND} does it for you)")
        super().__init__(f"{path}: {reason}; {way_out}: the runs it held are computed again")


def _arrow_reason(exc: Exception) -> str:
    """pyarrow's complaint in short: without the path it repeats, its first sentence."""
    text = str(exc)
    if text.startswith("Could not open Parquet input source"):
        text = text.split("': ", 1)[-1]
    lines = text.splitlines() or [type(exc).__name__]
    return lines[0].split(". ")[0].rstrip(".")[:200]


def _read_rows(path: Path) -> list[dict]:
    """The rows of one results or part file; DamagedFileError if it is not a readable one
    (FileNotFoundError passes: a part folded away while being listed)."""
    pa = _pyarrow()
    try:
        table = pa.parquet.read_table(path)
        if not {"run_id", "index"} <= set(table.column_names):
            raise DamagedFileError(path, "not a results table of a study "
                                   "(no run_id, index columns)")
        return table.to_pylist()
    except FileNotFoundError:
        raise
    except (pa.ArrowException, OSError) as exc:
        raise DamagedFileError(path, "damaged or truncated Parquet file "
                               f"({_arrow_reason(exc)})") from None


def read_results(out_dir: str | os.PathLike) -> list[dict[str, Any]]:
    """Every recorded run of a study folder, one dict per run, in plan order.

    Reads ``results.parquet`` and the part files not yet folded into it (a study killed
    part-way), each run once.  Safe while a study is writing the folder.  A file that
    cannot be read raises :class:`DamagedFileError` naming it.
    """
    out_dir = Path(out_dir)
    for _attempt in range(20):  # a part can vanish between listing and reading: list again
        try:
            files = ([out_dir / RESULTS_FILE] if (out_dir / RESULTS_FILE).is_file() else [])
            files += _part_files(out_dir)
            rows: dict[str, dict] = {}
            for f in files:
                for row in _read_rows(f):
                    rows.setdefault(row["run_id"], row)
            return sorted(rows.values(), key=lambda r: r["index"])
        except FileNotFoundError:
            time.sleep(0.05)
    raise ScarasimError(f"{out_dir}: the results keep changing under the reader; try again")


class _ResultStore:
    """Rows of a study folder: part files as chunks finish, folded into results.parquet."""

    def __init__(self, out_dir: Path, schema, *, interval: float = CONSOLIDATE_EVERY_S):
        self.out_dir = out_dir
        self.schema = schema
        self.interval = interval
        self.rows: dict[str, dict] = {}
        self.unfolded: list[Path] = []
        self.session = f"{int(time.time() * 1000):x}-{os.getpid()}"
        self.seq = 0
        self.last_fold = time.monotonic()

    def load_existing(self) -> list[str]:
        """Take in the folder's recorded runs, each file read once; returns warnings (the part
        files set aside).  The folder is locked, so nothing changes it while it is read."""
        self._remove_temporaries()
        warnings = []
        names = set(self.schema.names)
        results = self.out_dir / RESULTS_FILE
        for path in ([results] if results.is_file() else []) + _part_files(self.out_dir):
            try:
                rows = _read_rows(path)
            except DamagedFileError as exc:
                if path == results:  # the folded runs of a whole study: not set aside
                    raise
                warnings.append(self._set_aside(path, exc.reason))
                continue
            for row in rows:
                self.rows.setdefault(row["run_id"], {k: row.get(k) for k in names})
        self.unfolded = _part_files(self.out_dir)
        return warnings

    def _remove_temporaries(self) -> None:
        # a writer killed mid-write leaves its temporary file (atomic_path's ".NAME.*"); the
        # folder is locked, so no writer of ours is alive to finish it
        parts = self.out_dir / PARTS_DIR
        stale = list(parts.glob(".part-*")) if parts.is_dir() else []
        for name in (RESULTS_FILE, STUDY_RECORD, STUDY_COPY):
            stale += self.out_dir.glob(f".{name}.*")
        for tmp in stale:
            tmp.unlink(missing_ok=True)

    @staticmethod
    def _set_aside(part: Path, reason: str) -> str:
        # a damaged part holds a few runs at most, which are computed again: rename it (kept
        # for a look, out of the part-*.parquet pattern) rather than stop the study
        aside = part.with_name(part.name + ".corrupt")
        part.replace(aside)
        return f"{part}: {reason}; set aside as {aside.name}: the runs it held are computed again"

    def add(self, rows: list[dict]) -> None:
        self.seq += 1
        part = self.out_dir / PARTS_DIR / f"part-{self.session}-{self.seq:05d}.parquet"
        _write_table(part, rows, self.schema)
        self.unfolded.append(part)
        for row in rows:
            self.rows.setdefault(row["run_id"], row)
        if time.monotonic() - self.last_fold >= self.interval:
            self.fold()

    def fold(self) -> None:
        """Rewrite results.parquet with every row, then drop the parts it now holds."""
        ordered = sorted(self.rows.values(), key=lambda r: r["index"])
        _write_table(self.out_dir / RESULTS_FILE, ordered, self.schema)
        for part in self.unfolded:
            try:
                part.unlink()
            except FileNotFoundError:
                pass
        self.unfolded = []
        self.last_fold = time.monotonic()



def prepare_folder(study: Study, out_dir: Path, *, resume: bool) -> bool:
    """Check the folder against the study; True if it holds earlier runs of the same study.

    Without ``resume``, a folder that already holds a study is refused (nothing is
    overwritten); with it, the folder's study.json must describe the same study.
    """
    record_path = out_dir / STUDY_RECORD
    has_results = (out_dir / RESULTS_FILE).is_file() or bool(_part_files(out_dir))
    if not record_path.is_file():
        if has_results:
            raise StudyError(f"{out_dir} holds results without {STUDY_RECORD}; "
                             "choose another --out")
        return False
    if not resume:
        raise StudyError(f"{out_dir} already holds a study; pass --resume to continue it, or "
                         "choose another --out")
    try:
        old = json.loads(record_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise StudyError(f"{record_path}: unreadable ({exc}); choose another --out") from None
    if old.get("fingerprint") != study.fingerprint:
        new = study.record()
        differs = [k for k in ("robot_data", "scenario", "method", "samples", "seed",
                               "parameters", "metrics", "job_sha256")
                   if _canonical_json(old.get(k)) != _canonical_json(new.get(k))]
        raise StudyError(f"{out_dir} holds a different study ({old.get('name')!r}; differs in: "
                         f"{', '.join(differs) or 'its fingerprint'}); --resume continues the "
                         "same study only: choose another --out")
    return True



@contextlib.contextmanager
def folder_lock(out_dir: Path):
    """Hold an exclusive lock on a study folder (``DIR/.lock``, flock): a second study on the
    same folder is refused.  The kernel drops the lock when the process ends, however."""
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    with open(out_dir / LOCK_FILE, "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            raise StudyError(f"{out_dir} is in use by another scarasim sweep ({holder}); "
                             "wait for it to finish, or choose another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {socket.gethostname()}")
        fh.flush()
        try:
            yield
        finally:
            fh.seek(0)
            fh.truncate()
            fcntl.flock(fh, fcntl.LOCK_UN)



def read_study_record(out_dir: str | os.PathLike) -> dict[str, Any]:
    """The study.json of a study folder (parameters, metrics, scenario ...)."""
    path = Path(out_dir) / STUDY_RECORD
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StudyError(f"{out_dir}: not a study folder (no {STUDY_RECORD}); make one with "
                         "`scarasim sweep STUDY.toml --out DIR`") from None
    except (OSError, ValueError) as exc:
        raise StudyError(f"{path}: unreadable: {exc}") from None


def pareto_front(a: Sequence[float], b: Sequence[float]) -> list[int]:
    """Indices of the points not dominated when both coordinates are minimized, sorted by a.

    A point is dominated if another is no worse in both and better in one.  NaNs are ignored.

    >>> pareto_front([1, 2, 3, 2, 4], [5, 3, 4, 1, 0])
    [0, 3, 4]
    """
    pts = [(float(x), float(y), i) for i, (x, y) in enumerate(zip(a, b))
           if math.isfinite(float(x)) and math.isfinite(float(y))]
    pts.sort()
    front, best_y = [], math.inf
    for x, y, i in pts:
        if y < best_y:
            front.append(i)
            best_y = y
    return front

