"""Choosing where a movable base (a lift, a rail) should stand so a goal is in the arm's reach.

:class:`BaseHeightChooser` samples candidate base positions, and at each counts the goal
poses the arm can reach there: an IK solution inside the limits that is collision-free with
the base at that position (held objects included). The arm rides rigidly on a
:class:`~mj_manipulator.model.linear_base.LinearBase`, so the IK of a pose with the base at
``h`` is the IK of the pose moved by ``-(h - h_now)`` along the base axis with the base where
it is; collisions are checked on a private fork with the base set to ``h``. The live data is
never written.

:meth:`BaseHeightChooser.position_for` is what a robot's ``position_base`` hook calls before
a pickup (the grasp and pregrasp poses of the nearest matching object) or a place (hand
poses over the destination): it moves the base only when the current position reaches too
few goals, and then to the nearest position that reaches nearly as many as the best one.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.core.transforms import make_pose
from mj_manipulator.skills.motion_goals import IK_TRIES, object_in_hand, placement_hand_tsrs
from mj_manipulator.skills.primitive_types import bound_context
from mj_manipulator.trajectory.plan_result import PlanResult

__all__ = ["BaseHeightChoice", "BaseHeightChooser", "BaseHeightSettings"]

logger = logging.getLogger(__name__)

#: Candidate positions closer than this (m) to the current one count as the current one.
SAME_POSITION = 1e-3

#: A goal: EE poses (world) that must all be reachable, e.g. (pregrasp, grasp).
PoseGroup = Sequence[np.ndarray]


@dataclass
class BaseHeightSettings:
    """How many positions and goals are tried, and when moving the base is worth it."""

    #: Evenly spaced candidate positions over the base's range (the current one is added).
    candidates: int = 7
    #: Goal samples (grasps or drop poses) tried at every candidate.
    samples: int = 16
    #: Stay put when the current position reaches at least this share of the best count.
    stay_fraction: float = 0.5
    #: Otherwise go to the nearest position that reaches this share of the best count.
    move_fraction: float = 0.75
    #: Speed scale of the base motion.
    speed_scale: float = 1.0


@dataclass
class BaseHeightChoice:
    """The chosen base position and the reachable-goal count of every candidate."""

    position: float
    reachable: int
    samples: int
    counts: dict[float, int] = field(default_factory=dict)

    @property
    def moves(self) -> bool:
        """True when the chosen position differs from where the base was."""
        return bool(self.counts) and self.position != next(iter(self.counts))


class BaseHeightChooser:
    """Picks positions of ``base`` from which ``arm`` reaches goal poses (see the module)."""

    def __init__(
        self,
        arm: Any,
        base: Any,
        grasp_manager: Any | None = None,
        settings: BaseHeightSettings | None = None,
    ) -> None:
        if arm.ik_solver is None:
            raise ValueError(f"arm {arm.name!r} has no IK solver")
        self.arm = arm
        self.base = base
        self.settings = settings or BaseHeightSettings()
        self._fork = arm.env.fork(share_model=True)
        self._checker = CollisionChecker(
            self._fork.model,
            self._fork.data,
            list(arm.config.joint_names),
            grasp_manager=grasp_manager if grasp_manager is not None else arm.grasp_manager,
            arm_name=arm.name,
            mode="live",
        )
        self._base_adr = int(base.joint_qpos_indices[0])

    # ------------------------------------------------------------------ queries
    def _load(self, position: float) -> None:
        live, fork = self.arm.env.data, self._fork.data
        fork.qpos[:] = live.qpos
        fork.mocap_pos[:] = live.mocap_pos
        fork.mocap_quat[:] = live.mocap_quat
        fork.qpos[self._base_adr] = position

    def is_valid_at(self, position: float, q: np.ndarray) -> bool:
        """True when the arm at ``q`` is collision-free with the base at ``position``."""
        self._load(float(position))
        return self._checker.is_valid(q)

    def arm_clear_at(self, q_base: np.ndarray) -> bool:
        """True when the arm, where it is now, is clear with the base at ``q_base[0]``."""
        return self.is_valid_at(float(q_base[0]), self.arm.get_joint_positions())

    def ik_at(self, position: float, pose: np.ndarray, q_near: np.ndarray) -> np.ndarray | None:
        """A collision-free IK solution of ``pose`` with the base at ``position``, or None."""
        shift = self.base.axis() * (position - self.base.get_position())
        moved = np.array(pose, dtype=float)
        moved[:3, 3] -= shift
        for q in self.arm.ik_solver.solve_valid(moved, q_near)[:IK_TRIES]:
            if self.is_valid_at(position, q):
                return q
        return None

    def reachable(self, position: float, goals: Sequence[PoseGroup] | Sequence[np.ndarray]) -> int:
        """How many goals (4x4 poses or groups of them) the arm reaches with the base there."""
        q_now = self.arm.get_joint_positions()
        count = 0
        for group in _groups(goals):
            q_near = q_now
            for pose in group:
                q = self.ik_at(position, pose, q_near)
                if q is None:
                    break
                q_near = q
            else:
                count += 1
        return count

    def choose(
        self, goals: Sequence[Any], rng: np.random.Generator | None = None
    ) -> BaseHeightChoice:
        """The base position to use for ``goals``: 4x4 poses, groups of them, or TSRs.

        Each TSR (anything with ``sample(rng)``) stands for ``settings.samples`` poses drawn
        from it with ``rng`` (default: a generator seeded 0).
        """
        rng = np.random.default_rng(0) if rng is None else rng
        poses: list[Any] = []
        for goal in goals:
            sample = getattr(goal, "sample", None)
            if callable(sample):
                poses.extend(sample(rng) for _ in range(self.settings.samples))
            else:
                poses.append(goal)
        groups = _groups(poses)
        current = self.base.get_position()
        cfg = self.settings
        grid = np.linspace(self.base.lower, self.base.upper, cfg.candidates)
        positions = [current] + [float(p) for p in grid if abs(p - current) > SAME_POSITION]
        counts = {p: self.reachable(p, groups) for p in positions}
        best = max(counts.values())
        here = counts[current]
        if best == 0 or here >= max(1, math.ceil(cfg.stay_fraction * best)):
            choice = current
        else:
            good = [p for p, n in counts.items() if n >= cfg.move_fraction * best]
            choice = min(good, key=lambda p: abs(p - current))
        logger.info(
            "base %r: %s reachable of %d at %s; chose %.3f",
            self.base.name,
            list(counts.values()),
            len(groups),
            [round(p, 3) for p in counts],
            choice,
        )
        return BaseHeightChoice(choice, counts[choice], len(groups), counts)

    # ------------------------------------------------------------------ goals
    def pickup_goals(self, robot: Any, object_name: str) -> list[list[np.ndarray]]:
        """(pregrasp, grasp) pose pairs sampled from the object's grasp regions."""
        gripper = self.arm.gripper
        if gripper is None:
            return []
        candidates = robot.grasp_source.get_grasps(object_name, gripper.hand_type)
        if not candidates:
            return []
        back = make_pose(translation=[0.0, 0.0, -robot.config.pregrasp_distance])
        out = []
        for k in range(self.settings.samples):
            T = candidates[k % len(candidates)].tsr.sample(robot.rng)
            out.append([T @ back, T])
        return out

    def place_goals(self, robot: Any, object_name: str, destination: str) -> list[np.ndarray]:
        """Hand poses that would put the held object at ``destination``."""
        placements = robot.grasp_source.get_placements(destination, object_name)
        if not placements:
            return []
        tsrs = placement_hand_tsrs(placements, object_in_hand(robot.env, self.arm, object_name))
        return [tsrs[k % len(tsrs)].sample(robot.rng) for k in range(self.settings.samples)]

    # ------------------------------------------------------------------ the hook
    def position_for(
        self, robot: Any, primitive: str, target: str | None, arm: str | None = None
    ) -> BaseHeightChoice | None:
        """Move the base where the goal of ``primitive`` ("pickup"/"place") is reachable.

        Never raises: a goal that cannot be worked out, or a base motion that fails, is
        logged and left to the primitive to report. Returns the choice (None: nothing tried).
        """
        if arm is not None and arm != self.arm.name:
            return None
        try:
            goals = self._goals(robot, primitive, target)
            if not goals:
                return None
            choice = self.choose(goals)
            if choice.moves:
                self.move_to(robot, choice.position)
            return choice
        except Exception:
            logger.exception("choosing the base position for %s %s failed", primitive, target)
            return None

    def _goals(self, robot: Any, primitive: str, target: str | None) -> list:
        """Goal poses of the primitive; none for a request the primitive will refuse."""
        held = robot.holding(self.arm.name)
        try:
            if primitive == "pickup" and held is None:
                objects = robot.find_objects(target)
                return self.pickup_goals(robot, objects[0]) if objects else []
            if primitive == "place" and held is not None:
                destination = robot.grasp_source.resolve_destination(target)
                return self.place_goals(robot, held, destination)
        except ValueError as exc:  # an unknown target: the primitive says so
            logger.debug("no base goals for %s %r: %s", primitive, target, exc)
        return []

    def move_to(self, robot: Any, position: float) -> bool:
        """Drive the base to ``position`` through the robot's context (arm held still)."""
        ctx = bound_context(robot)
        traj = self.base.plan_to(
            position,
            control_dt=ctx.control_dt,
            speed_scale=self.settings.speed_scale,
            is_valid=self.arm_clear_at,
        )
        result = ctx.execute(PlanResult(base_trajectory=traj))
        if not result.success:
            logger.warning("base %r to %.3f: %s", self.base.name, position, result.message)
            return False
        if ctx.physics:
            ctx.advance(0.1)  # let the servo settle before the arm plans from here
        mujoco.mj_forward(self.arm.env.model, self.arm.env.data)
        return True


def _groups(goals: Sequence[PoseGroup] | Sequence[np.ndarray]) -> list[list[np.ndarray]]:
    """Goals as groups of poses (a single 4x4 pose is a group of one)."""
    out: list[list[np.ndarray]] = []
    for goal in goals:
        out.append([np.asarray(goal)] if np.ndim(goal) == 2 else [np.asarray(p) for p in goal])
    return out
