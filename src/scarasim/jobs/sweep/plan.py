"""A validated study and the runs it plans: grid, list or random values, each run named by a
hash of its values (:func:`run_id`), and the chunks of runs sent to the workers."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Mapping, Sequence

from .run import Run, RunSetup, Scenario


@dataclass(frozen=True)
class Parameter:
    """One varied robot-file value: explicit ``values``, or a ``low``..``high`` range sampled
    with ``num`` points (grid) or at random (random), on a linear or log scale."""

    key: str
    values: tuple[float, ...] | None = None
    low: float | None = None
    high: float | None = None
    num: int | None = None
    scale: str = "linear"


@dataclass(frozen=True)
class Study:
    """A validated study file.  ``metrics`` are expanded (``peak_current_a`` becomes
    ``peak_current_a.1`` .. ``.3``)."""

    path: str
    name: str
    description: str
    robot: Any
    robot_ref: str
    scenario: Scenario
    parameters: tuple[Parameter, ...]
    metrics: tuple[str, ...]
    method: str = "grid"
    samples: int | None = None
    seed: int = 0
    text: str = field(default="", repr=False)
    job: Any = field(default=None, repr=False)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(p.key for p in self.parameters)

    @property
    def setup(self) -> RunSetup:
        return RunSetup(robot=self.robot, scenario=self.scenario, metrics=self.metrics,
                        job=self.job)

    def record(self) -> dict[str, Any]:
        """A JSON-ready description of everything that decides the results (study.json)."""
        rec = {
            "name": self.name, "description": self.description, "study_file": self.path,
            "robot": self.robot_ref, "robot_data": self.robot.to_dict(),
            "scenario": asdict(self.scenario), "method": self.method, "samples": self.samples,
            "seed": self.seed, "parameters": [asdict(p) for p in self.parameters],
            "metrics": list(self.metrics),
        }
        if self.scenario.kind == "drilling" and self.scenario.job_path:
            with open(self.scenario.job_path, "rb") as fh:
                rec["job_sha256"] = hashlib.sha256(fh.read()).hexdigest()
        return rec

    @property
    def fingerprint(self) -> str:
        rec = self.record()
        rec.pop("study_file")
        rec.pop("description")
        return hashlib.sha256(_canonical_json(rec).encode()).hexdigest()[:16]


def _canonical_json(value) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def run_id(values: Mapping[str, float]) -> str:
    """Stable id of a run: a hash of its parameter values (order of the keys ignored).

    >>> run_id({"controller.kp.1": 600, "drives.1.gear_ratio": 90.0})
    '72c613a7bc80fa52'
    >>> run_id({"drives.1.gear_ratio": 90, "controller.kp.1": 600.0})
    '72c613a7bc80fa52'
    """
    canon = _canonical_json(sorted((k, repr(float(v))) for k, v in values.items()))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


def planned_count(study: Study) -> int:
    """Number of runs the study plans."""
    if study.method == "random":
        return int(study.samples)
    if study.method == "list":
        return len(study.parameters[0].values)
    return math.prod(len(p.values) for p in study.parameters)


def plan_runs(study: Study) -> list[Run]:
    """The runs of a study in plan order.  Grid: every combination, the last parameter
    varying fastest; list: run i takes value i of every parameter; random: ``samples``
    uniform draws (log-uniform on scale 'log') from numpy's generator seeded with ``seed``.
    Runs with identical values (possible with 'list') are planned once."""
    keys = study.keys
    if study.method == "grid":
        rows: Iterable[Sequence[float]] = itertools.product(*(p.values for p in study.parameters))
    elif study.method == "list":
        rows = zip(*(p.values for p in study.parameters))
    else:
        import numpy as np

        u = np.random.default_rng(study.seed).uniform(size=(study.samples, len(keys)))
        cols = []
        for j, p in enumerate(study.parameters):
            if p.scale == "log":
                cols.append(np.exp(math.log(p.low) + u[:, j] * math.log(p.high / p.low)))
            else:
                cols.append(p.low + u[:, j] * (p.high - p.low))
        rows = [tuple(float(c[i]) for c in cols) for i in range(study.samples)]
    runs, seen = [], set()
    for row in rows:
        values = dict(zip(keys, (float(v) for v in row)))
        rid = run_id(values)
        if rid in seen:
            continue
        seen.add(rid)
        runs.append(Run(index=len(runs), run_id=rid, values=tuple(values.items())))
    return runs


def _chunks(runs: Sequence[Run], size: int) -> list[list[Run]]:
    return [list(runs[i:i + size]) for i in range(0, len(runs), size)]


def default_chunk_size(n_runs: int, workers: int) -> int:
    """Runs per task: about four tasks per worker (to balance the load), at most 8 runs (so
    that a killed study loses little work in flight).

    >>> default_chunk_size(100, 2), default_chunk_size(5, 4), default_chunk_size(10_000, 8)
    (8, 1, 8)
    """
    return max(1, min(8, math.ceil(n_runs / max(1, 4 * workers))))



#: Most runs in a task of a batched study: a task of paper-3 runs takes about 0.3 s of a
#: core, so the progress line moves often and a killed study loses little in flight.
BATCH_CHUNK = 64


def batch_chunk_size(n_runs: int, workers: int) -> int:
    """Runs per task of a study whose runs go through the batch (batched.py): about four tasks
    per worker, at least :data:`~scarasim.jobs.sweep.batched.MIN_BATCH` (a smaller batch
    runs one by one), at most :data:`BATCH_CHUNK`.

    >>> batch_chunk_size(1000, 2), batch_chunk_size(100, 2), batch_chunk_size(20, 4)
    (64, 13, 8)
    """
    from .batched import MIN_BATCH

    return max(MIN_BATCH, min(BATCH_CHUNK, math.ceil(n_runs / max(1, 4 * workers))))
