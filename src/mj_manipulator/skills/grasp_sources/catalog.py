"""CatalogGraspSource: grasps from the object catalog's shapes and the gripper's hand type.

Object poses in the environment use the catalog convention (origin at the centre of the
bottom face, z up); the hand templates use the object's geometric centre. This module is
where the two meet: every template is shifted by the catalog object's centre before it is
instantiated on a live pose.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from mj_manipulator.core.transforms import make_pose
from mj_manipulator.scenarios.footprint import footprint_of_type
from mj_manipulator.tsr import TSR
from mj_manipulator.tsr.hands import get_hand
from mj_manipulator.tsr.placements import RestingPose, drop_zone, stable_placements

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.tsr.template import TSRTemplate
    from mj_manipulator.world.environment import Environment
    from mj_manipulator.world.objects import ObjectType

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class GraspCandidate:
    """One grasp TSR (end-effector poses, world frame) for one object instance."""

    object_name: str
    template: str
    tsr: TSR


@dataclass(frozen=True)
class PlacementCandidate:
    """One placement TSR on the OBJECT pose (catalog frame, world) at a destination."""

    destination: str
    kind: str
    tsr: TSR


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle objects can be set down on (pose at the surface centre)."""

    name: str
    pose: np.ndarray
    half_extents: tuple[float, float]
    margin: float = 0.03


@dataclass
class GraspSourceConfig:
    """Which templates to use and how far to stay from edges and rims."""

    side_grasp_min_height: float = 0.03
    use_top_grasps: bool = True
    use_bottom_grasps: bool = False
    drop_clearance: tuple[float, float] = (0.03, 0.08)
    drop_margin: float = 0.02
    surface_clearance: tuple[float, float] = (0.002, 0.01)
    hand_overrides: dict = field(default_factory=dict)


