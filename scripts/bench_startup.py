"""Start-up benchmark: launch ``python -m mj_manipulator`` and time it to the first motion.

Each launch is a fresh interpreter running ``python -m mj_manipulator --robot ROBOT
--scenario recycling --run sort_all --seed K``. The child is the real CLI with one probe
added: the trajectory task of ``ctx.execute`` records the wall clock when it commands its
first sample (the first commanded motion) and when ``ctx.execute`` is first called. The
parent stamps the clock just before it starts the process, so "launch to first motion"
covers interpreter start, imports, model build and compile, the scene, the first plan and
its retiming. The CLI's own summary gives the wall time per can (robot construction
included, imports not: ``RunReport.wall_time / objects``).

    uv run python scripts/bench_startup.py                     # 5 launches, Franka, physics
    uv run python scripts/bench_startup.py --launches 5 --robot iiwa14
    uv run python scripts/bench_startup.py --no-model-cache    # compile every time

The first launch is a warm-up (not counted) that fills the bytecode cache and the
compiled-model cache, as any earlier run on a user's machine would; ``--cold`` counts it.
CPU seconds of the child (all its threads) are printed next to the wall times: the run is
not paced to the clock, so on a loaded machine its wall time grows and its CPU time does not.
This shell sets ``PYTHONDONTWRITEBYTECODE``, which keeps Python from caching compiled
modules; the children run without it unless ``--no-bytecode-cache`` is given.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The probe the child runs before handing over to ``python -m mj_manipulator``.
_CHILD = r"""
import json, os, runpy, sys, time
_stamps = {"interpreter": time.time()}
_cpu = {}
import mj_manipulator.execution.trajectory_execution as _te
_task = _te.TrajectoryExecution._task
_execute = _te.TrajectoryExecution.execute
def _probe_task(self, name, traj):
    inner = _task(self, name, traj)
    first = True
    try:
        value = next(inner)
        _stamps.setdefault("first_motion", time.time())
        _cpu.setdefault("first_motion_cpu", time.process_time())
        while True:
            yield value
            value = next(inner)
    except StopIteration as stop:
        return stop.value
def _probe_execute(self, *args, **kwargs):
    _stamps.setdefault("first_execute", time.time())
    return _execute(self, *args, **kwargs)
_te.TrajectoryExecution._task = _probe_task
_te.TrajectoryExecution.execute = _probe_execute
sys.argv = ["mj_manipulator", *sys.argv[1:]]
code = 0
try:
    runpy.run_module("mj_manipulator", run_name="__main__", alter_sys=True)
except SystemExit as exc:
    code = exc.code
_stamps["end"] = time.time()
_cpu["end_cpu"] = time.process_time()
with open(os.environ["MJM_STARTUP_PROBE"], "w") as fh:
    json.dump({"stamps": _stamps, "cpu": _cpu}, fh)
sys.exit(code)
"""

_WALL = re.compile(r"wall time ([\d.]+) s \(([\d.]+) s per object\)")
_PLACED = re.compile(r"verified in place: (\d+)/(\d+)")


def launch(robot: str, seed: int, kinematic: bool, env: dict[str, str]) -> dict[str, float]:
    """One launch; seconds from the process start to each probe stamp, and the CLI summary."""
    with tempfile.TemporaryDirectory() as tmp:
        probe = Path(tmp) / "stamps.json"
        env = {**env, "MJM_STARTUP_PROBE": str(probe)}
        cmd = [sys.executable, "-c", _CHILD, "--robot", robot, "--scenario", "recycling"]
        cmd += ["--run", "sort_all", "--seed", str(seed)] + (["--kinematic"] if kinematic else [])
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.time()
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        total = time.time() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if out.returncode != 0 or not probe.exists():
            raise RuntimeError(f"launch failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")
        probed = json.loads(probe.read_text())
    row = {key: value - t0 for key, value in probed["stamps"].items()}
    row.update(probed["cpu"])
    row["process_cpu"] = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    row["process"] = total
    wall = _WALL.search(out.stdout)
    placed = _PLACED.search(out.stdout)
    row["run_wall"] = float(wall.group(1)) if wall else float("nan")
    row["per_can"] = float(wall.group(2)) if wall else float("nan")
    row["placed"] = float(placed.group(1)) if placed else float("nan")
    row["objects"] = float(placed.group(2)) if placed else float("nan")
    # CPU seconds per can once the first motion has started (run CPU-bound, not paced)
    row["cpu_per_can"] = (row["end_cpu"] - row["first_motion_cpu"]) / row["objects"]
    return row


def main(argv: list[str] | None = None) -> int:
    """Run the launches and print one row each, then the medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="franka")
    parser.add_argument("--launches", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--kinematic", action="store_true")
    parser.add_argument("--cold", action="store_true", help="count the first launch too")
    parser.add_argument("--no-model-cache", action="store_true", help="MJM_MODEL_CACHE=0")
    parser.add_argument("--no-bytecode-cache", action="store_true")
    args = parser.parse_args(argv)
    env = dict(os.environ)
    if not args.no_bytecode_cache:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    if args.no_model_cache:
        env["MJM_MODEL_CACHE"] = "0"
    print(
        f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; robot {args.robot}, "
        f"{'kinematic' if args.kinematic else 'physics'}; bytecode cache "
        f"{'off' if 'PYTHONDONTWRITEBYTECODE' in env else 'on'}; model cache "
        f"{'off' if args.no_model_cache else 'on'}"
    )
    if not args.cold:
        launch(args.robot, args.first_seed, args.kinematic, env)  # warm-up
    keys = ("interpreter", "first_execute", "first_motion", "process", "run_wall", "per_can")
    keys += ("first_motion_cpu", "process_cpu", "cpu_per_can")
    print(
        f"{'seed':>4} {'python up':>9} {'1st execute':>11} {'1st motion':>10} "
        f"{'process':>8} {'run wall':>8} {'s/can':>6} placed "
        f"{'cpu 1st':>7} {'cpu all':>7} {'cpu/can':>7}"
    )
    rows = []
    for k in range(args.launches):
        seed = args.first_seed + k
        row = launch(args.robot, seed, args.kinematic, env)
        rows.append(row)
        print(
            f"{seed:>4} {row['interpreter']:>9.2f} {row['first_execute']:>11.2f} "
            f"{row['first_motion']:>10.2f} {row['process']:>8.2f} {row['run_wall']:>8.2f} "
            f"{row['per_can']:>6.2f} {row['placed']:.0f}/{row['objects']:.0f}   "
            f"{row['first_motion_cpu']:>7.2f} {row['process_cpu']:>7.2f} "
            f"{row['cpu_per_can']:>7.2f}",
            flush=True,
        )
    med = {key: statistics.median(r[key] for r in rows) for key in keys}
    print(
        f"median over {len(rows)} launches: launch to first motion {med['first_motion']:.2f} s "
        f"(target 2.0 s, ratio {med['first_motion'] / 2.0:.2f}); first ctx.execute "
        f"{med['first_execute']:.2f} s; wall time per can {med['per_can']:.2f} s (target 1.0 s, "
        f"ratio {med['per_can']:.2f}); whole process {med['process']:.2f} s; CPU seconds of the "
        f"child to first motion {med['first_motion_cpu']:.2f} s, whole process "
        f"{med['process_cpu']:.2f} s, per can after the first motion {med['cpu_per_can']:.2f} s "
        f"(CPU time does not grow with the machine's load as wall time does)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
