"""Benchmark collision-aware teleop: the Cartesian QP's clearance constraints.

    MENAGERIE_ROOT=/path/to/menagerie uv run python scripts/bench_collision_qp.py \
        [--sequences 1000] [--robots franka iiwa14] [--seed 0]

On a busy machine the sequences can run in several processes and be merged: every
sequence draws from its own generator (seeded by ``--seed`` and its index), so the
shards together give the same numbers as one run (timings aside):

    ... bench_collision_qp.py --robots franka --shard 0/4 --save franka-0.pkl   (1/4, ...)
    ... bench_collision_qp.py --merge franka-*.pkl

Random teleop twist sequences aimed at obstacles run through ``TeleopController`` (default
``TeleopConfig``: clearance constraints on) in a kinematic SimContext over a worktop with
the recycling demo's yellow tote and one can. The sequences are split evenly over five
kinds: pushing into the worktop, into a tote wall (from inside or outside the tote), each
with and without a held can, and folding the arm onto its own links. The first four
start from a collision-free IK solution and play three 0.4 s twist segments (0.05-0.10
m/s, up to 0.5 rad/s) whose linear part points into the obstacle; the self kind starts
1-3 cm from a self-collision and gives teleop, as pose input, the EE pose of a sampled
configuration in which the robot touches itself (1.2 s). Only twist steps are timed.

Printed per robot:

* steps that end with a penetration deeper than 1 mm on a disallowed pair (the checker's
  clearance pairs, signed distance from ``mj_geomDistance``), and the deepest one;
* steps whose commanded configuration breaks a joint limit;
* the tangential part of the commanded twist achieved while the hand slides on the
  worktop (steps held back by a clearance row whose normal is vertical; mean, median);
* step times: every QP step of teleop is timed next to a plain box-QP step from the same
  state and twist (interleaved, alternating which runs first); medians over the steps in
  which a pair was near (avoidance active: OSQP) and over the others (box-QP fallback).

Nothing is asserted here; the tests assert behaviour.
"""

from __future__ import annotations

import argparse
import logging
import os
import pickle
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from mj_manipulator.collision.checker import CollisionChecker, ContactKind
from mj_manipulator.collision.proximity import ProximityQuery
from mj_manipulator.control.cartesian import CartesianController
from mj_manipulator.control.teleop import TeleopController
from mj_manipulator.core.transforms import make_pose, rotation_about
from mj_manipulator.demos import recycling
from mj_manipulator.grippers.franka import FRANKA_FINGER_LENGTH
from mj_manipulator.grippers.robotiq import ROBOTIQ_2F85_FINGER_LENGTH

PROGRESS = {"file": sys.stderr, "disable": None, "leave": False}
KINDS = ("worktop", "worktop_held", "tote", "tote_held", "self")
SEGMENTS, SEGMENT_STEPS = 3, 50
CAN_HALF_HEIGHT = 0.0615
#: Where the can waits while the hand is empty: out of the arm's reach.
PARKED = (2.0, 2.0, 0.1)
#: One can (the one the hand holds in the held kinds) and the tote.
SCENE = {"objects": {"can": 1}, "fixtures": recycling.scene["fixtures"]}
PENETRATION_LIMIT = 0.001
#: Start samples tried per sequence before it is given up.
START_TRIES = 80


@dataclass
class Stats:
    """What one robot's run measured."""

    sequences: int = 0
    skipped: int = 0
    steps: int = 0
    penetrating_steps: int = 0
    deepest: float = 0.0
    deepest_where: tuple = ()
    limit_breaks: int = 0
    tangential: list = field(default_factory=list)
    t_active: list = field(default_factory=list)
    t_plain_active: list = field(default_factory=list)
    t_fallback: list = field(default_factory=list)
    t_plain_fallback: list = field(default_factory=list)
    t_solved: list = field(default_factory=list)
    t_plain_solved: list = field(default_factory=list)
    collision_limited: int = 0
    limited_by_kind: dict = field(default_factory=dict)
    self_limited: int = 0

    def merge(self, other: Stats) -> None:
        """Add ``other``'s counts and samples (another shard of the same robot)."""
        for name, value in vars(other).items():
            mine = getattr(self, name)
            if name == "deepest":
                if value > mine:
                    self.deepest, self.deepest_where = value, other.deepest_where
            elif name == "deepest_where":
                continue
            elif isinstance(mine, dict):
                for key, count in value.items():
                    mine[key] = mine.get(key, 0) + count
            else:
                setattr(self, name, mine + value)


