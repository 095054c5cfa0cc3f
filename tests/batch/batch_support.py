"""Helpers of the batch tests: the short recycling run and comparisons of run reports."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mj_manipulator.batch import RunSpec

PAIR = str(Path(__file__).parents[1] / "data" / "recycling_pair.py")
BUILDER = "mj_manipulator.demos.franka_setup:build_franka_robot"
SEEDS = [0, 1, 2]


def pair_specs(seeds=SEEDS, **kwargs):
    """Kinematic two-can recycling runs on the Franka, one per seed."""
    return [
        RunSpec("franka", BUILDER, PAIR, "sort_all", seed, physics=False, **kwargs)
        for seed in seeds
    ]


def assert_same_run(a: dict, b: dict) -> None:
    """Two run reports describe the same run: verdicts, poses (1e-9), attempts, result."""
    assert a["seed"] == b["seed"]
    assert (a["placed"], a["total"], a["error"]) == (b["placed"], b["total"], b["error"])
    assert [(o["name"], o["verdict"], o["container"]) for o in a["objects"]] == [
        (o["name"], o["verdict"], o["container"]) for o in b["objects"]
    ]
    for oa, ob in zip(a["objects"], b["objects"], strict=True):
        np.testing.assert_allclose(oa["position"], ob["position"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(oa["quaternion"], ob["quaternion"], rtol=0, atol=1e-9)
    assert a["failures"] == b["failures"]
    assert a["result"] == b["result"]
    assert a["sim_time"] == pytest.approx(b["sim_time"], abs=1e-9)


def reports_by_seed(result) -> dict[int, dict]:
    """seed -> report of a BatchResult (every run must have finished)."""
    assert all(o.status == "ok" for o in result.outcomes), [o.error for o in result.outcomes]
    return {o.seed: o.report for o in result.outcomes}
