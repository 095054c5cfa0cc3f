"""Goal generation nodes: grasp/pregrasp TSRs for an object, placement TSRs for a destination."""

from __future__ import annotations

import logging

import numpy as np

from mj_manipulator.bt.base import ManipulationNode, NodeError
from mj_manipulator.core.transforms import make_pose, pose_inverse
from mj_manipulator.planning.cartesian_path import plan_cartesian_path
from mj_manipulator.tsr import TSR
from mj_manipulator.tsr.placements import object_tsr_to_ee_tsr

logger = logging.getLogger(__name__)


class GenerateGrasps(ManipulationNode):
    """Choose the object to pick and write its grasp TSRs and pregrasp TSRs.

    Reads ``target`` (instance name, type name, or None/unset for the nearest graspable
    object on the worktop). Writes ``object`` (the chosen instance), ``grasp_tsrs`` (hand
    poses at the grasp) and ``pregrasp_tsrs`` (the hand backed off ``pregrasp_distance``
    along its approach axis, hand z); entry ``i`` of both lists belong together, so a
    straight move of that distance along hand z from a pose of ``pregrasp_tsrs[i]`` lands
    in ``grasp_tsrs[i]``.

    With ``verify_approach`` (default) the node samples ``samples`` grasps from the
    object's grasp regions and keeps up to ``max_goals`` whose pregrasp has a
    collision-free IK solution and whose straight approach is collision-free and on one IK
    branch; it writes those as point TSRs, nearest (in joint space) first, and fails if
    none survive. Without it, it writes the whole grasp regions and their offset copies:
    cheaper, but the approach can then hit something the planner never checked.
    """

    reads = ("target",)
    writes = ("object", "grasp_tsrs", "pregrasp_tsrs")

    def __init__(
        self,
        ns: str,
        name: str | None = None,
        *,
        pregrasp_distance: float | str = "pregrasp_distance",
        verify_approach: bool = True,
        samples: int | str = "grasp_samples",
        max_goals: int | str = "grasp_goals",
    ) -> None:
        super().__init__(ns, name)
        if not isinstance(pregrasp_distance, str) and not pregrasp_distance >= 0:
            raise ValueError(f"pregrasp_distance must be >= 0 (m), got {pregrasp_distance!r}")
        for arg, value in (("samples", samples), ("max_goals", max_goals)):
            if not isinstance(value, str) and (not isinstance(value, int) or value < 1):
                raise ValueError(f"{arg} must be an int >= 1 or a PrimitiveConfig field name")
        self.pregrasp_distance = pregrasp_distance
        self.verify_approach = bool(verify_approach)
        self.samples = samples
        self.max_goals = max_goals

    def run(self) -> str:
        """Resolve the object and write the TSR lists."""
        for k in ("object", "grasp_tsrs", "pregrasp_tsrs"):
            self.write(k, None)
        robot, arm = self.robot, self.arm
        target = self.read("target", None)
        try:
            objects = robot.find_objects(target)
        except ValueError as exc:
            raise NodeError(str(exc)) from exc
        if not objects:
            raise NodeError(f"no object matching {target!r} on the worktop")
        object_name = objects[0]
        gripper = arm.gripper
        if gripper is None:
            raise NodeError(f"arm {self.arm_name!r} has no gripper")
        candidates = robot.grasp_source.get_grasps(object_name, gripper.hand_type)
        if not candidates:
            raise NodeError(f"no grasp template fits {object_name} for {gripper.hand_type}")
        distance = self.config_value(self.pregrasp_distance, "pregrasp_distance")
        back = make_pose(translation=[0.0, 0.0, -distance])
        regions = [c.tsr for c in candidates]
        if self.verify_approach:
            grasp_tsrs, pregrasp_tsrs = self._verified_grasps(regions, back, object_name)
            kind = "verified grasp poses"
        else:
            grasp_tsrs = regions
            pregrasp_tsrs = [t.with_end_effector_offset(back) for t in regions]
            kind = "grasp TSRs"
        self.write("object", object_name)
        self.write("grasp_tsrs", grasp_tsrs)
        self.write("pregrasp_tsrs", pregrasp_tsrs)
        return f"{len(grasp_tsrs)} {kind} for {object_name}"

    def _verified_grasps(
        self, regions: list[TSR], back: np.ndarray, object_name: str
    ) -> tuple[list[TSR], list[TSR]]:
        """Point TSRs of sampled grasps with a valid pregrasp IK and a feasible approach."""
        robot, arm = self.robot, self.arm
        samples = int(self.config_value(self.samples, "samples"))
        max_goals = int(self.config_value(self.max_goals, "max_goals"))
        checker = robot.collision_checker(self.arm_name)
        rng = robot.rng
        q_now = arm.get_joint_positions()
        reachable: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
        for k in range(samples):
            T_grasp = regions[k % len(regions)].sample(rng)
            T_pregrasp = T_grasp @ back
            for q in arm.ik_solver.solve_valid(T_pregrasp, q_now)[:3]:
                if checker.is_valid(q):
                    cost = float(np.linalg.norm(q - q_now))
                    reachable.append((cost, q, T_grasp, T_pregrasp))
                    break
        reachable.sort(key=lambda r: r[0])
        grasps: list[TSR] = []
        pregrasps: list[TSR] = []
        for _, q_pregrasp, T_grasp, T_pregrasp in reachable:
            if len(grasps) >= max_goals:
                break
            approach = plan_cartesian_path(
                arm,
                [arm.forward_kinematics(q_pregrasp), T_grasp],
                q_start=q_pregrasp,
                is_valid=checker.is_valid,
            )
            if approach.success:
                grasps.append(TSR.from_pose(T_grasp))
                pregrasps.append(TSR.from_pose(T_pregrasp))
        if not grasps:
            raise NodeError(
                f"none of {samples} sampled grasps of {object_name} has a reachable pregrasp "
                f"and a free approach ({len(reachable)} pregrasps reachable)"
            )
        return grasps, pregrasps


