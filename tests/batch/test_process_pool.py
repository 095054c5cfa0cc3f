"""The process-pool backend survives dead and hung workers; any Executor plugs in."""

from __future__ import annotations

import concurrent.futures as cf

import batch_tasks
import pytest

from mj_manipulator.batch import ExecutorBackend, ProcessPoolBackend, SerialBackend
from mj_manipulator.batch.process_pool import describe_exit


def _by_index(results):
    return {r.index: r for r in results}


def test_a_pool_runs_every_item_and_reports_each_once():
    backend = ProcessPoolBackend(2)
    try:
        results = _by_index(backend.run(batch_tasks.square, list(range(7))))
    finally:
        backend.close()
    assert sorted(results) == list(range(7))
    assert all(r.ok for r in results.values())
    assert [results[i].value for i in range(7)] == [i * i for i in range(7)]
    assert backend.pools_created == 1


def test_crashed_and_hung_workers_fail_their_own_item_and_the_batch_goes_on():
    items = [
        ("ok", 0),
        ("exit", 1),
        ("ok", 2),
        ("segfault", 3),
        ("ok", 4),
        ("memory", 5),
        ("hang", 6),
        ("ok", 7),
    ]
    backend = ProcessPoolBackend(2, grace=1.0)
    try:
        results = _by_index(backend.run(batch_tasks.misbehave, items, timeout=2.0))
    finally:
        backend.close()
    assert sorted(results) == list(range(len(items)))
    for i in (0, 2, 4, 7):
        assert results[i].ok and results[i].value == i
    assert results[1].failure == "crashed" and "exit code 3" in results[1].message
    assert results[3].failure == "crashed" and "SIGSEGV" in results[3].message
    assert results[5].failure == "error" and "MemoryError" in results[5].message
    assert results[6].failure == "timeout"
    # A new pool after a break with work left; two crashes can share one pool's lifetime
    # when the parent hears of the first only after the second task started (a busy host).
    assert backend.pools_created >= 2


def test_exit_codes_are_described():
    assert describe_exit(-11) == "killed by SIGSEGV"
    assert describe_exit(3) == "exit code 3"
    assert describe_exit(None) == "exit code unknown"


def test_any_executor_plugs_in():
    with cf.ThreadPoolExecutor(2) as pool:
        results = _by_index(ExecutorBackend(pool).run(batch_tasks.square, [1, 2, 3]))
    assert [results[i].value for i in range(3)] == [1, 4, 9]
    serial = _by_index(SerialBackend().run(batch_tasks.square, [4]))
    assert serial[0].value == 16


def test_a_broken_executor_fails_its_tasks_as_crashed():
    import multiprocessing

    pool = cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
    try:
        results = _by_index(ExecutorBackend(pool).run(batch_tasks.misbehave, [("exit", 0)]))
    finally:
        pool.shutdown(wait=True)
    assert results[0].failure == "crashed"


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        ProcessPoolBackend(0)
    with pytest.raises(TypeError):
        ExecutorBackend(object())
