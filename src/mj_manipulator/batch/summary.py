"""Summary statistics of a batch: success rate with its Wilson interval, times, failure reasons."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from typing import Any

from mj_manipulator.batch.spec import STATUS_OK, RunOutcome


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); (0, 1) for no trials."""
    if trials <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be in [0, {trials}], got {successes}")
    p = successes / trials
    denom = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _median(values: list[float]) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    mid = len(ordered) // 2
    return ordered[mid] if len(ordered) % 2 else (ordered[mid - 1] + ordered[mid]) / 2


def summarize(outcomes: Iterable[RunOutcome], *, requested: int | None = None) -> dict[str, Any]:
    """The batch summary written to ``summary.json``.

    A run succeeds when it finished cleanly and every object ended in a container.
    ``failure_reasons`` counts every failed primitive attempt's reason plus one entry per
    run that did not finish (``timeout``, ``crashed``, ``error``) or whose function raised.
    """
    outcomes = list(outcomes)
    n = len(outcomes)
    wins = sum(o.success for o in outcomes)
    lo, hi = wilson_interval(wins, n)
    statuses = Counter(o.status for o in outcomes)
    reasons: Counter[str] = Counter()
    verdicts: Counter[str] = Counter()
    wall, sim, objects, placed, per_object = 0.0, 0.0, 0, 0, []
    for o in outcomes:
        if o.status != STATUS_OK or o.report is None:
            reasons[f"run {o.status}: {(o.error or '').splitlines()[0] if o.error else ''}"] += 1
            continue
        r = o.report
        if r.get("error"):
            reasons[f"function raised: {r['error'].splitlines()[0]}"] += 1
        for f in r.get("failures", []):
            reasons[f"{f.get('primitive')} [{f.get('stage')}]: {f.get('reason')}"] += 1
        for obj in r.get("objects", []):
            verdicts[obj.get("verdict")] += 1
        wall += r.get("wall_time", 0.0)
        sim += r.get("sim_time", 0.0)
        objects += r.get("total", 0)
        placed += r.get("placed", 0)
        if r.get("total"):
            per_object.append(r["wall_time"] / r["total"])
    return {
        "runs": n,
        "requested": n if requested is None else requested,
        "succeeded": wins,
        "success_rate": wins / n if n else None,
        "success_rate_ci95": [lo, hi],
        "statuses": dict(statuses),
        "objects": objects,
        "objects_placed": placed,
        "object_verdicts": dict(verdicts),
        "wall_time_per_object": wall / objects if objects else None,
        "median_wall_time_per_object": _median(per_object),
        "sim_time_per_object": sim / objects if objects else None,
        "failure_reasons": dict(reasons.most_common()),
        "failed_seeds": sorted(o.seed for o in outcomes if not o.success),
    }
