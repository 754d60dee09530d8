"""A chunk of a study's runs, those that share a reference integrated together.

The runs of a paper or motion scenario whose variants follow the same joint reference (a swept
gain, gear ratio or mass leaves it as it is; an arm length changes a pose target's IK) go
through simulate_batch's compiled loop (``sim.batch.simulate_summaries``) in one call, and give
the numbers of their one-by-one runs bit for bit.  Everything else runs one by one through
``run_one``, which words each failure as before: a variant the robot file refuses, an
unreachable pose, a robot the compiled paper loop cannot run (plant options, a sampled
controller), a drilling job, a group too small to batch, and a batched variant that failed
(run again on its own, so that its row says when and where it stopped).
"""

from __future__ import annotations

import collections
import time
from typing import Any, Sequence

from ...common.errors import ScarasimError
from .run import Run, RunSetup, metric_value, result_row, run_one, scenario_reference

#: Fewer runs sharing a reference go one by one: a batch of a few saves little, and its
#: compiled kernels (integrate_batch, the parallel metrics) would load in the process too.
MIN_BATCH = 8


def batchable(setup: RunSetup) -> bool:
    """Whether the study's runs can go through the batched path (its variants may still fall
    back one by one)."""
    from ...sim import checks

    if setup.scenario.kind not in ("paper", "motion"):
        return False
    try:
        checks.paper_loop_only(setup.robot, "a batch")
    except ScarasimError:
        return False
    return True


def mostly_batched(setup: RunSetup, runs: Sequence[Run], sample: int = 32) -> bool:
    """Whether most of ``runs`` would go through the batch (so the study runs in-process): an
    evenly spaced sample of them is prepared and grouped by reference; a variant the batch
    refuses (a swept plant key) or whose reference no other sampled run shares (a swept arm
    length under pose targets) counts as one by one."""
    if len(runs) < MIN_BATCH or not batchable(setup):
        return False
    picked = list(runs[::max(1, len(runs) // sample)])[:sample]
    keys = []
    for run in picked:
        prepared = _prepare(setup, run)
        keys.append(None if prepared is None else _reference_key(prepared[1]))
    shared = sum(n for k, n in collections.Counter(keys).items() if k is not None and n >= 2)
    return 2 * shared >= len(picked)


def run_chunk(runs: Sequence[Run], setup: RunSetup) -> list[dict[str, Any]]:
    """Compute a chunk of runs (the unit of work sent to a process or a Dask worker): the
    rows of ``runs`` in their order, as :func:`run_one` gives them; those that share a
    reference integrated together."""
    if len(runs) < MIN_BATCH or not batchable(setup):
        return [run_one(setup, r) for r in runs]
    rows: dict[int, dict[str, Any]] = {}
    groups: dict[tuple, tuple[Any, list[tuple[Run, Any]]]] = {}
    for run in runs:
        prepared = _prepare(setup, run)
        if prepared is None:
            rows[run.index] = run_one(setup, run)
            continue
        robot, reference = prepared
        groups.setdefault(_reference_key(reference), (reference, []))[1].append((run, robot))
    for reference, members in groups.values():
        if len(members) < MIN_BATCH:
            rows.update((run.index, run_one(setup, run)) for run, _ in members)
        else:
            rows.update(_run_group(setup, reference, members))
    return [rows[r.index] for r in runs]


def _prepare(setup: RunSetup, run: Run):
    """(robot, reference) of a run the batch can take, or None (it runs one by one)."""
    from ...sim import checks

    try:
        robot = setup.robot.with_values(run.as_dict())
        robot.require_controller()
        checks.paper_loop_only(robot, "a batch")
        return robot, scenario_reference(robot, setup.scenario)
    except Exception:  # noqa: BLE001 - run_one records why (an unexpected error too)
        return None


def _reference_key(reference) -> tuple:
    """Equal for references that drive the loop identically."""
    return (reference.kind, float(reference.t_final), reference.breaks.tobytes(),
            reference.coefs.tobytes(), reference.q_start.tobytes())


def _run_group(setup: RunSetup, reference, members) -> dict[int, dict[str, Any]]:
    """Rows of the runs sharing ``reference``: one batch, its failures again one by one."""
    from ...sim.batch import TOOL_KEYS, simulate_summaries

    started, clock = time.time(), time.perf_counter()
    scenario = setup.scenario
    try:
        ok, summaries = simulate_summaries(
            [robot for _, robot in members], reference, dt_out=scenario.dt_out,
            rotor_coupling=scenario.rotor_coupling,
            tool_keys=[m for m in setup.metrics if m in TOOL_KEYS])
    except Exception:  # noqa: BLE001 - e.g. the step budget: each run says so on its own
        return {run.index: run_one(setup, run) for run, _ in members}
    share = (time.perf_counter() - clock) / len(members)
    rows = {}
    for (run, _), good, summary in zip(members, ok, summaries):
        metrics = _metrics_of(summary, setup.metrics) if good else None
        rows[run.index] = (run_one(setup, run) if metrics is None
                           else result_row(run, metrics, "ok", "", share, started))
    return rows


def _metrics_of(summary, names) -> dict[str, float] | None:
    """The metrics off a batched summary; None if it lacks one (simulate()'s summary has it:
    a metric added there and not to simulate_summaries)."""
    try:
        return {m: metric_value(summary, m) for m in names}
    except (KeyError, IndexError):
        return None