class TimedSteps:
    """Wraps teleop's QP step: times it next to a plain box-QP step from the same state."""

    def __init__(self, controller: CartesianController, plain: CartesianController, stats):
        self.controller, self.plain, self.stats = controller, plain, stats
        self.inner = controller.step
        self.flip = False
        self.last = None

    def __call__(self, twist, dt, frame="world", q=None, *, collision_avoidance=None):
        self.flip = not self.flip
        clock = time.perf_counter
        if self.flip:
            t0 = clock()
            self.plain.step(twist, dt, frame, q)
            t1 = clock()
            result = self.inner(twist, dt, frame, q, collision_avoidance=collision_avoidance)
            t2 = clock()
            plain, avoid = t1 - t0, t2 - t1
        else:
            t0 = clock()
            result = self.inner(twist, dt, frame, q, collision_avoidance=collision_avoidance)
            t1 = clock()
            self.plain.step(twist, dt, frame, q)
            t2 = clock()
            avoid, plain = t1 - t0, t2 - t1
        near = self.controller.near_pairs
        active = near is not None and len(near) > 0
        rows = self.controller._clearance  # did OSQP run (a row cut off the box solution)?
        s = self.stats
        (s.t_active if active else s.t_fallback).append(avoid)
        (s.t_plain_active if active else s.t_plain_fallback).append(plain)
        if rows is not None and rows.solved:
            s.t_solved.append(avoid)
            s.t_plain_solved.append(plain)
        self.last = (np.asarray(twist, float).copy(), np.asarray(q, float).copy(), result)
        return result


def _top_down(rng, tilt: float = 0.3) -> np.ndarray:
    """A rotation with the tool axis pointing down, random yaw and a small random tilt."""
    R = rotation_about([0, 0, 1], rng.uniform(-np.pi, np.pi)) @ np.diag([1.0, -1.0, -1.0])
    axis = np.array([*rng.normal(size=2), 0.0])
    return rotation_about(axis, rng.uniform(0.0, tilt)) @ R


def _random_twist(rng, direction: np.ndarray, spread: float) -> np.ndarray:
    """A twist whose linear part leans toward ``direction`` (within ``spread`` rad)."""
    d = direction / np.linalg.norm(direction)
    side = np.cross(d, rng.normal(size=3))
    side /= np.linalg.norm(side)
    angle = rng.uniform(0.1, spread)
    lin = (np.cos(angle) * d + np.sin(angle) * side) * rng.uniform(0.05, 0.10)
    ang = rng.normal(size=3)
    ang *= rng.uniform(0.0, 0.5) / np.linalg.norm(ang)
    return np.concatenate([lin, ang])


