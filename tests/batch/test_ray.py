"""The Ray backend on a local instance: actors replace dead ones; results match the serial run."""

from __future__ import annotations

import os

# Ray must not relaunch its workers through ``uv run`` (read when ray is imported).
os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")
# A busy host starts a node's agents slowly; Ray's default wait for them is 30 s.
os.environ.setdefault("RAY_agent_register_timeout_ms", "120000")

import batch_tasks
import pytest
from batch_support import SEEDS, assert_same_run, pair_specs, reports_by_seed

ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'mj-manipulator[ray]')")

from mj_manipulator.batch import run_batch  # noqa: E402
from mj_manipulator.batch.ray_backend import RayBackend  # noqa: E402


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray instance for the module (two CPUs, no dashboard)."""
    ray.init(
        address="local",  # never join another Ray instance running on this machine
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        _node_ip_address="127.0.0.1",
    )
    ray.cloudpickle.register_pickle_by_value(batch_tasks)
    yield
    ray.shutdown()


def test_ray_actors_run_every_task_and_replace_a_dead_one(local_ray):
    backend = RayBackend(2, grace=1.0)
    try:
        items = [("ok", 0), ("exit", 1), ("ok", 2), ("hang", 3), ("ok", 4)]
        results = {r.index: r for r in backend.run(batch_tasks.misbehave, items, timeout=2.0)}
    finally:
        backend.close()
    assert [results[i].value for i in (0, 2, 4)] == [0, 2, 4]
    assert results[1].failure == "crashed"
    assert results[3].failure == "timeout"
    assert backend.actors_created >= 4  # two, plus one for each lost actor


def test_a_local_ray_batch_matches_the_serial_one(local_ray, serial_reference, tmp_path):
    backend = RayBackend(2)
    try:
        result = run_batch(pair_specs(), backend, tmp_path, progress=False)
    finally:
        backend.close()
    ray_reports, serial = reports_by_seed(result), reports_by_seed(serial_reference)
    for seed in SEEDS:
        assert_same_run(ray_reports[seed], serial[seed])
