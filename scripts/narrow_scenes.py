"""Procedural narrow-passage planning problems for the Menagerie Panda (MotionBenchMaker style).

Three families, each drawn from a seed (randomised sizes, heights and obstacle positions):

* ``shelf``: a shelf unit facing the robot (yawed up to ±0.6 rad, front 0.45-0.6 m from
  the base) with two or three levels of random heights and thin (1 cm) vertical dividers
  making compartments 20-28 cm wide; the goal puts the hand 10-19 cm deep into one
  compartment, pointing in.
* ``under_table``: a table 0.45-0.6 m high over a floor, with boxes and cylinders on the
  floor under it; the goal puts the hand under the table top, between the clutter,
  pointing away from the robot or down.
* ``bookcase``: a tall bookcase (five shelves, gaps of 22-30 cm) with books standing on
  every shelf; the goal puts the hand, fingers vertical, into a gap between two books.

A problem is a start configuration (the ready pose plus noise, hand outside) and a goal
configuration (an IK solution of the goal pose), both collision-free under the planner's
checker with the fingers fully open. Obstacles are static geoms of the world body.
``generate(family, seed)`` returns a :class:`NarrowProblem` or None when the draw gave no
valid pair (the caller draws again with the next seed). Whether the goal is reachable is
for the benchmark to decide (``scripts/bench_narrow.py`` keeps problems that some planner
solves within a long timeout).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mj_manipulator.arms.franka import (
    add_franka_ee_site,
    add_franka_finger_exclude,
    create_franka_arm,
)
from mj_manipulator.planning.arm_planner import planning_context
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import menagerie_file

FAMILIES = ("shelf", "under_table", "bookcase")
PANDA_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])
FINGER_OPENING = 0.04
_BOARD = 0.02  # shelf boards (m)
_DIVIDER = 0.01  # thin dividers and back panels (m)


@dataclass
class Box:
    """A static box: centre (world), half sizes, yaw about z (rad)."""

    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float = 0.0
    kind: str = "box"  # "box" or "cylinder" (half = (radius, radius, half height))


@dataclass
class NarrowProblem:
    """One planning problem: obstacles, start and goal, and how the goal was drawn."""

    family: str
    seed: int
    obstacles: list[Box]
    floor: bool
    start: np.ndarray
    goal: np.ndarray
    goal_pose: np.ndarray
    info: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {
            "family": self.family,
            "seed": self.seed,
            "floor": self.floor,
            "obstacles": [[b.kind, list(b.centre), list(b.half), b.yaw] for b in self.obstacles],
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "goal_pose": self.goal_pose.tolist(),
            "info": self.info,
        }

    @classmethod
    def from_dict(cls, d: dict) -> NarrowProblem:
        """Inverse of :meth:`to_dict`."""
        return cls(
            family=d["family"],
            seed=int(d["seed"]),
            obstacles=[Box(tuple(c), tuple(h), float(y), k) for k, c, h, y in d["obstacles"]],
            floor=bool(d["floor"]),
            start=np.array(d["start"]),
            goal=np.array(d["goal"]),
            goal_pose=np.array(d["goal_pose"]),
            info=dict(d.get("info", {})),
        )


# ---------------------------------------------------------------------------- scenes
def _frame(yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (inward, lateral) of a structure facing the robot at angle ``yaw``."""
    inward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    lateral = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    return inward, lateral


def _panel(origin, inward, lateral, depth_mid, lat_mid, z_mid, half, yaw) -> Box:
    """A box whose centre is given in the structure's (depth, lateral, z) coordinates."""
    c = origin + depth_mid * inward + lat_mid * lateral
    return Box((float(c[0]), float(c[1]), float(z_mid)), tuple(map(float, half)), yaw)


def _hand_pose(site: np.ndarray, approach: np.ndarray, fingers: np.ndarray) -> np.ndarray:
    """Grasp-site pose: z along ``approach``, y (finger opening) along ``fingers``."""
    z = approach / np.linalg.norm(approach)
    y = fingers - z * (fingers @ z)
    y /= np.linalg.norm(y)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    T[:3, 3] = site
    return T