class Scene:
    """The robot, its context and the sequence generators of one benchmark run."""

    def __init__(self, robot, name: str, ctx, seed: int, stats: Stats) -> None:
        self.robot, self.name, self.ctx, self.seed, self.stats = robot, name, ctx, seed, stats
        self.rng = np.random.default_rng(seed)
        self.arm = robot.arms[name]
        self.model, self.data = robot.env.model, robot.env.data
        self.gm = robot.grasp_manager
        self.lower, self.upper = self.arm.get_joint_limits()
        self.checker = CollisionChecker.for_arm(self.arm, self.gm)
        self.probe = ProximityQuery(self.checker)
        self.top = float(robot.get_worktop_pose().pose[2, 3])
        self.centre = robot.get_worktop_pose().pose[:3, 3]
        tote = self.model.body("yellow_tote_0").id
        self.tote = self.data.xpos[tote].copy()
        self.worktop_geom = self.model.geom("worktop").id
        finger = FRANKA_FINGER_LENGTH if name == "franka" else ROBOTIQ_2F85_FINGER_LENGTH
        self.can_offset = finger + CAN_HALF_HEIGHT - 0.02
        self.tip_body = self.model.body(self.model.jnt_bodyid[self.checker.joint_ids[-1]]).name
        self.can = "can_0"
        can = self.model.body(self.can)
        self.can_qpos = self.model.jnt_qposadr[can.jntadr[0]]
        # the can body's origin is at its bottom: where its centre is in the body frame
        self.can_centre = self.model.geom_pos[can.geomadr[0]].copy()
        self.teleop = TeleopController(self.arm, ctx)
        controller = self.teleop._controller
        self.timer = TimedSteps(controller, CartesianController(self.arm), stats)
        controller.step = self.timer  # type: ignore[method-assign]
        self._folds: list[np.ndarray] | None = None

    # ------------------------------------------------------------------ starts
    def _start_q(self, T: np.ndarray, held: bool) -> np.ndarray | None:
        home = self.arm.config.home
        for q in self.arm.inverse_kinematics(T, home)[:6]:
            self._place(q, held)
            if self.checker.is_valid(q) and self._min_distance(q) > 0.01:
                return q
        return None

    def _place(self, q: np.ndarray, held: bool) -> None:
        """Arm at ``q``; the can in the hand (grasped and attached) or parked out of reach."""
        gm = self.gm
        if gm.is_attached(self.can):
            gm.detach_object(self.can)
        if self.can in gm.grasped_objects:
            gm.mark_released(self.can)
        self.arm.set_joint_positions(q)
        a = self.can_qpos
        if held:
            T = self.arm.forward_kinematics(q)
            centre = T[:3, 3] + T[:3, 2] * self.can_offset
            self.data.qpos[a : a + 3] = centre - self.can_centre
            self.data.qpos[a + 3 : a + 7] = [1.0, 0.0, 0.0, 0.0]
        else:
            self.data.qpos[a : a + 7] = [*PARKED, 1.0, 0.0, 0.0, 0.0]
        self.ctx.sync()
        if held:
            gm.mark_grasped(self.can, self.name)
            gm.attach_object(self.can, self.tip_body)

    def _min_distance(self, q: np.ndarray) -> float:
        pairs = self.probe.near_pairs(q, 0.05)
        return float(pairs.distance.min()) if len(pairs) else 0.05

    def _worktop(self, held: bool):
        rng = self.rng
        # the EE site 3-10 cm above the surface, or the can's bottom 1-4 cm above it
        lift = rng.uniform(0.07, 0.10) if held else rng.uniform(0.03, 0.10)
        p = self.centre + np.array([rng.uniform(-0.12, 0.12), rng.uniform(-0.22, 0.05), 0.0])
        p[2] = self.top + lift + (self.can_offset if held else 0.0)
        down = np.array([0.0, 0.0, -1.0])
        return make_pose(_top_down(rng), p), lambda: _random_twist(rng, down, 0.9)

    def _tote(self, held: bool):
        rng = self.rng
        lift = 0.02 if held else 0.0
        if rng.random() < 0.6:  # inside, toward one of the four walls from 9-14 cm away
            axis = int(rng.integers(2))
            sign = rng.choice([-1.0, 1.0])
            half = (0.28, 0.17)[axis]
            p = self.tote.copy()
            p[axis] += sign * (half - rng.uniform(0.09, 0.14))
            p[1 - axis] += rng.uniform(-0.3, 0.3) * (0.17, 0.28)[axis]
            p[2] = rng.uniform(0.27, 0.33) + lift
            direction = np.zeros(3)
            direction[axis] = sign
        else:  # the near wall, from the robot's side
            p = np.array([self.tote[0] + rng.uniform(-0.2, 0.2), 0.0, 0.0])
            p[1] = self.tote[1] - 0.18 - rng.uniform(0.10, 0.16)
            p[2] = rng.uniform(0.25, 0.36) + (self.can_offset if held else 0.0)
            direction = np.array([0.0, 1.0, 0.0])
        return make_pose(_top_down(rng, 0.2), p), lambda: _random_twist(rng, direction, 0.8)

    def _self(self):
        """A start near a self-collision and a pose target inside it.

        Targets are random configurations in which the robot touches itself (found once,
        by sampling); the start is the point on the joint-space line from home to
        the target where the arm is still 1-3 cm clear. Teleop then gets the target's EE
        pose (pose input, as a gizmo drag would); its IK goal folds the arm into itself.
        """
        if self._folds is None:
            self._folds = self._self_collisions()
        if not self._folds:
            return None, None
        target = self._folds[int(self.rng.integers(len(self._folds)))]
        home = self.arm.config.home
        for s in np.linspace(1.0, 0.3, 36):
            q = home + (target - home) * s
            self._place(q, False)
            if self.checker.is_valid(q) and 0.01 < self._min_distance(q) < 0.03:
                return q, self.arm.forward_kinematics(target)
        return None, None

    def _self_collisions(self, count: int = 30, samples: int = 30000) -> list[np.ndarray]:
        """Random configurations in which the robot touches itself (preferably only itself:
        the iiwa 14 reaches its own links only by folding the gripper onto link 1, next to
        the base, so there any self-contact counts). The same in every shard."""
        only, mixed = [], []
        rng = np.random.default_rng([self.seed, len(KINDS)])
        for _ in range(samples):
            q = rng.uniform(self.lower, self.upper)
            self._place(q, False)
            kinds = {c.kind for c in self.checker.get_contacts(q, include_allowed=False)}
            if ContactKind.SELF in kinds:
                (only if kinds == {ContactKind.SELF} else mixed).append(q)
                if len(only) >= count:
                    break
        found = only if len(only) >= 3 else only + mixed
        self._place(self.arm.config.home, False)
        return found

    # ------------------------------------------------------------------ runs
    def run(self, kind: str) -> bool:
        """One sequence of ``kind`` from a sampled collision-free start (False: none found)."""
        held = kind.endswith("held")
        for _ in range(START_TRIES):
            if kind == "self":
                q, twist = self._self()  # here ``twist`` is a pose target
            else:
                T, twist = self._worktop(held) if kind.startswith("worktop") else self._tote(held)
                q = self._start_q(T, held)
            if q is not None:
                break
            self.stats.skipped += 1
        else:
            self._place(self.arm.config.home, False)
            return False
        self.ctx.hold()
        try:
            self._play(kind, twist)
        finally:
            self.teleop.deactivate()
            self._place(self.arm.config.home, False)
            self.ctx.hold()
        self.stats.sequences += 1
        return True

    def _play(self, kind: str, twist) -> None:
        s, teleop, dt = self.stats, self.teleop, self.ctx.control_dt
        teleop.activate()
        for _ in range(SEGMENTS):
            v = twist() if callable(twist) else None
            for _ in range(SEGMENT_STEPS):
                self.timer.last = None
                if v is None:
                    teleop.set_target_pose(twist)
                else:
                    teleop.set_target_twist(v)
                teleop.step()
                q = teleop.q_command
                s.steps += 1
                s.limit_breaks += int(((q < self.lower) | (q > self.upper)).any())
                pairs = self.probe.near_pairs(q, 0.02)
                if len(pairs):
                    depth = -float(pairs.distance.min())
                    if depth > s.deepest:
                        s.deepest = depth
                        s.deepest_where = (kind, self._names(pairs, 0))
                    s.penetrating_steps += int(depth > PENETRATION_LIMIT)
                if teleop.limiting_factor == "collision":
                    s.collision_limited += 1
                    s.limited_by_kind[kind] = s.limited_by_kind.get(kind, 0) + 1
                    near = teleop._controller.near_pairs
                    if near is not None and len(near) and near.body1[0] >= 0 <= near.body2[0]:
                        s.self_limited += 1  # the closest row is a robot-robot pair
                    if kind.startswith("worktop"):
                        self._tangential(q, dt)

    def _names(self, pairs, k: int) -> str:
        m = self.model
        names = [
            m.geom(int(g)).name or m.body(int(m.geom_bodyid[int(g)])).name
            for g in (pairs.geom1[k], pairs.geom2[k])
        ]
        return " - ".join(names)

    def _tangential(self, q_after: np.ndarray, dt: float) -> None:
        """Achieved share of the twist's tangential part while held back by the worktop."""
        last = self.timer.last
        pairs = self.teleop._controller.near_pairs
        if last is None or pairs is None:
            return
        on_top = (pairs.geom2 == self.worktop_geom) & (np.abs(pairs.normal[:, 2]) > 0.9)
        if not on_top.any():
            return
        twist, q_before, _ = last
        n = np.array([0.0, 0.0, 1.0])
        cmd = twist[:3]
        tangent = cmd - (cmd @ n) * n
        if cmd @ n >= 0.0 or np.linalg.norm(tangent) < 0.01:
            return
        moved = self.arm.forward_kinematics(q_after)[:3, 3]
        moved = moved - self.arm.forward_kinematics(q_before)[:3, 3]
        self.stats.tangential.append(float((moved / dt) @ tangent / (tangent @ tangent)))


