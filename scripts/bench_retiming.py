"""Benchmark TOPP-RA retiming on random 7-DOF polylines with Franka-like limits.

For each deviation bound it prints the median / p95 retiming time, the largest velocity and
acceleration ratio to the limits over every control sample (analytic values and finite
differences of consecutive positions), the largest distance of a sample from its polyline,
the TOPP-RA slow-down factor, and the duration ratio against stopping at every waypoint.

    uv run python scripts/bench_retiming.py --paths 200 --seed 0
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from tqdm import tqdm

from mj_manipulator.core.config import KinematicLimits
from mj_manipulator.trajectory.trajectory import Trajectory, retime_path

#: Progress bars go to stderr and switch themselves off when it is not a terminal.
PROGRESS = {"file": sys.stderr, "disable": None, "leave": False}

LIMITS = KinematicLimits(
    velocity=np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]) / 2,
    acceleration=np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]) / 2,
)


def random_polyline(rng: np.random.Generator) -> np.ndarray:
    """5-30 waypoints; each step has a random direction and a length of 0.1-1.5 rad."""
    count = int(rng.integers(5, 31))
    directions = rng.normal(size=(count - 1, 7))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    lengths = rng.uniform(0.1, 1.5, size=(count - 1, 1))
    start = rng.uniform(-1.0, 1.0, size=(1, 7))
    return np.concatenate((start, start + np.cumsum(directions * lengths, axis=0)))


def limit_ratios(traj: Trajectory) -> tuple[float, float]:
    """Largest |v|/limit and |a|/limit, analytic and finite-difference (rest at both ends)."""
    dt = traj.control_dt
    padded = np.concatenate((traj.positions[:1], traj.positions, traj.positions[-1:]))
    fd_v = np.diff(padded, axis=0) / dt
    fd_a = np.diff(padded, n=2, axis=0) / dt**2
    v = max(np.abs(traj.velocities / LIMITS.velocity).max(), np.abs(fd_v / LIMITS.velocity).max())
    a = max(
        np.abs(traj.accelerations / LIMITS.acceleration).max(),
        np.abs(fd_a / LIMITS.acceleration).max(),
    )
    return float(v), float(a)


def polyline_distance(points: np.ndarray, waypoints: np.ndarray) -> float:
    """Largest distance of any point from the nearest polyline segment (brute force)."""
    worst = 0.0
    a, ab = waypoints[:-1], np.diff(waypoints, axis=0)
    for chunk in np.array_split(points, max(1, len(points) // 500)):
        rel = chunk[:, None, :] - a[None]
        t = np.clip(np.einsum("kij,ij->ki", rel, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
        dist = np.linalg.norm(rel - t[..., None] * ab[None], axis=2).min(axis=1)
        worst = max(worst, float(dist.max()))
    return worst


def main() -> None:
    """Run the benchmark and print one row per deviation bound."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paths", type=int, default=200, help="random polylines per setting")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--control-dt", type=float, default=0.008)
    parser.add_argument("--deviations", type=float, nargs="+", default=[0.0, 0.02, 0.05, 0.1])
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    paths = [random_polyline(rng) for _ in range(args.paths)]
    naive = [retime_path(p, LIMITS, control_dt=args.control_dt, max_deviation=0.0) for p in paths]

    print(
        f"{args.paths} random 7-DOF polylines (5-30 waypoints), control_dt={args.control_dt}s, "
        "Franka-like limits / 2"
    )
    header = (
        f"{'max_dev':>8} {'t_med ms':>9} {'t_p95 ms':>9} {'max v/lim':>10} {'max a/lim':>10} "
        f"{'max dev':>8} {'scale med':>10} {'scale max':>10} {'T/T_stop med':>13} {'min':>6} "
        f"{'max':>6}"
    )
    print(header)
    for bound in args.deviations:
        times, v_ratio, a_ratio, deviation, scales, speedup = [], 0.0, 0.0, 0.0, [], []
        pairs = zip(paths, naive, strict=True)
        bar = tqdm(pairs, total=len(paths), desc=f"max_dev {bound:g}", unit="path", **PROGRESS)
        for path, stop in bar:
            start = time.perf_counter()
            traj = retime_path(path, LIMITS, control_dt=args.control_dt, max_deviation=bound)
            times.append(time.perf_counter() - start)
            v, a = limit_ratios(traj)
            v_ratio, a_ratio = max(v_ratio, v), max(a_ratio, a)
            deviation = max(deviation, polyline_distance(traj.positions, path))
            scales.append(traj.report.time_scale)
            speedup.append(traj.duration / stop.duration)
        ms = 1e3 * np.asarray(times)
        print(
            f"{bound:8.3f} {np.median(ms):9.2f} {np.percentile(ms, 95):9.2f} {v_ratio:10.7f} "
            f"{a_ratio:10.7f} {deviation:8.5f} {np.median(scales):10.5f} {max(scales):10.5f} "
            f"{np.median(speedup):13.3f} {min(speedup):6.3f} {max(speedup):6.3f}"
        )


if __name__ == "__main__":
    main()
