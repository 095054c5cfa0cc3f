"""Replay plans made on the built-in models on the Menagerie models: are they collision-free?

For each bundled robot the same recycling scene (same seed, same object poses) is built twice,
once on the built-in models and once on the MuJoCo Menagerie ones. On the built-in setup the
planner solves ``--problems`` problems per scene over ``--scenes`` scenes: from home or a
random collision-free configuration to a random collision-free configuration, or to a pose
with the hand pointing down above a random object on the worktop (half of each). Every
successful path is then walked densely on the Menagerie setup, with steps in which no robot
point moves more than ``--step`` metres (bounded with the planner's lever arms), and checked
with the Menagerie model's grasp-aware CollisionChecker.

Prints per robot: problems, plans found, the share of plans collision-free on the Menagerie
model, the worst penetration of a disallowed contact with the pair involved, the samples
checked, and the planner's status for the problems it did not solve. Needs the Menagerie
(``MENAGERIE_ROOT`` or the mujoco-menagerie cache).

    uv run python scripts/bench_builtin_replay.py
    uv run python scripts/bench_builtin_replay.py --robots franka --scenes 2 --problems 10
"""

from __future__ import annotations

import argparse
import itertools
import logging
import sys
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from mj_manipulator.apps.robots import build_robot
from mj_manipulator.core.transforms import make_pose
from mj_manipulator.planning.lever_arms import geom_lever_arms
from mj_manipulator.world.menagerie import MenagerieNotFoundError

#: Arm of each bundled robot and the Menagerie models it needs.
ROBOTS = {"franka": "franka", "iiwa14": "iiwa14", "ur5e": "ur5e"}
SCENARIO = "recycling"


@dataclass
class Tally:
    """What the replays of one robot found."""

    problems: int = 0
    planned: int = 0
    clean: int = 0
    samples: int = 0
    worst: float = 0.0
    worst_pair: str = "-"
    failures: list[str] = field(default_factory=list)
    unplanned: Counter[str] = field(default_factory=Counter)


def copy_scene(source, target) -> None:
    """Give ``target`` the same active objects at the same poses as ``source``."""
    names = source.env.active_objects()
    if names != target.env.active_objects():
        raise RuntimeError(f"scenes differ: {names} vs {target.env.active_objects()}")
    for name in names:
        target.env.set_object_pose(name, source.env.get_object_pose(name))
    target.env.forward()


def random_valid(arm, checker, rng: np.random.Generator, tries: int = 500) -> np.ndarray:
    """A uniformly drawn in-limit configuration that ``checker`` accepts."""
    lo, hi = arm.get_joint_limits()
    for _ in range(tries):
        q = rng.uniform(lo, hi)
        if checker.is_valid(q):
            return q
    raise RuntimeError("no collision-free configuration found")


def pose_above(robot, rng: np.random.Generator) -> np.ndarray:
    """The hand pointing down 10-20 cm above a random active object on the worktop."""
    names = [n for n in robot.env.active_objects() if robot.env.object_type(n).is_graspable]
    position = robot.env.get_object_pose(str(rng.choice(names)))[:3, 3].copy()
    position[2] += rng.uniform(0.10, 0.20)
    yaw = rng.uniform(-np.pi, np.pi)
    x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    return make_pose(np.column_stack([x, np.cross(down, x), down]), position)


def dense_samples(path: np.ndarray, lever: np.ndarray, step: float) -> np.ndarray:
    """Configurations along ``path`` no more than ``step`` m of robot motion apart."""
    out = [path[0]]
    for a, b in itertools.pairwise(path):
        motion = float(np.max(lever @ np.abs(b - a)))
        n = max(1, int(np.ceil(motion / step)))
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(out)


def replay(name: str, args: argparse.Namespace) -> Tally:
    """Plan on the built-in setup of robot ``name`` and check every path on the Menagerie one."""
    builtin = build_robot(name, SCENARIO, seed=0, model="builtin")
    reference = build_robot(name, SCENARIO, seed=0, model="menagerie")
    arm_name = ROBOTS[name]
    arm, ref_arm = builtin.arms[arm_name], reference.arms[arm_name]
    checker = builtin.collision_checker(arm_name)
    ref_checker = reference.collision_checker(arm_name)
    model, data = reference.env.model, reference.env.data
    R, _ = geom_lever_arms(model, data, ref_arm.joint_ids)
    lever = R[np.any(R > 0, axis=1)]
    tally = Tally()
    rng = np.random.default_rng(args.seed)
    for scene in range(args.scenes):
        builtin.reset(SCENARIO, seed=scene)
        reference.reset(SCENARIO, seed=scene)
        copy_scene(builtin, reference)
        home = builtin.home_configuration(arm_name)
        for k in range(args.problems):
            start = home if k % 4 == 0 else random_valid(arm, checker, rng)
            arm.set_joint_positions(start)
            tally.problems += 1
            seed = int(rng.integers(2**31 - 1))
            if k % 2 == 0:
                result = arm.plan_to_configuration(random_valid(arm, checker, rng), seed=seed)
            else:
                result = arm.plan_to_pose(pose_above(builtin, rng), seed=seed)
            if not result.success:
                tally.unplanned[getattr(result.status, "name", str(result.status))] += 1
                continue
            tally.planned += 1
            samples = dense_samples(np.asarray(result.path), lever, args.step)
            tally.samples += len(samples)
            invalid = [q for q in samples if not ref_checker.is_valid(q)]
            if not invalid:
                tally.clean += 1
                continue
            tally.failures.append(f"scene {scene} problem {k} ({len(invalid)} samples)")
            for q in invalid:
                for c in ref_checker.get_contacts(q, include_allowed=False):
                    if c.in_collision and c.penetration > tally.worst:
                        tally.worst = float(c.penetration)
                        tally.worst_pair = f"{c.body1}-{c.body2}"
        arm.set_joint_positions(home)
    return tally


def main(argv: list[str] | None = None) -> int:
    """Run the replays and print one line per robot."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", nargs="+", choices=list(ROBOTS), default=list(ROBOTS))
    parser.add_argument("--scenes", type=int, default=5, help="recycling scenes (seeds 0..)")
    parser.add_argument("--problems", type=int, default=20, help="problems per scene")
    parser.add_argument("--step", type=float, default=0.002, help="m of robot motion per check")
    parser.add_argument("--seed", type=int, default=0, help="seed of the problem generator")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    print(
        f"built-in plans replayed on the Menagerie models: {args.scenes} scenes x "
        f"{args.problems} problems per robot, checked every {1e3 * args.step:g} mm of motion"
    )
    header = f"{'robot':<8} {'problems':>8} {'planned':>7} {'clean':>7} {'share':>7} "
    print(header + f"{'worst (mm)':>10} {'samples':>8}  worst pair")
    for name in args.robots:
        try:
            t = replay(name, args)
        except MenagerieNotFoundError as exc:
            print(f"{name:<8} Menagerie unavailable: {exc}")
            return 1
        share = t.clean / t.planned if t.planned else float("nan")
        print(
            f"{name:<8} {t.problems:>8} {t.planned:>7} {t.clean:>7} {100 * share:6.1f}% "
            f"{1e3 * t.worst:>10.2f} {t.samples:>8}  {t.worst_pair}"
        )
        if t.unplanned:
            reasons = ", ".join(f"{n} {s}" for s, n in t.unplanned.most_common())
            print(f"         not planned: {reasons}")
        if t.failures:
            print(f"         in collision on the Menagerie model: {', '.join(t.failures)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