def _median_us(values) -> float:
    return float(np.median(values)) * 1e6 if len(values) else float("nan")


def bench_robot(name: str, sequences: int, seed: int, shard: tuple[int, int] = (0, 1)) -> Stats:
    """Run sequences ``shard[0]``, ``shard[0] + shard[1]``, ... below ``sequences`` on robot
    ``name`` (every one by default); returns what they measured."""
    if name == "franka":
        from mj_manipulator.demos.franka_setup import build_franka_robot as build
    else:
        from mj_manipulator.demos.iiwa14_setup import build_iiwa14_robot as build
    robot = build(SCENE, seed=seed)
    stats = Stats()
    with robot.session(physics=False) as ctx:
        scene = Scene(robot, name, ctx, seed, stats)
        for i in tqdm(range(shard[0], sequences, shard[1]), desc=name, **PROGRESS):
            scene.rng = np.random.default_rng([seed, i])
            scene.run(KINDS[i % len(KINDS)])
    return stats


def _shard(text: str) -> tuple[int, int]:
    k, n = (int(part) for part in text.split("/"))
    if not 0 <= k < n:
        raise argparse.ArgumentTypeError(f"shard must be K/N with 0 <= K < N, got {text}")
    return k, n


def report(name: str, s: Stats) -> None:
    """Print one robot's numbers."""
    tang = np.asarray(s.tangential)
    active, plain_active = _median_us(s.t_active), _median_us(s.t_plain_active)
    fallback, plain_fallback = _median_us(s.t_fallback), _median_us(s.t_plain_fallback)
    print(
        f"\n== {name}: {s.sequences} sequences ({s.skipped} start samples rejected), "
        f"{s.steps} steps"
    )
    print(
        f"steps with penetration > 1 mm: {s.penetrating_steps}; deepest {s.deepest * 1e3:.3f} mm "
        f"{s.deepest_where}"
    )
    print(f"joint-limit breaks: {s.limit_breaks}")
    print(f"steps held back by a clearance row: {s.collision_limited} {s.limited_by_kind}")
    print(f"  ... of them with a robot-robot pair closest: {s.self_limited}")
    if tang.size:
        print(
            f"tangential fraction sliding on the worktop: mean {tang.mean():.3f}, "
            f"median {np.median(tang):.3f}, 10th pct {np.percentile(tang, 10):.3f} "
            f"({tang.size} steps)"
        )
    print(
        f"step, pairs near (rows built): median {active:.1f} us vs plain box QP "
        f"{plain_active:.1f} us "
        f"(ratio {active / plain_active:.2f}, {len(s.t_active)} steps)"
    )
    every = _median_us(s.t_active + s.t_fallback)
    plain_every = _median_us(s.t_plain_active + s.t_plain_fallback)
    print(
        f"step, every twist step with avoidance on: median {every:.1f} us vs plain "
        f"{plain_every:.1f} us (ratio {every / plain_every:.2f})"
    )
    if s.t_solved:
        solved, plain_solved = _median_us(s.t_solved), _median_us(s.t_plain_solved)
        print(
            f"step, a clearance row cut the box solution off (OSQP ran): median {solved:.1f} us "
            f"vs plain {plain_solved:.1f} us (ratio {solved / plain_solved:.2f}, "
            f"{len(s.t_solved)} steps)"
        )
    if s.t_fallback:
        print(
            f"step, nothing near (box-QP fallback): {fallback:.1f} us vs plain "
            f"{plain_fallback:.1f} us (ratio {fallback / plain_fallback:.2f}, "
            f"{len(s.t_fallback)} steps)"
        )