def resolve_destination(robot, destination: str | None) -> str:
    """Destination instance for a container/surface instance name, a type name, or None."""
    available = robot.grasp_source.list_destinations()
    if destination is None:
        if not available:
            raise NodeError("no destination in the scene (no container or surface)")
        return available[0]
    if destination in available:
        return destination
    env = robot.env
    for name in available:
        if name in env.object_names() and env.object_type_name(name) == destination:
            return name
    raise NodeError(f"unknown destination {destination!r}; destinations: {available}")


class GeneratePlaceTSRs(ManipulationNode):
    """Write hand TSRs that put the held object at the destination.

    Reads ``destination`` (container or surface, instance or type name; None/unset for the
    first one in the scene) and ``held`` (falls back to what the robot says the arm holds).
    Fails when nothing is held or the object is no longer between the fingers. Writes
    ``place_tsrs``: the destination's object-pose TSRs carried to the hand through the
    current object-in-hand transform.
    """

    reads = ("destination",)
    writes = ("place_tsrs", "held")

    def run(self) -> str:
        """Resolve destination and held object, and write the hand TSRs."""
        self.write("place_tsrs", None)
        robot, arm, arm_name = self.robot, self.arm, self.arm_name
        held = self.read("held", None) or robot.holding(arm_name)
        if held is None:
            raise NodeError(f"arm {arm_name!r} is not holding anything")
        if robot.holding(arm_name) != held or not robot.gripper_has(arm_name, held):
            raise NodeError(f"{held} is no longer between the fingers of {arm_name!r}")
        self.write("held", held)
        dest = resolve_destination(robot, self.read("destination", None))
        try:
            placements = robot.grasp_source.get_placements(dest, held)
        except ValueError as exc:
            raise NodeError(str(exc)) from exc
        if not placements:
            raise NodeError(f"{held} does not fit {dest}")
        T_object_ee = pose_inverse(robot.env.get_object_pose(held)) @ arm.get_ee_pose()
        tsrs = [object_tsr_to_ee_tsr(p.tsr, T_object_ee) for p in placements]
        self.write("place_tsrs", tsrs)
        return f"{len(tsrs)} placement TSR(s) for {held} at {dest}"


__all__ = ["GenerateGrasps", "GeneratePlaceTSRs", "resolve_destination"]
