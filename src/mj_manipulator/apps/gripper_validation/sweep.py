"""Grasp templates of a hand per catalog object, their seeded samples, and the collision sweep."""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from mj_manipulator.apps.gripper_validation.geometry import measure_gripper_geometry
from mj_manipulator.apps.gripper_validation.scene import BareGripperScene
from mj_manipulator.apps.gripper_validation.setups import GripperSetup
from mj_manipulator.tsr.hands import ParallelJawGripper
from mj_manipulator.tsr.template import TSRTemplate
from mj_manipulator.world.objects import ObjectType, get_object_type

__all__ = [
    "LabelledTemplate",
    "TemplateSweep",
    "grasp_templates_for",
    "sample_template_poses",
    "sweep_object",
]


@dataclass(frozen=True)
class LabelledTemplate:
    """A grasp template with a label unique within its object (``name#k`` for repeats)."""

    label: str
    template: TSRTemplate


def grasp_templates_for(
    hand: ParallelJawGripper, object_type: str | ObjectType
) -> tuple[list[LabelledTemplate], list[str]]:
    """All grasp templates of ``hand`` for an object's shape, and the generators that gave none.

    Templates are in the object's centre frame (as the hand produces them).
    """
    obj = get_object_type(object_type)
    radius = 0.0 if obj.radius is None else obj.radius  # None only for boxes
    if obj.shape == "cylinder":
        generators = {
            "grasp_cylinder_side": lambda: hand.grasp_cylinder_side(radius, obj.height),
            "grasp_cylinder_top": lambda: hand.grasp_cylinder_top(radius, obj.height),
            "grasp_cylinder_bottom": lambda: hand.grasp_cylinder_bottom(radius, obj.height),
        }
    elif obj.shape == "box":
        h = obj.half_extents
        generators = {
            "grasp_box_face_x": lambda: hand.grasp_box_face_x(h),
            "grasp_box_face_y": lambda: hand.grasp_box_face_y(h),
            "grasp_box_top": lambda: hand.grasp_box_top(h),
            "grasp_box_bottom": lambda: hand.grasp_box_bottom(h),
        }
    elif obj.shape == "sphere":
        generators = {"grasp_sphere": lambda: hand.grasp_sphere(radius)}
    else:  # pragma: no cover - ObjectType validates its shape
        raise ValueError(f"object_type: unsupported shape {obj.shape!r}")
    labelled: list[LabelledTemplate] = []
    empty: list[str] = []
    seen: dict[str, int] = {}
    for generator_name, make in generators.items():
        templates = make()
        if not templates:
            empty.append(generator_name)
        for template in templates:
            k = seen.get(template.name, 0)
            seen[template.name] = k + 1
            labelled.append(LabelledTemplate(f"{template.name}#{k}", template))
    return labelled, empty


def sample_template_poses(
    template: TSRTemplate, object_name: str, index: int, samples: int, seed: int
) -> np.ndarray:
    """``samples`` palm poses (n, 4, 4) of a template with the object centre at the identity.

    The generator is seeded by ``(seed, object name, template index)``, so a template's samples
    do not change when other objects or templates are added or left out.
    """
    key = [int(seed), zlib.crc32(object_name.encode()), int(index)]
    return template.in_object_frame().sample_batch(np.random.default_rng(key), samples)


def _inside_object(obj: ObjectType, points: np.ndarray) -> np.ndarray:
    """Which points (n, 3), in the object's centre frame, lie inside the object."""
    if obj.shape == "cylinder":
        radial = np.hypot(points[:, 0], points[:, 1]) <= obj.radius
        return radial & (np.abs(points[:, 2]) <= 0.5 * obj.height)
    if obj.shape == "box":
        return np.all(np.abs(points) <= np.asarray(obj.half_extents), axis=1)
    return np.linalg.norm(points, axis=1) <= obj.radius


@dataclass(frozen=True)
class TemplateSweep:
    """Collision results of the sampled grasps of one template on one object."""

    object_name: str
    template: str
    samples: int
    collisions: int
    straddled: int
    worst_penetration: float = 0.0
    worst_geom: str = ""

    @property
    def passed(self) -> bool:
        """True when no sample collides and the object is between the pads in every sample."""
        return self.collisions == 0 and self.straddled == self.samples

    def line(self) -> str:
        """One human-readable summary line."""
        mark = "PASS" if self.passed else "FAIL"
        text = (
            f"[{mark}] {self.object_name} / {self.template}: "
            f"{self.collisions}/{self.samples} in collision, "
            f"object between the pads in {self.straddled}/{self.samples}"
        )
        if self.collisions:
            text += f"; worst {self.worst_penetration * 1e3:.1f} mm by {self.worst_geom}"
        return text


def sweep_object(
    setup: GripperSetup,
    hand: ParallelJawGripper,
    object_name: str,
    samples: int,
    seed: int,
) -> tuple[list[TemplateSweep], list[str]]:
    """Sweep every template of ``hand`` for one object; (sweeps, notes on empty generators)."""
    obj = get_object_type(object_name)
    templates, empty = grasp_templates_for(hand, obj)
    notes = [
        f"{object_name}: {name} gives no template (too wide for the open hand, "
        "or its faces out of the pads' reach)"
        for name in empty
    ]
    if not templates:
        return [], notes
    scene = BareGripperScene(setup, obj)
    scene.place_site(np.eye(4))
    midpoint = np.append(np.asarray(measure_gripper_geometry(scene).pad_midpoint_in_site), 1.0)
    sweeps = []
    for index, item in enumerate(templates):
        poses = sample_template_poses(item.template, object_name, index, samples, seed)
        inside = _inside_object(obj, (poses @ midpoint)[:, :3])
        collisions, worst, worst_geom = 0, 0.0, ""
        for T in poses:
            scene.place_site(T)
            contacts = scene.object_contacts()
            if contacts:
                collisions += 1
                if contacts[0].penetration > worst:
                    worst, worst_geom = contacts[0].penetration, contacts[0].label
        sweeps.append(
            TemplateSweep(
                object_name=object_name,
                template=item.label,
                samples=samples,
                collisions=collisions,
                straddled=int(np.count_nonzero(inside)),
                worst_penetration=worst,
                worst_geom=worst_geom,
            )
        )
    return sweeps, notes
