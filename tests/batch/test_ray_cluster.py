"""The Ray backend on a two-node cluster started with ``ray start`` (head and worker processes)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

# Ray must not relaunch its workers through ``uv run`` (read when ray is imported).
os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")

import pytest
from batch_support import SEEDS, assert_same_run, pair_specs, reports_by_seed

ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'mj-manipulator[ray]')")

from mj_manipulator.batch import run_batch  # noqa: E402
from mj_manipulator.batch.ray_backend import RayBackend  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ray_node(*args: str, env: dict) -> subprocess.Popen:
    """``ray start --block ...`` in its own process group (stopped by that group's id)."""
    ray_cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or "ray"
    return subprocess.Popen(
        [ray_cli, "start", "--block", "--disable-usage-stats", *args],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def _check_running(nodes: list[subprocess.Popen]) -> None:
    """Fail at once (instead of waiting on a dead cluster) when a ``ray start`` exited."""
    for node in nodes:
        if node.poll() is not None:
            pytest.fail(f"ray start {node.args[3:]} exited with code {node.returncode}")


def _connect(address: str, nodes: list[subprocess.Popen], deadline: float) -> None:
    """``ray.init(address)``, retried until the head's node has registered (slow when busy)."""
    while True:
        _check_running(nodes)
        try:
            ray.init(address=address, log_to_driver=False)
            return
        except (RuntimeError, ConnectionError):
            ray.shutdown()
            if time.time() > deadline:
                raise
            time.sleep(2.0)


def _stop(proc: subprocess.Popen) -> None:
    for sig, wait in ((signal.SIGTERM, 30), (signal.SIGKILL, 10)):
        if proc.poll() is not None:
            return
        os.killpg(proc.pid, sig)
        try:
            proc.wait(wait)
        except subprocess.TimeoutExpired:
            continue


def test_a_two_node_cluster_gives_the_same_results(serial_reference, tmp_path):
    assert not ray.is_initialized()
    port = _free_port()
    address = f"127.0.0.1:{port}"
    # A busy host starts a node's agents slowly; Ray's default wait for them is 30 s.
    env = {
        **os.environ,
        "RAY_ENABLE_UV_RUN_RUNTIME_ENV": "0",
        "RAY_agent_register_timeout_ms": "120000",
    }
    common = ["--num-cpus=1", "--node-ip-address=127.0.0.1", "--object-store-memory=200000000"]
    head = _ray_node("--head", f"--port={port}", "--include-dashboard=false", *common, env=env)
    nodes = [head]
    try:
        deadline = time.time() + 120
        while time.time() < deadline:  # wait for the head's GCS to listen
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            _check_running(nodes)
            time.sleep(0.5)
        nodes.append(_ray_node(f"--address={address}", *common, env=env))
        _connect(address, nodes, deadline=time.time() + 180)
        deadline = time.time() + 120  # the worker node's own start-up (slow on a busy host)
        while len([n for n in ray.nodes() if n["Alive"]]) < 2 and time.time() < deadline:
            _check_running(nodes)
            time.sleep(0.5)
        assert len([n for n in ray.nodes() if n["Alive"]]) == 2
        backend = RayBackend(2, address=address)
        try:
            result = run_batch(pair_specs(), backend, tmp_path, progress=False)
        finally:
            backend.close()
        node_ids = {n["NodeID"] for n in ray.nodes() if n["Alive"]}
        assert len(node_ids) == 2
    finally:
        ray.shutdown()
        for node in reversed(nodes):
            _stop(node)
    cluster, serial = reports_by_seed(result), reports_by_seed(serial_reference)
    for seed in SEEDS:
        assert_same_run(cluster[seed], serial[seed])