def main() -> None:
    """Parse arguments and run the benchmark."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").strip().splitlines()[0])
    parser.add_argument("--sequences", type=int, default=1000)
    parser.add_argument("--robots", nargs="+", default=["franka", "iiwa14"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--shard", type=_shard, default=(0, 1), help="K/N: every Nth sequence")
    parser.add_argument("--save", help="pickle the measurements (one robot) to this file")
    parser.add_argument("--merge", nargs="+", help="report the merged pickles of shards")
    args = parser.parse_args()
    if args.merge:
        merged: dict[str, Stats] = {}
        for path in args.merge:
            with open(path, "rb") as f:
                name, stats = pickle.load(f)
            merged.setdefault(name, Stats()).merge(stats)
        for name, stats in merged.items():
            report(name, stats)
        return
    if not os.environ.get("MENAGERIE_ROOT"):
        sys.exit("set MENAGERIE_ROOT to a mujoco_menagerie checkout")
    if args.save and len(args.robots) != 1:
        sys.exit("--save takes one robot")
    logging.basicConfig(level=logging.WARNING)
    for name in args.robots:
        stats = bench_robot(name, args.sequences, args.seed, args.shard)
        report(name, stats)
        if args.save:
            with open(args.save, "wb") as f:
                pickle.dump((name, stats), f)


if __name__ == "__main__":
    main()
