"""What one batch run is (RunSpec) and what came back from it (RunOutcome)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from mj_manipulator.core import validation

#: Outcome statuses: the run finished (judged by its report), raised in the harness,
#: outlived its timeout, or took its worker process down with it.
STATUS_OK = "ok"
STATUS_ERROR = "error"
STATUS_TIMEOUT = "timeout"
STATUS_CRASHED = "crashed"
STATUSES = (STATUS_OK, STATUS_ERROR, STATUS_TIMEOUT, STATUS_CRASHED)


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"0:200"`` (start:stop, stop excluded), ``"3,7,9"``, or a mix ``"0:5,9"``."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"seeds must be like '0:200' or '3,7,9', got {text!r}")
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if ":" in part:
                start_text, stop_text = part.split(":", 1)
                start, stop = int(start_text), int(stop_text)
                if stop <= start:
                    raise ValueError(f"empty seed range {part!r}")
                seeds.extend(range(start, stop))
            else:
                seeds.append(int(part))
        except ValueError as exc:
            raise ValueError(f"seeds: cannot read {part!r} ({exc})") from exc
    if any(s < 0 for s in seeds):
        raise ValueError("seeds must be >= 0")
    if len(set(seeds)) != len(seeds):
        raise ValueError("seeds repeat; every run needs its own seed")
    return seeds


@dataclass(frozen=True)
class RecordSettings:
    """How a worker records each run as a dataset episode (see :mod:`mj_manipulator.datasets`)."""

    every: int = 1
    """Keep every k-th control tick."""
    task: str | None = None
    """Task text stored with each episode (default: ``"<scenario> <function>"``)."""

    def __post_init__(self) -> None:
        validation.integer(self.every, "every", minimum=1)


@dataclass(frozen=True)
class RunSpec:
    """One scenario run: robot, scenario, function, mode and seed (picklable, plain data).

    ``builder`` names the robot's build function as ``"package.module:function"``, called
    in the worker as ``function(scenario, seed=seed)`` (the CLI fills it in from the robot
    registry); ``robot`` is the name the report carries.
    """

    robot: str
    builder: str
    scenario: str
    function: str
    seed: int
    physics: bool = True
    timeout: float | None = None
    """Seconds the run itself may take (robot build excluded); None = no limit."""
    record: RecordSettings | None = None

    def __post_init__(self) -> None:
        validation.integer(self.seed, "seed", minimum=0)
        module, _, function = self.builder.partition(":")
        if not module or not function:
            raise ValueError(f"builder must be 'package.module:function', got {self.builder!r}")
        if self.timeout is not None:
            validation.positive(self.timeout, "timeout")
            if not math.isfinite(self.timeout):
                raise ValueError(f"timeout must be finite, got {self.timeout}")

    @property
    def build_key(self) -> tuple[str, str]:
        """Runs with the same key can share one built robot."""
        return (self.builder, self.scenario)


@dataclass
class RunOutcome:
    """What came back from one run: its status, its report (as a dict) and bookkeeping."""

    seed: int
    status: str
    report: dict[str, Any] | None = None
    error: str | None = None
    worker: str | None = None
    """Where it ran (``host:pid``)."""
    build_time: float = 0.0
    """Seconds spent building the robot for this run (0 when the worker reused one)."""
    episode: Any = None
    """The recorded :class:`~mj_manipulator.datasets.Episode`, when recording."""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when the run finished cleanly and every object ended in a container."""
        r = self.report
        return bool(
            self.status == STATUS_OK
            and r is not None
            and not r.get("error")
            and r.get("total", 0) > 0
            and r.get("placed") == r.get("total")
        )

    def to_row(self) -> dict[str, Any]:
        """The JSON-ready table row of this outcome (the episode is left out)."""
        return {
            "seed": self.seed,
            "status": self.status,
            "success": self.success,
            "error": self.error,
            "worker": self.worker,
            "build_time": self.build_time,
            "report": self.report,
            "extra": dict(self.extra),
        }


def failed_outcome(seed: int, status: str, error: str, worker: str | None = None) -> RunOutcome:
    """An outcome for a run that produced no report."""
    validation.choice(status, "status", STATUSES)
    return RunOutcome(seed=seed, status=status, error=error, worker=worker)
