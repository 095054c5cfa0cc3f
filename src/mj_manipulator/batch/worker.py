"""The worker side of a batch: build a robot once per process, reuse it across seeds.

:func:`execute_run` is what every backend calls (in a pool process, a Ray actor or the
parent itself). The first run of a (robot, scenario) pair builds the robot; later runs
restore it to its as-built state and re-apply the scene with their own seed
(``reset(..., from_built=True)``), so a reused robot gives exactly the run a fresh one
would. MjModel/MjData never cross a process boundary: only :class:`RunSpec` goes in and
:class:`RunOutcome` (plain data, plus an optional episode of numpy arrays) comes out.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
import signal
import socket
import threading
import time
import traceback
from collections.abc import Iterator
from typing import Any

from mj_manipulator.batch.spec import (
    STATUS_ERROR,
    STATUS_OK,
    STATUS_TIMEOUT,
    RunOutcome,
    RunSpec,
    failed_outcome,
)
from mj_manipulator.batch.task_clock import restart as restart_task_clock

logger = logging.getLogger(__name__)


class RunTimeout(BaseException):
    """Raised inside a run that outlived its timeout.

    A BaseException, so task code that catches ``Exception`` to count a failure (as the
    bundled scenarios do) cannot swallow it.
    """


@contextlib.contextmanager
def time_limit(seconds: float | None) -> Iterator[bool]:
    """Raise :class:`RunTimeout` in this thread after ``seconds``; yields whether it is armed.

    It uses ``SIGALRM``, so it only arms in the main thread of a process on a platform
    that has it (pool workers and Ray actors run tasks there); elsewhere it yields False
    and the caller's parent-side limit is the only one.
    """
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if seconds is None or not usable:
        yield False
        return

    def _expired(signum: int, frame: Any) -> None:
        raise RunTimeout(f"run exceeded its {seconds:g} s timeout")

    previous = signal.signal(signal.SIGALRM, _expired)
    signal.setitimer(signal.ITIMER_REAL, float(seconds))
    try:
        yield True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def worker_name() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


class _Built:
    """One built robot and the scenario it was built for."""

    def __init__(self, key: tuple[str, str], robot: Any, scenario: Any) -> None:
        self.key = key
        self.robot = robot
        self.scenario = scenario
        self.runs = 0


_local = threading.local()


def _cached() -> _Built | None:
    return getattr(_local, "built", None)


def forget_robot() -> None:
    """Drop this thread's cached robot (the next run builds a new one)."""
    _local.built = None


def _robot_for(spec: RunSpec) -> tuple[_Built, float]:
    """This thread's robot for ``spec``, reset to ``spec.seed``; and the build time it cost."""
    from mj_manipulator.scenarios import load_scenario

    built = _cached()
    if built is not None and built.key == spec.build_key:
        built.robot.reset(built.scenario, seed=spec.seed, from_built=True)
        built.robot.history.clear()
        built.robot.last_result = None
        return built, 0.0
    forget_robot()
    t0 = time.perf_counter()
    scenario = load_scenario(spec.scenario)
    robot = resolve_builder(spec.builder)(scenario, seed=spec.seed)
    built = _Built(spec.build_key, robot, scenario)
    _local.built = built
    return built, time.perf_counter() - t0


def resolve_builder(reference: str) -> Any:
    """The function named by ``"package.module:function"``."""
    module, _, function = reference.partition(":")
    return getattr(importlib.import_module(module), function)


def _task_text(spec: RunSpec, scenario_name: str) -> str:
    if spec.record is not None and spec.record.task:
        return spec.record.task
    return f"{scenario_name} {spec.function}"


def execute_run(spec: RunSpec) -> RunOutcome:
    """Run one :class:`RunSpec` in this process and return its outcome (never raises).

    A run that raises in the harness is an ``error`` outcome, one that outlives
    ``spec.timeout`` a ``timeout`` outcome; after either, the cached robot is dropped.
    """
    from mj_manipulator.skills.run_report import run_function

    name = worker_name()
    if not isinstance(spec, RunSpec):
        return failed_outcome(-1, STATUS_ERROR, f"not a RunSpec: {type(spec).__name__}", name)
    build_time = 0.0
    try:
        built, build_time = _robot_for(spec)
        restart_task_clock()  # the timeout covers the run, not the build
        recorder = None
        if spec.record is not None:
            from mj_manipulator.datasets import EpisodeRecorder

            recorder = EpisodeRecorder(built.robot, every=spec.record.every)
        cpu0 = time.process_time()
        with time_limit(spec.timeout):
            report = run_function(
                built.robot,
                built.scenario,
                spec.function,
                robot_name=spec.robot,
                physics=spec.physics,
                on_session=None if recorder is None else recorder.attach,
                report_interrupt=False,
            )
        built.runs += 1
        outcome = RunOutcome(
            seed=spec.seed,
            status=STATUS_OK,
            report=report.to_dict(),
            worker=name,
            build_time=build_time,
            extra={"cpu_time": time.process_time() - cpu0},
        )
        if recorder is not None:
            outcome.episode = recorder.finish(
                task=_task_text(spec, built.scenario.name),
                success=outcome.success,
                seed=spec.seed,
            )
        return outcome
    except RunTimeout as exc:
        forget_robot()
        return failed_outcome(spec.seed, STATUS_TIMEOUT, str(exc), name)
    except (Exception, MemoryError) as exc:
        forget_robot()
        logger.error("run with seed %d failed:\n%s", spec.seed, traceback.format_exc())
        outcome = failed_outcome(spec.seed, STATUS_ERROR, f"{type(exc).__name__}: {exc}", name)
        outcome.build_time = build_time
        return outcome
