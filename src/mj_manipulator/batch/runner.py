"""Run a batch: send RunSpecs to a backend, stream results to the table, assemble the dataset.

:func:`run_batch` writes into ``out_dir``: ``runs.jsonl`` (a row as each run finishes),
``runs.parquet`` and ``summary.json`` (at the end, and at Ctrl-C with what finished).
With a :class:`DatasetSettings`, workers record each run as an episode and send it back;
the parent writes one dataset from all of them, in the order of the specs (so the same
seeds give the same dataset whatever the number of workers).
"""

from __future__ import annotations

import contextlib
import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from mj_manipulator.batch.backends import TaskResult
from mj_manipulator.batch.progress import BatchProgress
from mj_manipulator.batch.spec import RecordSettings, RunOutcome, RunSpec, failed_outcome
from mj_manipulator.batch.summary import summarize
from mj_manipulator.batch.table import ResultTable
from mj_manipulator.batch.worker import execute_run

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class DatasetSettings:
    """Record every run and write one dataset: where, in which format, every k-th tick."""

    path: Path
    format: str = "lerobot"
    every: int = 1
    successes_only: bool = False


@dataclass
class BatchResult:
    """What a batch produced: outcomes (in spec order), its summary and where it wrote."""

    outcomes: list[RunOutcome]
    summary: dict[str, Any]
    out_dir: Path
    interrupted: bool = False
    dataset_path: Path | None = None
    episodes_written: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


class _DatasetAssembler:
    """Writes episodes in spec order as they arrive (a small reorder buffer)."""

    def __init__(self, settings: DatasetSettings, count: int, robot_type: str | None) -> None:
        self.settings = settings
        self.count = count
        self.robot_type = robot_type
        self.ready: dict[int, Any] = {}
        self.next = 0
        self.writer: Any = None
        self.written = 0

    def add(self, index: int, outcome: RunOutcome) -> None:
        episode = outcome.episode
        if episode is not None and self.settings.successes_only and not outcome.success:
            episode = None
        self.ready[index] = episode
        outcome.episode = None  # the dataset holds it now
        while self.next in self.ready:
            self._write(self.ready.pop(self.next))
            self.next += 1

    def _write(self, episode: Any) -> None:
        if episode is None:
            return
        if self.writer is None:
            from mj_manipulator.datasets import open_writer

            dt = float(episode.metadata.get("frame_dt") or 0.0)
            fps = round(1.0 / dt, 6) if dt > 0 else 0.0
            fps_value: float = int(fps) if float(fps).is_integer() else fps
            self.writer = open_writer(
                self.settings.path, self.settings.format, fps=fps_value, robot_type=self.robot_type
            )
        self.writer.add_episode(episode)
        self.written += 1

    def close(self) -> None:
        for index in sorted(self.ready):  # interrupted: write what arrived, in order
            self._write(self.ready.pop(index))
        if self.writer is not None:
            self.writer.close()


def _outcome_of(result: TaskResult, spec: RunSpec) -> RunOutcome:
    if result.ok and isinstance(result.value, RunOutcome):
        return result.value
    status = result.failure or "error"
    message = result.message or f"worker returned {type(result.value).__name__}"
    return failed_outcome(spec.seed, status, message, result.worker)


def run_batch(
    specs: Sequence[RunSpec],
    backend: Any,
    out_dir: str | Path,
    *,
    dataset: DatasetSettings | None = None,
    progress: bool = True,
) -> BatchResult:
    """Run every spec on ``backend``; returns when all finished or at Ctrl-C (``interrupted``)."""
    specs = list(specs)
    if dataset is not None:
        record = RecordSettings(every=dataset.every)
        specs = [replace(s, record=record) for s in specs]
    timeouts = [s.timeout for s in specs if s.timeout is not None]
    table = ResultTable(out_dir)
    bar = BatchProgress(len(specs), enabled=progress)
    robot_type = specs[0].robot if specs else None
    assembler = None if dataset is None else _DatasetAssembler(dataset, len(specs), robot_type)
    outcomes: dict[int, RunOutcome] = {}
    interrupted = False
    results = backend.run(execute_run, specs, timeout=max(timeouts) if timeouts else None)
    try:
        with contextlib.closing(results):
            for result in results:
                outcome = _outcome_of(result, specs[result.index])
                outcomes[result.index] = outcome
                table.add(outcome)
                bar.update(outcome)
                if assembler is not None:
                    assembler.add(result.index, outcome)
    except KeyboardInterrupt:
        interrupted = True
        logger.warning("interrupted: keeping the %d runs that finished", len(outcomes))
    finally:
        bar.close()
        table.close()
    table.write_parquet()
    ordered = [outcomes[i] for i in sorted(outcomes)]
    summary = summarize(ordered, requested=len(specs))
    summary["interrupted"] = interrupted
    if assembler is not None:
        assembler.close()
        summary["episodes_written"] = assembler.written
    (Path(out_dir) / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return BatchResult(
        outcomes=ordered,
        summary=summary,
        out_dir=Path(out_dir),
        interrupted=interrupted,
        dataset_path=None if dataset is None else dataset.path,
        episodes_written=0 if assembler is None else assembler.written,
    )
