"""Design studies: the closed loop run many times over robot-file values, locally or on Dask.

:func:`load_study` reads a study file (the robot, the scenario, the parameters to vary and the
metrics to collect) and validates all of it before any run, naming the file, the key, the value
and what is allowed.  :func:`run_study` computes the runs on a local process pool or an
existing Dask scheduler and streams one row per run (the varied values, the metrics,
``status`` "ok" or "failed" and the ``error`` text) to ``DIR/results.parquet``;
:func:`read_results` reads them back, also from a study killed part-way (a damaged file is
named, with the way out; ``resume`` sets a damaged part file aside and computes its runs again).

The modules: ``study`` (the study file and its checks), ``plan`` (the validated study and its
runs), ``run`` (one run: the scenario simulated on a robot variant), ``execute`` (running the
runs in-process, on local processes or on Dask), ``batched`` (a chunk of runs, those sharing a
reference integrated together by the batch's compiled loop), ``store`` (the study folder on disk, crash
safe), ``variants`` (the planned robot variants checked against the robot file before any run)
and ``progress`` (the progress line).
"""

from __future__ import annotations

from .execute import SweepOutcome, auto_workers, local_workers, run_study
from .plan import Parameter, Study, default_chunk_size, plan_runs, planned_count, run_id
from .progress import Progress
from .batched import MIN_BATCH, batchable, run_chunk
from .run import (Outcome, Run, RunSetup, Scenario, metric_value, run_one,
                  scenario_reference, simulate_scenario)
from .store import (LOCK_FILE, PARTS_DIR, RESULTS_FILE, STUDY_RECORD, DamagedFileError,
                    folder_lock,
                    pareto_front, prepare_folder, read_results, read_study_record,
                    results_schema)
from .study import (DEFAULT_METRICS, MAX_RUNS, METHODS, PARAMETER_KEYS, RUN_COLUMNS, SCALES,
                    SCENARIO_KEYS, SCENARIO_KINDS, STUDY_KEYS, STUDY_TABLES, StudyError,
                    check_robot_key, expand_metric, load_study, study_from_dict)
from .variants import VariantCheck, check_variants

__all__ = [
    "load_study", "study_from_dict", "check_robot_key", "expand_metric", "StudyError",
    "check_variants", "VariantCheck",
    "METHODS", "SCALES", "SCENARIO_KINDS", "STUDY_TABLES", "STUDY_KEYS", "PARAMETER_KEYS",
    "SCENARIO_KEYS", "DEFAULT_METRICS", "RUN_COLUMNS", "MAX_RUNS",
    "Parameter", "Study", "run_id", "planned_count", "plan_runs", "default_chunk_size",
    "Scenario", "Run", "RunSetup", "Outcome", "scenario_reference", "simulate_scenario",
    "metric_value", "run_one", "run_chunk", "batchable", "MIN_BATCH",
    "run_study", "SweepOutcome", "auto_workers", "local_workers", "Progress",
    "read_results", "read_study_record", "results_schema", "prepare_folder", "folder_lock",
    "pareto_front", "DamagedFileError", "RESULTS_FILE", "PARTS_DIR", "STUDY_RECORD", "LOCK_FILE",
]
