"""Batch rollouts and batch planning on local processes or a Ray cluster.

- :class:`RunSpec` / :class:`RunOutcome`: one run and what came back (:mod:`.spec`);
- :func:`execute_run`: the worker, reusing one built robot per process (:mod:`.worker`);
- backends: :class:`SerialBackend`, :class:`ExecutorBackend` (any Executor),
  :class:`ProcessPoolBackend` (spawn pool that survives dead and hung workers),
  :class:`RayBackend` (actors on a local Ray or a cluster; optional ``ray`` extra);
- :func:`run_batch`: results table (:mod:`.table`), summary (:mod:`.summary`), progress,
  and one dataset assembled from every worker's episodes (:mod:`.runner`);
- :func:`plan_batch`: many planning problems in parallel (:mod:`.planning`).

``python -m mj_manipulator batch ...`` is the command line (:mod:`.cli`).
"""

from __future__ import annotations

from mj_manipulator.batch.backend_choice import make_backend
from mj_manipulator.batch.backends import (
    Backend,
    ExecutorBackend,
    SerialBackend,
    TaskResult,
)
from mj_manipulator.batch.planning import PlanOutcome, PlanProblem, PlanWorld, plan_batch
from mj_manipulator.batch.process_pool import ProcessPoolBackend
from mj_manipulator.batch.runner import BatchResult, DatasetSettings, run_batch
from mj_manipulator.batch.spec import RecordSettings, RunOutcome, RunSpec, parse_seeds
from mj_manipulator.batch.summary import summarize, wilson_interval
from mj_manipulator.batch.worker import execute_run

__all__ = [
    "Backend",
    "BatchResult",
    "DatasetSettings",
    "ExecutorBackend",
    "PlanOutcome",
    "PlanProblem",
    "PlanWorld",
    "ProcessPoolBackend",
    "RecordSettings",
    "RunOutcome",
    "RunSpec",
    "SerialBackend",
    "TaskResult",
    "execute_run",
    "make_backend",
    "parse_seeds",
    "plan_batch",
    "run_batch",
    "summarize",
    "wilson_interval",
]
