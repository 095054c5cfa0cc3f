"""Pick a backend from command-line style settings (workers, Ray address, an Executor)."""

from __future__ import annotations

from typing import Any

from mj_manipulator.batch.backends import ExecutorBackend, SerialBackend


def make_backend(
    workers: int,
    *,
    ray: bool = False,
    ray_address: str | None = None,
    executor: Any = None,
) -> Any:
    """The backend for ``workers`` processes: Ray when ``ray``, else a spawn process pool.

    ``executor`` (any concurrent.futures-style Executor) takes precedence over both;
    ``workers <= 0`` runs serially in this process.
    """
    if executor is not None:
        return ExecutorBackend(executor, workers=workers)
    if ray:
        from mj_manipulator.batch.ray_backend import RayBackend

        return RayBackend(workers, address=ray_address)
    if workers <= 0:
        return SerialBackend()
    from mj_manipulator.batch.process_pool import ProcessPoolBackend

    return ProcessPoolBackend(workers)
