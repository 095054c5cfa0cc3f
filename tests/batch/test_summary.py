"""Batch summary statistics: the Wilson interval, success, times and counted failure reasons."""

from __future__ import annotations

import pytest

from mj_manipulator.batch import summary as batch_summary
from mj_manipulator.batch.spec import RunOutcome, failed_outcome, parse_seeds


def _report(placed: int, total: int, wall: float, failures=(), error=None) -> dict:
    objects = [{"verdict": "in_container"}] * placed + [{"verdict": "on_worktop"}] * (
        total - placed
    )
    return {
        "placed": placed,
        "total": total,
        "wall_time": wall,
        "sim_time": 2 * wall,
        "objects": objects,
        "failures": list(failures),
        "error": error,
    }


@pytest.mark.parametrize(
    ("successes", "trials", "expected"),
    [
        (8, 10, (0.4902, 0.9433)),  # textbook values of the Wilson score interval
        (0, 10, (0.0, 0.2775)),
        (10, 10, (0.7225, 1.0)),
        (50, 100, (0.4038, 0.5962)),
    ],
)
def test_the_wilson_interval_has_its_textbook_values(successes, trials, expected):
    lo, hi = batch_summary.wilson_interval(successes, trials)
    assert (lo, hi) == pytest.approx(expected, abs=1e-4)


def test_the_wilson_interval_of_no_trials_is_everything_and_bad_counts_are_refused():
    assert batch_summary.wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        batch_summary.wilson_interval(3, 2)


def test_the_summary_counts_successes_times_and_failure_reasons():
    grasp_failure = {"primitive": "pickup", "stage": "plan", "reason": "no path"}
    outcomes = [
        RunOutcome(0, "ok", report=_report(2, 2, 4.0)),
        RunOutcome(1, "ok", report=_report(1, 2, 6.0, failures=[grasp_failure] * 2)),
        RunOutcome(2, "ok", report=_report(2, 2, 2.0, error="ValueError: bad")),
        failed_outcome(3, "crashed", "worker died (killed by SIGSEGV)"),
        failed_outcome(4, "timeout", "run exceeded its 5 s timeout"),
    ]
    s = batch_summary.summarize(outcomes, requested=6)
    assert (s["runs"], s["requested"], s["succeeded"]) == (5, 6, 1)
    assert s["success_rate"] == pytest.approx(0.2)
    assert s["success_rate_ci95"] == pytest.approx(list(batch_summary.wilson_interval(1, 5)))
    assert s["statuses"] == {"ok": 3, "crashed": 1, "timeout": 1}
    assert (s["objects"], s["objects_placed"]) == (6, 5)
    assert s["object_verdicts"] == {"in_container": 5, "on_worktop": 1}
    assert s["wall_time_per_object"] == pytest.approx(12.0 / 6)
    assert s["median_wall_time_per_object"] == pytest.approx(2.0)
    assert s["failure_reasons"]["pickup [plan]: no path"] == 2
    assert s["failure_reasons"]["function raised: ValueError: bad"] == 1
    assert s["failure_reasons"]["run crashed: worker died (killed by SIGSEGV)"] == 1
    assert s["failed_seeds"] == [1, 2, 3, 4]


def test_seed_lists_are_read_and_bad_ones_refused():
    assert parse_seeds("0:3,7") == [0, 1, 2, 7]
    for bad in ("5:1", "1,1", "-2", "a", ""):
        with pytest.raises(ValueError):
            parse_seeds(bad)
