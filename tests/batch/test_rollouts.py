"""Batch rollouts: the worker reuses its robot exactly, backends agree, results are written."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
from batch_support import SEEDS, assert_same_run, pair_specs, reports_by_seed

from mj_manipulator.batch import DatasetSettings, ProcessPoolBackend, execute_run, run_batch
from mj_manipulator.batch.table import read_rows
from mj_manipulator.batch.worker import forget_robot
from mj_manipulator.datasets import load_dataset


def test_a_reused_robot_runs_a_seed_exactly_as_a_fresh_one(serial_reference):
    reused = reports_by_seed(serial_reference)
    assert [o.build_time > 0 for o in serial_reference.outcomes] == [True, False, False]
    forget_robot()
    fresh = execute_run(pair_specs([SEEDS[-1]])[0])
    assert fresh.build_time > 0
    assert_same_run(reused[SEEDS[-1]], fresh.report)


def test_results_stream_to_jsonl_and_end_in_parquet_and_a_summary(serial_reference):
    out = serial_reference.out_dir
    rows = read_rows(out / "runs.jsonl")
    assert sorted(r["seed"] for r in rows) == SEEDS
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert [r["seed"] for r in table] == SEEDS
    for row in table:
        report = reports_by_seed(serial_reference)[row["seed"]]
        assert row["placed"] == report["placed"] and row["total"] == report["total"]
        assert [o["verdict"] for o in row["objects"]] == [o["verdict"] for o in report["objects"]]
        assert row["objects"][0]["position"] == report["objects"][0]["position"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == len(SEEDS) and summary["interrupted"] is False
    lo, hi = summary["success_rate_ci95"]
    assert 0 <= lo <= summary["success_rate"] <= hi <= 1
    assert summary["wall_time_per_object"] > 0
    assert summary["episodes_written"] == len(SEEDS)


def test_two_pool_workers_give_the_serial_results_and_one_dataset(serial_reference, tmp_path):
    dataset = DatasetSettings(tmp_path / "demos.hdf5", "robomimic")
    backend = ProcessPoolBackend(2)
    try:
        result = run_batch(pair_specs(), backend, tmp_path, dataset=dataset, progress=False)
    finally:
        backend.close()
    assert len({o.worker for o in result.outcomes}) == 2
    pooled, serial = reports_by_seed(result), reports_by_seed(serial_reference)
    for seed in SEEDS:
        assert_same_run(pooled[seed], serial[seed])
    from_pool = load_dataset(tmp_path / "demos.hdf5")
    from_serial = load_dataset(serial_reference.dataset_path)
    assert [e.seed for e in from_pool] == SEEDS == [e.seed for e in from_serial]
    for a, b in zip(from_pool, from_serial, strict=True):
        assert a.num_frames == b.num_frames and a.success == b.success
        for key in a.observations:  # the LeRobot copy is float32
            np.testing.assert_allclose(
                a.observations[key].astype(np.float32), b.observations[key], rtol=0, atol=0
            )
        action = a.actions["joint_pos"].astype(np.float32)
        np.testing.assert_allclose(action, b.actions["joint_pos"], rtol=0, atol=0)
        assert a.model_xml and "<mujoco" in a.model_xml


def test_a_run_past_its_timeout_is_a_timeout_outcome():
    forget_robot()
    outcome = execute_run(pair_specs([5], timeout=0.5)[0])
    assert outcome.status == "timeout" and "0.5 s" in outcome.error
    assert not outcome.success
