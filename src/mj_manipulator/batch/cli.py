"""``python -m mj_manipulator batch ...``: the arguments and the command behind them."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable
from pathlib import Path

from mj_manipulator.batch.backend_choice import make_backend
from mj_manipulator.batch.runner import DatasetSettings, run_batch
from mj_manipulator.batch.spec import RunSpec, parse_seeds

logger = logging.getLogger(__name__)


def add_batch_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``batch`` subcommand's arguments to ``parser``."""
    parser.add_argument("--robot", default="franka", help="bundled robot name")
    parser.add_argument("--scenario", required=True, help="scenario name or a .py path")
    parser.add_argument("--run", required=True, metavar="FUNCTION", help="scenario function")
    parser.add_argument("--seeds", default="0:10", help="e.g. 0:200 (stop excluded) or 3,7,9")
    parser.add_argument("--workers", type=int, default=2, help="parallel worker processes")
    parser.add_argument(
        "--ray",
        nargs="?",
        const="local",
        default=None,
        metavar="ADDRESS",
        help="run on Ray: a local instance, or the cluster at ADDRESS (e.g. 10.0.0.1:6379)",
    )
    parser.add_argument("--out", required=True, help="directory for runs.jsonl/.parquet, summary")
    parser.add_argument("--dataset", metavar="PATH", help="record every run into this dataset")
    parser.add_argument("--format", default="lerobot", choices=["lerobot", "robomimic"])
    parser.add_argument("--record-every", type=int, default=1, help="keep every k-th tick")
    parser.add_argument("--successes-only", action="store_true", help="dataset: successes only")
    parser.add_argument("--timeout", type=float, default=None, help="seconds per run")
    parser.add_argument("--kinematic", action="store_true", help="kinematic mode (no physics)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_batch_command(args: argparse.Namespace, resolve_builder: Callable[[str], str]) -> int:
    """Run the batch the arguments describe; print its summary. Exit code 130 at Ctrl-C."""
    try:
        seeds = parse_seeds(args.seeds)
        builder = resolve_builder(args.robot)
        specs = [
            RunSpec(
                robot=args.robot,
                builder=builder,
                scenario=str(Path(args.scenario).resolve())
                if args.scenario.endswith(".py")
                else args.scenario,
                function=args.run,
                seed=seed,
                physics=not args.kinematic,
                timeout=args.timeout,
            )
            for seed in seeds
        ]
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
    except (ValueError, TypeError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    dataset = None
    if args.dataset:
        dataset = DatasetSettings(
            Path(args.dataset), args.format, args.record_every, args.successes_only
        )
    ray_address = None if args.ray in (None, "local") else args.ray
    try:
        backend = make_backend(args.workers, ray=args.ray is not None, ray_address=ray_address)
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        result = run_batch(specs, backend, args.out, dataset=dataset, progress=not args.no_progress)
    finally:
        backend.close()
    s = result.summary
    lo, hi = s["success_rate_ci95"]
    rate = s["success_rate"]
    print(
        f"{s['runs']}/{s['requested']} runs, {s['succeeded']} succeeded "
        f"({0.0 if rate is None else 100 * rate:.1f} %, 95 % CI {100 * lo:.1f}-{100 * hi:.1f} %)"
    )
    if s["wall_time_per_object"] is not None:
        print(f"wall time per object {s['wall_time_per_object']:.2f} s")
    for reason, count in list(s["failure_reasons"].items())[:10]:
        print(f"  {count:>4} x {reason}")
    print(f"results in {result.out_dir}")
    if result.dataset_path is not None:
        print(f"dataset ({result.episodes_written} episodes) in {result.dataset_path}")
    return 130 if result.interrupted else 0
