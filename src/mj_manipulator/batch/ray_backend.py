"""The cluster backend: Ray actors, each a long-lived process that keeps its built robot.

``RayBackend(workers)`` starts (or joins, with ``address``) a Ray instance and creates
``workers`` actors of one CPU each. Tasks go to idle actors one at a time, so an actor
builds its robot on its first run and reuses it after (see
:mod:`mj_manipulator.batch.worker`). An actor that dies (segfault, ``os._exit``, lost
node) fails its task as ``crashed`` and is replaced; a task running ``grace`` seconds past
its timeout (counted from dispatch, so ``grace`` also covers an actor's first robot build;
the worker's own limit covers the run itself) has its actor killed and is reported
``timeout``.

Ray is optional (``pip install "mj-manipulator[ray]"``) and imported only here.
"""

from __future__ import annotations

import logging
import os
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from mj_manipulator.batch.backends import TaskResult
from mj_manipulator.batch.spec import STATUS_CRASHED, STATUS_ERROR, STATUS_TIMEOUT
from mj_manipulator.core import validation

logger = logging.getLogger(__name__)

_POLL = 0.2
#: Environment variables forwarded to every Ray worker (where the Menagerie models are).
FORWARDED_ENV = ("MENAGERIE_ROOT",)


class _Worker:
    """The actor: runs ``fn(item)`` in its own long-lived process."""

    def call(self, fn: Callable[[Any], Any], item: Any) -> Any:
        """Run one task."""
        return fn(item)

    def where(self) -> str:
        """``host:pid`` of the actor's process."""
        from mj_manipulator.batch.worker import worker_name

        return worker_name()


def _import_ray() -> Any:
    # Ray re-launches workers through ``uv run`` when the driver was started by it, in a
    # copy of the working directory without this environment; run them in this
    # interpreter instead (set the variable yourself to choose otherwise).
    os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError('the Ray backend needs ray: pip install "mj-manipulator[ray]"') from exc
    return ray


class RayBackend:
    """``workers`` Ray actors on a local Ray instance or the cluster at ``address``."""

    def __init__(
        self,
        workers: int,
        *,
        address: str | None = None,
        grace: float = 120.0,
        init_kwargs: dict[str, Any] | None = None,
    ) -> None:
        self.workers = validation.integer(workers, "workers", minimum=1)
        self.grace = validation.non_negative(grace, "grace")
        self.ray = ray = _import_ray()
        self._started_ray = False
        if not ray.is_initialized():
            env = {k: os.environ[k] for k in FORWARDED_ENV if k in os.environ}
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                "log_to_driver": False,
                "runtime_env": {"env_vars": env} if env else None,
            }
            if address is None:  # a new instance of our own, on loopback
                kwargs["address"] = "local"
                kwargs["num_cpus"] = self.workers
                kwargs["_node_ip_address"] = "127.0.0.1"
            else:
                kwargs["address"] = address
            kwargs.update(init_kwargs or {})
            ray.init(**kwargs)
            self._started_ray = True
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(_Worker)
        self._actors: list[Any] = []
        self.actors_created = 0

    def _new_actor(self) -> Any:
        """A new actor, returned once its process is up (so task timing starts at the task)."""
        self.actors_created += 1
        actor = self._actor_class.remote()
        self.ray.get(actor.where.remote(), timeout=300)
        self._actors.append(actor)
        return actor

    def _kill(self, actor: Any) -> None:
        try:
            self.ray.kill(actor, no_restart=True)
        except Exception:  # already gone
            logger.debug("actor already gone", exc_info=True)
        if actor in self._actors:
            self._actors.remove(actor)

    def workers_where(self) -> list[str]:
        """``host:pid`` of every live actor (creates the actors if none exist yet)."""
        while len(self._actors) < self.workers:
            self._new_actor()
        return list(self.ray.get([a.where.remote() for a in self._actors]))

    def run(
        self, fn: Callable[[Any], Any], items: Sequence[Any], *, timeout: float | None = None
    ) -> Iterator[TaskResult]:
        """Yield a TaskResult per item as each finishes (dead or hung actors are replaced)."""
        ray = self.ray
        items = list(items)
        pending = deque(range(len(items)))
        idle = list(self._actors[: self.workers])
        missing = min(self.workers, len(items)) - len(idle)
        if missing > 0:  # start them together, then wait for all
            fresh = [self._actor_class.remote() for _ in range(missing)]
            self.ray.get([a.where.remote() for a in fresh], timeout=300)
            self.actors_created += missing
            self._actors.extend(fresh)
            idle.extend(fresh)
        running: dict[Any, tuple[int, Any, float]] = {}
        try:
            while pending or running:
                while pending and idle:
                    i, actor = pending.popleft(), idle.pop()
                    running[actor.call.remote(fn, items[i])] = (i, actor, time.time())
                ready, _ = ray.wait(list(running), num_returns=1, timeout=_POLL)
                for ref in ready:
                    i, actor, _ = running.pop(ref)
                    result, alive = self._collect(i, ref)
                    idle.append(actor if alive else self._replace(actor))
                    yield result
                if timeout is not None:
                    now = time.time()
                    for ref, (i, actor, started) in list(running.items()):
                        if now - started > timeout + self.grace:
                            logger.warning("task %d hung past its %g s timeout", i, timeout)
                            running.pop(ref)
                            idle.append(self._replace(actor))
                            message = f"hung past its {timeout:g} s timeout; actor killed"
                            yield TaskResult(i, failure=STATUS_TIMEOUT, message=message)
        finally:
            for _, actor, _ in running.values():
                self._kill(actor)

    def _replace(self, actor: Any) -> Any:
        self._kill(actor)
        return self._new_actor()

    def _collect(self, index: int, ref: Any) -> tuple[TaskResult, bool]:
        """(result, whether the actor is still usable) of a finished task."""
        exceptions = self.ray.exceptions
        try:
            return TaskResult(index, value=self.ray.get(ref)), True
        except exceptions.RayActorError as exc:
            return TaskResult(index, failure=STATUS_CRASHED, message=_first_line(exc)), False
        except exceptions.RayTaskError as exc:
            return TaskResult(index, failure=STATUS_ERROR, message=_first_line(exc)), True
        except exceptions.RayError as exc:
            return TaskResult(index, failure=STATUS_CRASHED, message=_first_line(exc)), False

    def close(self) -> None:
        """Kill the actors; shut Ray down if this backend started it."""
        for actor in list(self._actors):
            self._kill(actor)
        if self._started_ray:
            self.ray.shutdown()
            self._started_ray = False


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"
