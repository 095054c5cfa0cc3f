"""The results table of a batch: ``runs.jsonl`` appended per run, ``runs.parquet`` at the end.

Each finished run is appended to ``runs.jsonl`` (flushed and synced at once, so a crash
of the parent loses nothing that finished) and kept in memory; :meth:`ResultTable.write_parquet`
writes every row to ``runs.parquet`` in one go (at the end of the batch and at Ctrl-C).
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

from mj_manipulator.batch.spec import RunOutcome

logger = logging.getLogger(__name__)

_OBJECT = [
    ("name", "string"),
    ("type", "string"),
    ("position", "list"),
    ("quaternion", "list"),
    ("verdict", "string"),
    ("container", "string"),
]
_FAILURE = ["primitive", "stage", "reason", "object", "arm"]


def _schema() -> Any:
    import pyarrow as pa

    vec = pa.list_(pa.float64())
    obj = pa.struct([(n, vec if t == "list" else pa.string()) for n, t in _OBJECT])
    fail = pa.struct([(n, pa.string()) for n in _FAILURE])
    return pa.schema(
        [
            ("seed", pa.int64()),
            ("status", pa.string()),
            ("success", pa.bool_()),
            ("error", pa.string()),
            ("worker", pa.string()),
            ("build_time", pa.float64()),
            ("robot", pa.string()),
            ("scenario", pa.string()),
            ("function", pa.string()),
            ("physics", pa.bool_()),
            ("report_seed", pa.int64()),
            ("wall_time", pa.float64()),
            ("sim_time", pa.float64()),
            ("placed", pa.int64()),
            ("total", pa.int64()),
            ("function_error", pa.string()),
            ("objects", pa.list_(obj)),
            ("failures", pa.list_(fail)),
            ("containers_json", pa.string()),
            ("result_json", pa.string()),
        ]
    )


def flat_row(row: dict[str, Any]) -> dict[str, Any]:
    """One ``runs.jsonl`` row flattened to the ``runs.parquet`` columns."""
    report = row.get("report") or {}
    return {
        "seed": row["seed"],
        "status": row["status"],
        "success": row["success"],
        "error": row.get("error"),
        "worker": row.get("worker"),
        "build_time": row.get("build_time"),
        "robot": report.get("robot"),
        "scenario": report.get("scenario"),
        "function": report.get("function"),
        "physics": report.get("physics"),
        "report_seed": report.get("seed"),
        "wall_time": report.get("wall_time"),
        "sim_time": report.get("sim_time"),
        "placed": report.get("placed"),
        "total": report.get("total"),
        "function_error": report.get("error"),
        "objects": [{n: o.get(n) for n, _ in _OBJECT} for o in report.get("objects", [])],
        "failures": [
            {n: None if f.get(n) is None else str(f.get(n)) for n in _FAILURE}
            for f in report.get("failures", [])
        ],
        "containers_json": json.dumps(report.get("containers", [])),
        "result_json": json.dumps(report.get("result")),
    }


class ResultTable:
    """Rows of finished runs, streamed to ``runs.jsonl`` and written to ``runs.parquet``."""

    def __init__(self, out_dir: str | Path) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.jsonl_path = self.out_dir / "runs.jsonl"
        self.parquet_path = self.out_dir / "runs.parquet"
        self.rows: list[dict[str, Any]] = []
        self._file = self.jsonl_path.open("a")

    def add(self, outcome: RunOutcome) -> dict[str, Any]:
        """Append one outcome's row to ``runs.jsonl`` (durably) and keep it."""
        row = outcome.to_row()
        self._file.write(json.dumps(row) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.rows.append(row)
        return row

    def write_parquet(self) -> Path | None:
        """Write every row (sorted by seed) to ``runs.parquet``; None without pyarrow."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            logger.warning("pyarrow is not installed; runs.parquet not written (runs.jsonl is)")
            return None
        rows = sorted((flat_row(r) for r in self.rows), key=lambda r: r["seed"])
        table = pa.Table.from_pylist(rows, schema=_schema())
        pq.write_table(table, self.parquet_path)
        return self.parquet_path

    def close(self) -> None:
        """Close ``runs.jsonl``."""
        if not self._file.closed:
            self._file.close()


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``runs.jsonl`` (a torn last line, from a crash mid-write, is skipped)."""
    rows = []
    for line in Path(path).read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            logger.warning("skipping a torn line in %s", path)
    return rows
