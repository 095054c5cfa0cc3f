"""Batch layer numbers: throughput on 1 and 2 workers per backend, overhead, dataset speed.

Usage::

    uv run python scripts/bench_batch.py [--runs 8] [--repeats 3] [--episodes 100]

1. Throughput (runs per minute) of kinematic two-can recycling runs, for 1 and 2 workers
   on the process pool and on a local Ray instance. The configurations are measured
   interleaved (pool-1, pool-2, ray-1, ray-2, then again), each batch from a cold start.
   Two rates per batch: cold (worker start-up and robot builds included) and steady
   (after every worker finished its first run); medians are quoted with the
   2-worker/1-worker ratio.
2. Per-run overhead of the batch layer: the same runs through ``run_batch`` on the serial
   backend (results table, summary, progress) against a plain loop of ``execute_run``,
   both in this process with the robot already built.
3. Dataset write and read speed for ``--episodes`` recycling episodes in both formats:
   a few full recycling runs (five cans) are recorded and repeated to that count.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")

from mj_manipulator.batch import (
    ProcessPoolBackend,
    RecordSettings,
    RunSpec,
    SerialBackend,
    execute_run,
    run_batch,
)
from mj_manipulator.datasets import (
    load_lerobot,
    load_robomimic,
    write_lerobot,
    write_robomimic,
)

PAIR = str(Path(__file__).resolve().parents[1] / "tests" / "data" / "recycling_pair.py")
BUILDER = "mj_manipulator.demos.franka_setup:build_franka_robot"


def _specs(seeds, scenario=PAIR):
    return [RunSpec("franka", BUILDER, scenario, "sort_all", s, physics=False) for s in seeds]


def _batch_rates(
    backend_name: str, workers: int, runs: int, seed0: int
) -> tuple[float, float, float]:
    """(cold, steady) runs per minute of one batch started from nothing; CPU s per run.

    Cold counts everything from creating the backend (worker start-up, robot builds) to
    the last run; steady counts the runs after each worker's first, over the time from
    the ``workers``-th completion to the last.
    """
    t0 = time.perf_counter()
    if backend_name == "pool":
        backend = ProcessPoolBackend(workers)
    else:
        from mj_manipulator.batch.ray_backend import RayBackend

        backend = RayBackend(workers)
    done, cpu = [], []
    try:
        for result in backend.run(execute_run, _specs(range(seed0, seed0 + runs))):
            assert result.ok and result.value.status == "ok", result
            done.append(time.perf_counter())
            cpu.append(result.value.extra["cpu_time"])
    finally:
        backend.close()
    cold = 60.0 * runs / (done[-1] - t0)
    steady = 60.0 * (runs - workers) / (done[-1] - done[workers - 1])
    return cold, steady, statistics.median(cpu)


def throughput(runs: int, repeats: int) -> dict:
    """Median runs/min per (backend, workers), measured interleaved."""
    rates: dict[str, list[float]] = {}
    for rep in range(repeats):
        for backend in ("pool", "ray"):
            for workers in (1, 2):
                cold, steady, cpu = _batch_rates(backend, workers, runs, seed0=100 * rep)
                rates.setdefault(f"{backend}-{workers} cold", []).append(cold)
                rates.setdefault(f"{backend}-{workers} steady", []).append(steady)
                rates.setdefault(f"{backend}-{workers} cpu_s_per_run", []).append(cpu)
                print(
                    f"  rep {rep} {backend} x{workers}: {cold:.1f} runs/min cold, "
                    f"{steady:.1f} steady, {cpu:.2f} CPU s per run",
                    flush=True,
                )
    med = {k: statistics.median(v) for k, v in rates.items()}
    ratios = {
        f"{b} {kind} 2/1": med[f"{b}-2 {kind}"] / med[f"{b}-1 {kind}"]
        for b in ("pool", "ray")
        for kind in ("cold", "steady", "cpu_s_per_run")
    }
    return {"runs_per_batch": runs, "median_runs_per_min": med, "ratios": ratios, "all": rates}


def overhead(runs: int, repeats: int) -> dict:
    """Seconds per run added by run_batch over a plain loop of execute_run (same process)."""
    import pyarrow.parquet  # noqa: F401  (imported once up front, as in any long batch)

    specs = _specs(range(500, 500 + runs))
    execute_run(specs[0])  # build the robot once
    plain, batch = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for spec in specs:
            execute_run(spec)
        plain.append((time.perf_counter() - t0) / runs)
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            run_batch(specs, SerialBackend(), out, progress=False)
            batch.append((time.perf_counter() - t0) / runs)
    p, b = statistics.median(plain), statistics.median(batch)
    return {"plain_s_per_run": p, "batch_s_per_run": b, "overhead_s_per_run": b - p,
            "ratio": b / p}  # fmt: skip


def datasets(episodes: int, recorded: int) -> dict:
    """Write/read seconds and frames/s for ``episodes`` recycling episodes, both formats."""
    record = RecordSettings(every=1)
    specs = [replace(s, record=record) for s in _specs(range(recorded), scenario="recycling")]
    eps = [execute_run(s).episode for s in specs]
    eps = [e for e in eps if e is not None]
    many = [replace(eps[i % len(eps)], seed=i) for i in range(episodes)]
    frames = sum(e.num_frames for e in many)
    out: dict = {"episodes": episodes, "frames": frames, "distinct_recorded": len(eps)}
    with tempfile.TemporaryDirectory() as tmp:
        for name, write, load, path in (
            ("lerobot", write_lerobot, load_lerobot, Path(tmp) / "lerobot"),
            ("robomimic", write_robomimic, load_robomimic, Path(tmp) / "demos.hdf5"),
        ):
            kwargs = {"fps": 125, "robot_type": "franka"} if name == "lerobot" else {}
            t0 = time.perf_counter()
            write(many, path, **kwargs)
            t_write = time.perf_counter() - t0
            t0 = time.perf_counter()
            back = load(path)
            t_read = time.perf_counter() - t0
            assert len(back) == episodes
            size = sum(f.stat().st_size for f in Path(path).rglob("*")) if path.is_dir() else (
                path.stat().st_size)  # fmt: skip
            out[name] = {
                "write_s": t_write,
                "read_s": t_read,
                "write_frames_per_s": frames / t_write,
                "read_frames_per_s": frames / t_read,
                "size_mb": size / 2**20,
            }
            print(f"  {name}: write {t_write:.2f} s, read {t_read:.2f} s", flush=True)
    return out


def main() -> None:
    """Run the three measurements and print (and optionally save) the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8, help="runs per throughput batch")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--recorded", type=int, default=3, help="distinct recorded episodes")
    parser.add_argument("--json", help="write the numbers here")
    parser.add_argument(
        "--skip", nargs="*", default=[], choices=["throughput", "overhead", "datasets"]
    )
    args = parser.parse_args()
    results = {}
    if "throughput" not in args.skip:
        print("throughput (cold batches, interleaved):", flush=True)
        results["throughput"] = throughput(args.runs, args.repeats)
    if "overhead" not in args.skip:
        print("batch-layer overhead:", flush=True)
        results["overhead"] = overhead(args.runs, args.repeats)
    if "datasets" not in args.skip:
        print("datasets:", flush=True)
        results["datasets"] = datasets(args.episodes, args.recorded)
    text = json.dumps(results, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")


if __name__ == "__main__":
    main()
