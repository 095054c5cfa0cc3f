"""Check a parallel-jaw gripper's declared constants and grasp templates against its MuJoCo model.

The check runs on the *bare* gripper: its root body becomes a mocap body (so it can be
teleported), gravity is off, the fingers are set fully open and only ``mj_forward`` is called,
so nothing ever moves by itself. Two kinds of evidence are collected:

1. Geometry, measured in the ``grasp_site`` frame (z approach, y opening) from the compiled
   collision geoms (meshes through their vertices, i.e. the convex hull MuJoCo collides with):

   * the pad centre along the approach (the measured ``FINGER_LENGTH``),
   * the gap between the pads' inner faces (the measured ``MAX_APERTURE``),
   * the forward-most point of the housing (every collision geom rigidly fixed to the root
     body, i.e. with no joint in between), which must coincide with the site: the site is the
     palm,
   * the housing front measured from the root body (the measured ``PALM_OFFSET_FROM_MOUNT``),
   * that the pads separate along the site's y axis.

2. A deterministic sweep: for every catalog object and every grasp template of the hand that
   applies to its shape, ``samples`` poses are drawn from a generator seeded by
   ``(seed, object name, template index)``; the open gripper's grasp site is teleported to each
   pose with the object's centre at the world origin, and every gripper-object contact deeper
   than ``PENETRATION_TOLERANCE`` counts as a collision. The pads' midpoint must also lie inside
   the object (the object is between the pads).

The gripper passes when every check holds: all constants within ``CONSTANT_TOLERANCE`` (1 mm)
and no sampled grasp in collision.

Modules: ``setups`` (the registry of bare-gripper setups), ``scene`` (the bare gripper on a
mocap body), ``geometry`` (the measurements), ``sweep`` (grasp templates and the collision
sweep), ``checks`` (declared constants against measurements) and ``report``
(:func:`validate_gripper` and its :class:`ValidationReport`).
"""

from mj_manipulator.apps.gripper_validation.checks import CONSTANT_TOLERANCE, Check
from mj_manipulator.apps.gripper_validation.geometry import (
    GeometryMeasurement,
    geom_support,
    measure_gripper_geometry,
)
from mj_manipulator.apps.gripper_validation.report import ValidationReport, validate_gripper
from mj_manipulator.apps.gripper_validation.scene import (
    PENETRATION_TOLERANCE,
    BareGripperScene,
    GraspContact,
)
from mj_manipulator.apps.gripper_validation.setups import (
    GripperSetup,
    get_gripper_setup,
    gripper_setups,
    register_gripper_setup,
)
from mj_manipulator.apps.gripper_validation.sweep import (
    LabelledTemplate,
    TemplateSweep,
    grasp_templates_for,
    sample_template_poses,
)

__all__ = [
    "CONSTANT_TOLERANCE",
    "PENETRATION_TOLERANCE",
    "BareGripperScene",
    "Check",
    "GeometryMeasurement",
    "GraspContact",
    "GripperSetup",
    "LabelledTemplate",
    "TemplateSweep",
    "ValidationReport",
    "geom_support",
    "get_gripper_setup",
    "grasp_templates_for",
    "gripper_setups",
    "measure_gripper_geometry",
    "register_gripper_setup",
    "sample_template_poses",
    "validate_gripper",
]
