"""Goal generation nodes: grasp/pregrasp TSRs for an object, placement TSRs for a destination."""

from __future__ import annotations

import logging

from mj_manipulator.bt.base import ManipulationNode, NodeError
from mj_manipulator.core.transforms import make_pose
from mj_manipulator.skills.motion_goals import (
    object_in_hand,
    placement_hand_tsrs,
    verified_grasp_goals,
)
from mj_manipulator.skills.primitive_types import ManipulationRobot
from mj_manipulator.tsr import TSR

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
        regions = [c.tsr for c in candidates]
        if self.verify_approach:
            grasp_tsrs, pregrasp_tsrs = self._verified_grasps(regions, distance, object_name)
            kind = "verified grasp poses"
        else:
            grasp_tsrs = regions
            back = make_pose(translation=[0.0, 0.0, -distance])
            pregrasp_tsrs = [t.with_end_effector_offset(back) for t in regions]
            kind = "grasp TSRs"
        self.write("object", object_name)
        self.write("grasp_tsrs", grasp_tsrs)
        self.write("pregrasp_tsrs", pregrasp_tsrs)
        return f"{len(grasp_tsrs)} {kind} for {object_name}"

    def _verified_grasps(
        self, regions: list[TSR], distance: float, object_name: str
    ) -> tuple[list[TSR], list[TSR]]:
        """Point TSRs of sampled grasps with a valid pregrasp IK and a feasible approach."""
        samples = int(self.config_value(self.samples, "samples"))
        max_goals = int(self.config_value(self.max_goals, "max_goals"))
        goals, reachable = verified_grasp_goals(
            self.arm,
            self.robot.collision_checker(self.arm_name).is_valid,
            lambda k: (regions[k % len(regions)], ""),
            samples=samples,
            max_goals=max_goals,
            pregrasp_distance=distance,
            rng=self.robot.rng,
        )
        if not goals:
            raise NodeError(
                f"none of {samples} sampled grasps of {object_name} has a reachable pregrasp "
                f"and a free approach ({reachable} pregrasps reachable)"
            )
        grasps = [TSR.from_pose(g.T_grasp) for g in goals]
        pregrasps = [TSR.from_pose(g.T_pregrasp) for g in goals]
        return grasps, pregrasps


def resolve_destination(robot: ManipulationRobot, destination: str | None) -> str:
    """Destination instance for a container/surface instance name, a type name, or None.

    :meth:`CatalogGraspSource.resolve_destination` with its ValueError turned into NodeError.
    """
    try:
        return robot.grasp_source.resolve_destination(destination)
    except ValueError as exc:
        raise NodeError(str(exc)) from exc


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
        tsrs = placement_hand_tsrs(placements, object_in_hand(robot.env, arm, held))
        self.write("place_tsrs", tsrs)
        return f"{len(tsrs)} placement TSR(s) for {held} at {dest}"


__all__ = ["GenerateGrasps", "GeneratePlaceTSRs", "resolve_destination"]
