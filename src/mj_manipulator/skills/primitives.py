"""Pick, place and go-home with recovery, on top of planning, IK and an ExecutionContext.

Each primitive is a sequence of stages (choose grasps, plan, approach, grasp, lift, ...).
Any stage can fail; a failure is recorded as an :class:`AttemptRecord` with the stage and
the reason, the robot is backed out to a safe state (release what it should not hold,
retreat along the approach), and the next candidate (grasp, object, arm) is tried. No
exception from a planner, IK solver or retimer escapes a primitive: it becomes a failed
attempt. A primitive reports success only when the world agrees (the object is really
between the fingers after a grasp; really inside the container after a place).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from mj_manipulator.core.transforms import pose_inverse
from mj_manipulator.skills.motion_goals import (
    GraspGoal,
    first_valid_ik,
    object_in_hand,
    placement_hand_tsrs,
    verified_grasp_goals,
)
from mj_manipulator.skills.primitive_steps import (
    StageError,
    arm_order,
    execute_path,
    line_path,
    plan_to_goals,
    try_retreat,
)
from mj_manipulator.skills.primitive_types import (
    AttemptRecord,
    PrimitiveConfig,
    PrimitiveResult,
    bound_context,
)
from mj_manipulator.skills.primitive_types import ManipulationRobot as Robot

logger = logging.getLogger(__name__)


# ---------------------------------------------------------------------------- pickup
def _grasp_plans(robot: Robot, arm_name: str, object_name: str) -> list[GraspGoal]:
    """Sampled grasps whose pregrasp IK is valid and whose straight approach is feasible."""
    arm, cfg = robot.arms[arm_name], robot.config
    if arm.gripper is None:
        raise StageError("grasps", f"arm {arm_name!r} has no gripper")
    hand_type = arm.gripper.hand_type
    candidates = robot.grasp_source.get_grasps(object_name, hand_type)
    if not candidates:
        raise StageError("grasps", f"no grasp template fits {object_name} for {hand_type}")
    rng = robot.rng

    def pick(k: int):  # the first template first, then templates at random
        cand = candidates[int(rng.integers(len(candidates)))] if k else candidates[0]
        return cand.tsr, cand.template

    plans, reachable = verified_grasp_goals(
        arm,
        robot.collision_checker(arm_name).is_valid,
        pick,
        samples=cfg.grasp_samples,
        max_goals=cfg.grasp_goals,
        pregrasp_distance=cfg.pregrasp_distance,
        rng=rng,
    )
    if not plans:
        raise StageError(
            "grasps",
            f"none of {reachable} reachable pregrasps of {object_name} has a free approach",
        )
    return plans


def _pickup_object(robot: Robot, arm_name: str, object_name: str) -> None:
    """One full pick of one object with one arm; raises StageError on any failure."""
    ctx = bound_context(robot)
    cfg = robot.config
    plans = _grasp_plans(robot, arm_name, object_name)
    path, index = plan_to_goals(robot, arm_name, [p.q_pregrasp for p in plans], "plan_to_pregrasp")
    plan = plans[index]
    execute_path(robot, arm_name, path, cfg.transit_speed_scale, "move_to_pregrasp")
    execute_path(robot, arm_name, plan.approach, cfg.approach_speed_scale, "approach")
    held = ctx.arm(arm_name).grasp(object_name)
    if held != object_name:
        ctx.arm(arm_name).release()
        execute_path(robot, arm_name, plan.approach[::-1], cfg.approach_speed_scale, "back_off")
        raise StageError("grasp", f"{object_name} not between both fingers after closing")
    try:
        lift = line_path(robot, arm_name, [0, 0, 1], cfg.lift_height, "lift", allow_partial=True)
        execute_path(robot, arm_name, lift, cfg.approach_speed_scale, "lift")
    except StageError:
        ctx.arm(arm_name).release()
        raise
    if robot.holding(arm_name) != object_name or not robot.gripper_has(arm_name, object_name):
        ctx.arm(arm_name).release()
        raise StageError("lift", f"{object_name} slipped out during the lift")


def pickup(robot: Robot, target: str | None = None, *, arm: str | None = None) -> PrimitiveResult:
    """Pick up ``target`` (instance or type name; None = any object on the worktop)."""
    ctx = bound_context(robot)
    t0, sim0 = time.perf_counter(), ctx.time
    result = PrimitiveResult(False, "pickup")
    try:
        objects = robot.find_objects(target)
    except ValueError as exc:
        result.reason = str(exc)
        return result
    if not objects:
        result.reason = f"no object matching {target!r} on the worktop"
        return result
    free_arms = [a for a in arm_order(robot, arm, None) if robot.holding(a) is None]
    if not free_arms:
        result.reason = "every arm is already holding something; place it first"
        return result
    for object_name in objects:
        for arm_name in arm_order(robot, arm, object_name):
            if arm_name not in free_arms:
                continue
            for _ in range(robot.config.max_grasp_rounds):
                if ctx.is_estopped:
                    result.reason = "E-stop engaged"
                    return _finish(robot, result, t0, sim0)
                try:
                    _pickup_object(robot, arm_name, object_name)
                except StageError as fail:
                    _record(result, "pickup", fail.stage, fail.reason, object_name, arm_name)
                    _recover(robot, arm_name, fail.stage)
                    if fail.stage == "grasps":
                        break  # resampling grasps of the same object will not help
                    continue
                except Exception as exc:
                    _record(result, "pickup", "error", repr(exc), object_name, arm_name)
                    logger.exception("pickup of %s crashed; recovering", object_name)
                    _recover(robot, arm_name, "error")
                    continue
                result.success = True
                result.object_name, result.arm = object_name, arm_name
                return _finish(robot, result, t0, sim0)
    result.reason = result.attempts[-1].reason if result.attempts else "no attempt possible"
    _go_home_quietly(robot, arm)
    return _finish(robot, result, t0, sim0)


# ---------------------------------------------------------------------------- place
def _place_goals(
    robot: Robot, arm_name: str, object_name: str, destination: str
) -> list[np.ndarray]:
    """Collision-free arm goals over ``destination``: clear drop spots first, then nearest."""
    arm, cfg, env = robot.arms[arm_name], robot.config, robot.env
    placements = robot.grasp_source.get_placements(destination, object_name)
    if not placements:
        raise StageError("placements", f"{object_name} does not fit {destination}")
    T_object_ee = object_in_hand(env, arm, object_name)
    ee_tsrs = placement_hand_tsrs(placements, T_object_ee)
    is_valid = robot.collision_checker(arm_name).is_valid
    q_now = arm.get_joint_positions()
    T_ee_object = pose_inverse(T_object_ee)
    occupied = _contents_xy(robot, destination, object_name)
    scored = []
    for k in range(cfg.place_samples):
        tsr = ee_tsrs[k % len(ee_tsrs)]
        T = tsr.sample(robot.rng)
        q = first_valid_ik(arm, is_valid, T, q_now)
        if q is not None:
            drop_xy = (T @ T_ee_object)[:2, 3]
            crowding = _crowding(drop_xy, occupied, cfg.drop_spacing)
            scored.append((crowding, float(np.linalg.norm(q - q_now)), q))
    if not scored:
        raise StageError("placements", f"no collision-free IK over {destination}")
    # Drop where nothing lies yet (objects dropped onto a pile can stack above the rim),
    # then prefer the goals nearest in joint space.
    scored.sort(key=lambda s: (s[0], s[1]))
    return [q for _, _, q in scored[: cfg.place_goals]]


def _contents_xy(robot: Robot, destination: str, exclude: str) -> np.ndarray:
    """Horizontal positions of the objects already inside ``destination`` (a container)."""
    env = robot.env
    if destination not in env.object_names():
        return np.zeros((0, 2))
    inside = [
        n
        for n in env.active_objects()
        if n != exclude
        and env.object_type(n).is_graspable
        and env.object_in_container(n, destination)
    ]
    return np.array([env.get_object_pose(n)[:2, 3] for n in inside]).reshape(-1, 2)


def _crowding(xy: np.ndarray, occupied: np.ndarray, spacing: float) -> float:
    """How much a drop at ``xy`` overlaps objects already there (0 = clear by ``spacing``)."""
    if occupied.shape[0] == 0:
        return 0.0
    nearest = float(np.min(np.linalg.norm(occupied - xy, axis=1)))
    return max(0.0, spacing - nearest)


def _verify_placed(robot: Robot, object_name: str, destination: str) -> bool:
    env = robot.env
    if destination in env.object_names():
        return bool(
            env.object_in_container(object_name, destination, robot.config.container_margin)
        )
    return robot.on_surface(object_name, destination)


def place(
    robot: Robot, destination: str | None = None, *, arm: str | None = None
) -> PrimitiveResult:
    """Put the held object at ``destination`` (container or surface; instance or type name)."""
    ctx = bound_context(robot)
    t0, sim0 = time.perf_counter(), ctx.time
    result = PrimitiveResult(False, "place")
    holding = [(a, robot.holding(a)) for a in arm_order(robot, arm, None)]
    held = [(a, o) for a, o in holding if o is not None]
    if not held:
        result.reason = "not holding anything"
        return result
    arm_name, object_name = held[0]
    result.arm, result.object_name = arm_name, object_name
    try:
        dest = robot.grasp_source.resolve_destination(destination)
    except ValueError as exc:
        result.reason = str(exc)
        return result
    result.destination = dest
    cfg = robot.config
    for _ in range(cfg.max_place_rounds):
        if ctx.is_estopped:
            result.reason = "E-stop engaged"
            return _finish(robot, result, t0, sim0)
        try:
            goals = _place_goals(robot, arm_name, object_name, dest)
            path, _ = plan_to_goals(robot, arm_name, goals, "plan_to_place")
            execute_path(robot, arm_name, path, cfg.transit_speed_scale, "transport")
        except StageError as fail:
            _record(result, "place", fail.stage, fail.reason, object_name, arm_name)
            if robot.holding(arm_name) is None or not robot.gripper_has(arm_name, object_name):
                ctx.arm(arm_name).release()
                result.reason = f"{object_name} was dropped: {fail.reason}"
                return _finish(robot, result, t0, sim0)
            if fail.stage in ("plan_to_place", "placements"):
                # A different start often unlocks a placement: carry the object home first.
                _go_home_quietly(robot, arm_name)
            continue
        except Exception as exc:
            _record(result, "place", "error", repr(exc), object_name, arm_name)
            logger.exception("place of %s crashed; retrying", object_name)
            continue
        ctx.arm(arm_name).release()
        ctx.advance(cfg.settle_time if ctx.physics else 0.0)
        try_retreat(robot, arm_name, cfg.retreat_height)
        if _verify_placed(robot, object_name, dest):
            result.success = True
        else:
            pose = robot.env.get_object_pose(object_name)[:3, 3].round(3).tolist()
            result.reason = f"{object_name} released but not inside {dest} (at {pose})"
            _record(result, "place", "verify", result.reason, object_name, arm_name)
        return _finish(robot, result, t0, sim0)
    result.reason = result.attempts[-1].reason if result.attempts else "placement failed"
    return _finish(robot, result, t0, sim0)


# ---------------------------------------------------------------------------- go home
def go_home(robot: Robot, *, arm: str | None = None) -> PrimitiveResult:
    """Plan and move every arm (or one) to its home configuration; retreat first if stuck."""
    ctx = bound_context(robot)
    t0, sim0 = time.perf_counter(), ctx.time
    result = PrimitiveResult(True, "go_home")
    for arm_name in arm_order(robot, arm, None):
        home = robot.home_configuration(arm_name)
        if np.max(np.abs(robot.arms[arm_name].get_joint_positions() - home)) < 1e-3:
            continue
        for round_ in range(2):
            try:
                path, _ = plan_to_goals(robot, arm_name, [home], "plan_home")
                execute_path(robot, arm_name, path, robot.config.transit_speed_scale, "go_home")
                break
            except StageError as fail:
                _record(result, "go_home", fail.stage, fail.reason, None, arm_name)
                if round_ == 0:
                    try_retreat(robot, arm_name, robot.config.retreat_height)
        else:
            result.success = False
            result.arm = arm_name
            result.reason = result.attempts[-1].reason
    return _finish(robot, result, t0, sim0)


# ---------------------------------------------------------------------------- recovery
def _record(result: PrimitiveResult, primitive: str, stage: str, reason: str, obj, arm) -> None:
    logger.info("%s %s failed at %s: %s", primitive, obj or "", stage, reason)
    result.attempts.append(AttemptRecord(primitive, stage, reason, obj, arm))


def _recover(robot: Robot, arm_name: str, stage: str) -> None:
    """Back out after a failed pickup stage: open the hand if nothing is held, retreat."""
    ctx = bound_context(robot)
    try:
        ctx.hold()
        if robot.holding(arm_name) is None:
            gripper = robot.arms[arm_name].gripper
            if gripper is not None and gripper.get_position() > 0.05:
                ctx.arm(arm_name).release()
        if stage not in ("grasps", "plan_to_pregrasp"):
            try_retreat(robot, arm_name, robot.config.retreat_height)
    except Exception:
        logger.exception("recovery on %s failed", arm_name)


def _go_home_quietly(robot: Robot, arm: str | None) -> None:
    try:
        go_home(robot, arm=arm)
    except Exception:
        logger.exception("go_home after a failed pickup crashed")


def _finish(robot: Robot, result: PrimitiveResult, t0: float, sim0: float) -> PrimitiveResult:
    ctx = bound_context(robot)
    result.wall_time = time.perf_counter() - t0
    result.sim_time = ctx.time - sim0
    robot.record_result(result)
    return result


__all__ = [
    "AttemptRecord",
    "PrimitiveConfig",
    "PrimitiveResult",
    "go_home",
    "pickup",
    "place",
]