class CatalogGraspSource:
    """Grasp and placement TSRs for the catalog objects of an Environment."""

    def __init__(
        self,
        env: Environment,
        *,
        surfaces: list[Surface] | None = None,
        config: GraspSourceConfig | None = None,
    ) -> None:
        self.env = env
        self.surfaces = {s.name: s for s in (surfaces or [])}
        self.config = config or GraspSourceConfig()

    # ------------------------------------------------------------------ lookups
    def resolve_objects(self, target: str | None) -> list[str]:
        """Active graspable instances named by an instance name, a type name, or None (all)."""
        env = self.env
        graspable = [n for n in env.active_objects() if env.object_type(n).is_graspable]
        if target is None:
            return graspable
        if not isinstance(target, str) or not target:
            raise ValueError(f"target must be an object or type name, got {target!r}")
        if target in env.object_names():
            if not env.object_type(target).is_graspable:
                raise ValueError(f"target {target!r} is a {env.object_type(target).category}")
            return [target] if env.is_active(target) else []
        types = {env.object_type_name(n) for n in env.object_names()}
        if target in types:
            return [n for n in graspable if env.object_type_name(n) == target]
        raise ValueError(
            f"unknown target {target!r}; object types: {sorted(types)}, active objects: {graspable}"
        )

    def resolve_destination(self, destination: str | None) -> str:
        """The destination instance named by an instance name, a type name, or None (the first).

        Raises ValueError when the scene has no destination or none matches.
        """
        available = self.list_destinations()
        if destination is None:
            if not available:
                raise ValueError("no destination in the scene (no container or surface)")
            return available[0]
        if destination in available:
            return destination
        env = self.env
        for name in available:
            if name in env.object_names() and env.object_type_name(name) == destination:
                return name
        raise ValueError(f"unknown destination {destination!r}; destinations: {available}")

    def list_destinations(self, *, include_objects: bool = False) -> list[str]:
        """Active containers, registered surfaces, and (if asked) other graspable objects."""
        env = self.env
        out = [n for n in env.active_objects() if env.object_type(n).is_container]
        out += list(self.surfaces)
        if include_objects:
            out += [n for n in env.active_objects() if env.object_type(n).is_graspable]
        return out

    # ------------------------------------------------------------------ grasps
    def grasp_templates(self, object_type: ObjectType, hand_type: str) -> list[TSRTemplate]:
        """Templates for one object type, expressed in the catalog object frame."""
        hand = get_hand(hand_type, **self.config.hand_overrides)
        geom = object_type.grasp_geometry()
        cfg = self.config
        templates: list[TSRTemplate] = []
        radius = 0.0 if geom.radius is None else geom.radius  # None only for boxes
        if geom.shape == "cylinder":
            templates += hand.grasp_cylinder_side(radius, geom.height)
            if cfg.use_top_grasps:
                templates += hand.grasp_cylinder_top(radius, geom.height)
            if cfg.use_bottom_grasps:
                templates += hand.grasp_cylinder_bottom(radius, geom.height)
        elif geom.shape == "box":
            templates += hand.grasp_box_face_x(geom.half_extents)
            templates += hand.grasp_box_face_y(geom.half_extents)
            if cfg.use_top_grasps:
                templates += hand.grasp_box_top(geom.half_extents)
            if cfg.use_bottom_grasps:
                templates += hand.grasp_box_bottom(geom.half_extents)
        elif geom.shape == "sphere":
            templates += hand.grasp_sphere(radius)
        shift = make_pose(translation=geom.center)
        return [_shift(t, shift) for t in templates]

    def get_grasps(self, object_name: str, hand_type: str) -> list[GraspCandidate]:
        """World-frame grasp TSRs for an instance name or for every active instance of a type."""
        out = []
        for name in self.resolve_objects(object_name):
            T_world_object = self.env.get_object_pose(name)
            for template in self.grasp_templates(self.env.object_type(name), hand_type):
                out.append(
                    GraspCandidate(name, template.name, template.instantiate(T_world_object))
                )
        return out

    # ------------------------------------------------------------------ placements
    def get_placements(self, destination: str, object_name: str) -> list[PlacementCandidate]:
        """Object-pose TSRs for putting ``object_name`` at ``destination`` (container/surface)."""
        env = self.env
        if object_name not in env.object_names():
            raise ValueError(f"object_name: unknown object {object_name!r}")
        obj = env.object_type(object_name)
        footprint = footprint_of_type(obj, 0.0, 0.0, 0.0).bounding_radius
        if destination in self.surfaces:
            surface = self.surfaces[destination]
            rest = RestingPose(np.eye(3), 0.0, footprint, "upright")
            tsrs = stable_placements(
                surface.pose,
                surface.half_extents,
                rest,
                margin=surface.margin,
                clearance=self.config.surface_clearance,
            )
            return [PlacementCandidate(destination, "surface", t) for t in tsrs]
        if destination not in env.object_names():
            raise ValueError(
                f"unknown destination {destination!r}; destinations: {self.list_destinations()}"
            )
        if not env.is_active(destination):
            raise ValueError(f"destination {destination!r} is not in the scene (hidden)")
        container = env.object_type(destination)
        opening = container.opening
        if opening is None:
            raise ValueError(
                f"destination {destination!r} is a {container.category}, not a container; "
                f"destinations: {self.list_destinations()}"
            )
        T_world_container = env.get_object_pose(destination)
        T_world_opening = T_world_container @ make_pose(
            translation=[opening.center[0], opening.center[1], 0.0]
        )
        tsrs = drop_zone(
            T_world_opening,
            opening.inner_half_extents[:2],
            opening.rim_height,
            object_radius=footprint,
            object_bottom=0.0,
            clearance=self.config.drop_clearance,
            margin=self.config.drop_margin,
        )
        return [PlacementCandidate(destination, "drop", t) for t in tsrs]


def _shift(template: TSRTemplate, T_catalog_centre: np.ndarray) -> TSRTemplate:
    """A template re-expressed for object poses given in the catalog (bottom-centre) frame."""
    from mj_manipulator.tsr.template import TSRTemplate as _Template

    return _Template(
        T_catalog_centre @ template.T_object_w,
        template.Tw_e,
        template.Bw,
        name=template.name,
        info=template.info,
    )
