"""Recycling benchmark: cans verified in the tote per robot and mode, over several seeds.

    uv run python scripts/bench_recycling.py                 # 10 seeds, every robot, physics
    uv run python scripts/bench_recycling.py --model builtin  # the built-in models
    uv run python scripts/bench_recycling.py --kinematic --seeds 5
    uv run python scripts/bench_recycling.py --robots franka --seeds 3 --json out.json
    uv run python scripts/bench_recycling.py --robots franka_lift   # the tote on a high shelf

Prints one row per run and a summary table with totals, crashes and the median wall time
per can (the headless run, robot construction included); a progress bar over the runs goes
to stderr when it is a terminal. ``--model`` picks the robot models (``auto``: the MuJoCo
Menagerie when ``MENAGERIE_ROOT`` or the mujoco-menagerie cache has them, else built-in).
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import sys

from tqdm import tqdm

from mj_manipulator.apps.cli import run_scenario


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--robots",
        nargs="+",
        default=["franka", "iiwa14", "ur5e"],
        help="e.g. franka iiwa14 ur5e franka_lift",
    )
    parser.add_argument("--model", choices=["auto", "menagerie", "builtin"], default="auto")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--kinematic", action="store_true")
    parser.add_argument("--json", help="write all reports to this file")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    mode = "kinematic" if args.kinematic else "physics"
    print(f"models: {args.model}")
    rows, reports = [], []
    runs = [
        (robot, seed)
        for robot in args.robots
        for seed in range(args.first_seed, args.first_seed + args.seeds)
    ]
    with tqdm(total=len(runs), unit="run", file=sys.stderr, disable=None, leave=False) as bar:
        for robot, seed in runs:
            bar.set_description(f"{robot} seed {seed}")
            report = run_scenario(
                robot,
                "recycling",
                "sort_all",
                physics=not args.kinematic,
                seed=seed,
                model=args.model,
            )
            reports.append(report.to_dict())
            per_can = report.wall_time / max(1, report.total)
            rows.append((robot, seed, report.placed, report.total, report.error, per_can))
            tqdm.write(
                f"{robot:<11} {mode:<9} seed {seed:>3}: {report.placed}/{report.total} in the tote,"
                " "
                f"{per_can:.2f} s/can, {len(report.failures)} failed attempts"
                + (f", CRASH {report.error}" if report.error else "")
            )
            bar.update()
    print()
    header = f"{'robot':<11} {'mode':<9} {'runs':>4} {'placed':>9} {'crashes':>7}"
    print(f"{header} {'median s/can':>12}")
    for robot in args.robots:
        mine = [r for r in rows if r[0] == robot]
        placed, total = sum(r[2] for r in mine), sum(r[3] for r in mine)
        crashes = sum(1 for r in mine if r[4])
        med = statistics.median(r[5] for r in mine)
        print(
            f"{robot:<11} {mode:<9} {len(mine):>4} {placed:>4}/{total:<4} {crashes:>7} {med:>12.2f}"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(reports, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