def _tilted(rng, v: np.ndarray, angle: float) -> np.ndarray:
    """``v`` turned by up to ``angle`` rad about a random axis."""
    axis = rng.normal(size=3)
    axis -= v * (axis @ v)
    axis /= np.linalg.norm(axis)
    a = rng.uniform(-angle, angle)
    return v * math.cos(a) + np.cross(axis, v) * math.sin(a)


def shelf_scene(rng) -> tuple[list[Box], list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
    """Shelf unit with thin dividers; returns (obstacles, goal poses to try)."""
    yaw = rng.uniform(-0.6, 0.6)
    front = rng.uniform(0.45, 0.6)
    depth = 0.32
    inward, lateral = _frame(yaw)
    origin = front * inward + rng.uniform(-0.1, 0.1) * lateral
    z0 = rng.uniform(0.05, 0.35)
    heights = rng.uniform(0.22, 0.30, size=int(rng.integers(2, 4)))
    widths = []
    while sum(widths) < 0.62:
        widths.append(rng.uniform(0.20, 0.28))
    total_w = sum(widths) + _DIVIDER * (len(widths) - 1)
    boards = [z0]
    for h in heights:
        boards.append(boards[-1] + _BOARD + h)
    top = boards[-1] + _BOARD
    obs = []
    for z in boards:  # horizontal boards, z = bottom face
        obs.append(
            _panel(origin, inward, lateral, depth / 2, 0.0, z + _BOARD / 2,
                   (depth / 2, total_w / 2 + _BOARD, _BOARD / 2), yaw)
        )  # fmt: skip
    z_mid, z_half = (z0 + top) / 2, (top - z0) / 2
    obs.append(_panel(origin, inward, lateral, depth + _DIVIDER / 2, 0.0, z_mid,
                      (_DIVIDER / 2, total_w / 2 + _BOARD, z_half), yaw))  # fmt: skip
    for side in (-1, 1):
        obs.append(_panel(origin, inward, lateral, depth / 2, side * (total_w / 2 + _BOARD / 2),
                          z_mid, (depth / 2, _BOARD / 2, z_half), yaw))  # fmt: skip
    if z0 > 0.06:  # a plinth under the lowest board
        obs.append(_panel(origin, inward, lateral, depth / 2, 0.0, z0 / 2,
                          (depth / 2, total_w / 2 + _BOARD, z0 / 2), yaw))  # fmt: skip
    edges = np.cumsum([0.0] + [w + _DIVIDER for w in widths]) - total_w / 2
    for level in range(len(heights)):
        lo = boards[level] + _BOARD
        for x in edges[1:-1]:
            obs.append(_panel(origin, inward, lateral, depth / 2, x - _DIVIDER / 2,
                              lo + heights[level] / 2,
                              (depth / 2, _DIVIDER / 2, heights[level] / 2), yaw))  # fmt: skip
    goals = []
    for level in rng.permutation(len(heights)):
        for col in rng.permutation(len(widths)):
            lat = edges[col] + widths[col] / 2 + rng.uniform(-0.01, 0.01)
            z = boards[level] + _BOARD + heights[level] / 2 + rng.uniform(-0.01, 0.01)
            site = origin + rng.uniform(0.10, 0.19) * inward + lat * lateral
            site[2] = z
            wide = widths[col] >= heights[level]
            fingers = lateral if wide else np.array([0.0, 0.0, 1.0])
            goals.append((site, _tilted(rng, inward, 0.08), fingers))
    return obs, goals


def under_table_scene(rng) -> tuple[list[Box], list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
    """Table over a floor with clutter under it; returns (obstacles, goal poses to try)."""
    height = rng.uniform(0.45, 0.6)
    near, length = rng.uniform(0.3, 0.42), rng.uniform(0.55, 0.75)
    y0, width = rng.uniform(-0.2, 0.2), rng.uniform(0.8, 1.1)
    obs = [Box((near + length / 2, y0, height - 0.015), (length / 2, width / 2, 0.015))]
    for sx in (near + 0.03, near + length - 0.03):
        for sy in (y0 - width / 2 + 0.03, y0 + width / 2 - 0.03):
            obs.append(Box((sx, sy, (height - 0.03) / 2), (0.02, 0.02, (height - 0.03) / 2)))
    clutter = []
    for _ in range(int(rng.integers(3, 7))):
        h = rng.uniform(0.06, 0.22)
        x = rng.uniform(near + 0.08, near + length - 0.05)
        y = rng.uniform(y0 - width / 2 + 0.08, y0 + width / 2 - 0.08)
        if rng.random() < 0.5:
            half = (rng.uniform(0.03, 0.08), rng.uniform(0.03, 0.08), h / 2)
            clutter.append(Box((x, y, h / 2), half, rng.uniform(-math.pi, math.pi)))
        else:
            r = rng.uniform(0.03, 0.06)
            clutter.append(Box((x, y, h / 2), (r, r, h / 2), 0.0, "cylinder"))
    obs += clutter
    goals = []
    for _ in range(12):
        x = rng.uniform(near + 0.12, near + 0.4)
        y = rng.uniform(y0 - width / 2 + 0.15, y0 + width / 2 - 0.15)
        below = max([b.centre[2] + b.half[2] for b in clutter
                     if abs(b.centre[0] - x) < b.half[0] + 0.1
                     and abs(b.centre[1] - y) < b.half[1] + 0.1] + [0.0])  # fmt: skip
        if rng.random() < 0.5:
            z = rng.uniform(max(below + 0.07, 0.1), height - 0.12)
            approach = np.array([x, y, 0.0]) / math.hypot(x, y)
            fingers = (
                np.array([0.0, 0.0, 1.0])
                if rng.random() < 0.5
                else np.cross([0.0, 0.0, 1.0], approach)
            )
        else:
            z = rng.uniform(below + 0.1, height - 0.08)
            approach = np.array([0.0, 0.0, -1.0])
            yaw = rng.uniform(-math.pi, math.pi)
            fingers = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        if z < below + 0.06 or z > height - 0.07:
            continue
        goals.append((np.array([x, y, z]), _tilted(rng, approach, 0.1), fingers))
    return obs, goals


def bookcase_scene(rng) -> tuple[list[Box], list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
    """Tall bookcase with books on its shelves; returns (obstacles, goal poses to try)."""
    yaw = rng.uniform(-0.5, 0.5)
    front = rng.uniform(0.5, 0.65)
    depth, width = 0.3, rng.uniform(0.7, 0.9)
    inward, lateral = _frame(yaw)
    origin = front * inward + rng.uniform(-0.1, 0.1) * lateral
    z = rng.uniform(0.0, 0.12)
    boards = [z]
    for _ in range(5):
        boards.append(boards[-1] + _BOARD + rng.uniform(0.22, 0.30))
    top = boards[-1] + _BOARD
    obs = []
    for b in boards:
        obs.append(_panel(origin, inward, lateral, depth / 2, 0.0, b + _BOARD / 2,
                          (depth / 2, width / 2 + _BOARD, _BOARD / 2), yaw))  # fmt: skip
    z_mid, z_half = (boards[0] + top) / 2, (top - boards[0]) / 2
    obs.append(_panel(origin, inward, lateral, depth + _DIVIDER / 2, 0.0, z_mid,
                      (_DIVIDER / 2, width / 2 + _BOARD, z_half), yaw))  # fmt: skip
    for side in (-1, 1):
        obs.append(_panel(origin, inward, lateral, depth / 2, side * (width / 2 + _BOARD / 2),
                          z_mid, (depth / 2, _BOARD / 2, z_half), yaw))  # fmt: skip
    goals = []
    for level in range(5):
        floor_z = boards[level] + _BOARD
        gap = boards[level + 1] - floor_z
        lat = -width / 2 + rng.uniform(0.0, 0.04)
        slots = []
        while lat < width / 2 - 0.03:
            if rng.random() < 0.35 and lat < width / 2 - 0.14:  # a gap for a hand
                g = rng.uniform(0.1, 0.14)
                slots.append(lat + g / 2)
                lat += g
                continue
            t = rng.uniform(0.02, 0.05)
            h = rng.uniform(0.14, min(0.22, gap - 0.03))
            d = rng.uniform(0.15, 0.26)
            obs.append(_panel(origin, inward, lateral, depth - d / 2, lat + t / 2, floor_z + h / 2,
                              (d / 2, t / 2, h / 2), yaw))  # fmt: skip
            lat += t + rng.uniform(0.0, 0.01)
        for s in slots:
            site = origin + rng.uniform(0.08, 0.16) * inward + s * lateral
            site[2] = floor_z + gap / 2 + rng.uniform(-0.01, 0.01)
            goals.append((site, _tilted(rng, inward, 0.06), np.array([0.0, 0.0, 1.0])))
    order = rng.permutation(len(goals))
    return obs, [goals[i] for i in order]


SCENES = {"shelf": shelf_scene, "under_table": under_table_scene, "bookcase": bookcase_scene}


# ---------------------------------------------------------------------------- robot
def build_env(obstacles: list[Box], floor: bool) -> Environment:
    """Menagerie Panda (fingers fully open) with the obstacles as static world geoms."""
    spec = mujoco.MjSpec.from_file(str(menagerie_file("franka_emika_panda", "panda.xml")))
    add_franka_ee_site(spec)
    add_franka_finger_exclude(spec)
    if floor:
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    for k, b in enumerate(obstacles):
        kind = mujoco.mjtGeom.mjGEOM_CYLINDER if b.kind == "cylinder" else mujoco.mjtGeom.mjGEOM_BOX
        size = [b.half[0], b.half[2], 0.0] if b.kind == "cylinder" else list(b.half)
        spec.worldbody.add_geom(
            name=f"obstacle_{k}",
            type=kind,
            size=size,
            pos=list(b.centre),
            quat=[math.cos(b.yaw / 2), 0.0, 0.0, math.sin(b.yaw / 2)],
        )
    env = Environment(spec)
    env.data.qpos[7:9] = FINGER_OPENING
    mujoco.mj_forward(env.model, env.data)
    return env


def problem_arm(problem: NarrowProblem, with_ik: str = "none"):
    """(env, arm) of a problem, the arm at the start configuration."""
    env = build_env(problem.obstacles, problem.floor)
    arm = create_franka_arm(env, with_ik=with_ik)
    arm.set_joint_positions(problem.start)
    return env, arm


def generate(family: str, seed: int, *, max_goal_tries: int = 40) -> NarrowProblem | None:
    """One problem of ``family`` from ``seed``, or None when this draw has no valid pair."""
    rng = np.random.default_rng(seed)
    obstacles, goal_poses = SCENES[family](rng)
    floor = family == "under_table"
    env = build_env(obstacles, floor)
    arm = create_franka_arm(env)
    check = planning_context(arm).checker
    lo, hi = arm.get_joint_limits()
    start = None
    for _ in range(50):
        q = np.clip(PANDA_READY + rng.normal(0.0, 0.15, 7), lo, hi)
        arm.set_joint_positions(q)
        planning_context(arm).sync()
        if check.is_valid(q):
            start = q
            break
    if start is None:
        return None
    for site, approach, fingers in goal_poses[:max_goal_tries]:
        pose = _hand_pose(site, approach, fingers)
        sols = [s for s in arm.ik_solver.solve_valid(pose, start) if check.is_valid(s)]
        if sols:
            goal = sols[int(rng.integers(min(len(sols), 4)))]
            return NarrowProblem(
                family, seed, obstacles, floor, start, np.array(goal), pose,
                {"obstacles": len(obstacles), "ik_solutions": len(sols)},
            )  # fmt: skip
    return None
