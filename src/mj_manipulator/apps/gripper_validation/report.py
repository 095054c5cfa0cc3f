"""Run the whole validation of one gripper and summarise it as a ValidationReport."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mj_manipulator.apps.gripper_validation.checks import (
    CONSTANT_TOLERANCE,
    Check,
    geometry_checks,
)
from mj_manipulator.apps.gripper_validation.geometry import (
    GeometryMeasurement,
    measure_gripper_geometry,
)
from mj_manipulator.apps.gripper_validation.scene import BareGripperScene
from mj_manipulator.apps.gripper_validation.setups import GripperSetup, get_gripper_setup
from mj_manipulator.apps.gripper_validation.sweep import TemplateSweep, sweep_object
from mj_manipulator.world.objects import get_object_type, object_types

__all__ = ["ValidationReport", "validate_gripper"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ValidationReport:
    """Everything :func:`validate_gripper` found; ``passed`` is the overall verdict."""

    gripper: str
    hand_type: str
    samples: int
    seed: int
    geometry: GeometryMeasurement
    checks: tuple[Check, ...]
    sweeps: tuple[TemplateSweep, ...]
    skipped: tuple[str, ...] = ()

    @property
    def total_samples(self) -> int:
        """Number of sampled grasps across all templates."""
        return sum(s.samples for s in self.sweeps)

    @property
    def total_collisions(self) -> int:
        """Number of sampled grasps in which the gripper penetrates the object."""
        return sum(s.collisions for s in self.sweeps)

    @property
    def total_straddled(self) -> int:
        """Number of sampled grasps with the object between the pads."""
        return sum(s.straddled for s in self.sweeps)

    @property
    def passed(self) -> bool:
        """True when every geometry check and every template sweep passed."""
        return all(c.passed for c in self.checks) and all(s.passed for s in self.sweeps)

    def check(self, name: str) -> Check:
        """The geometry check called ``name`` (e.g. ``"FINGER_LENGTH"``)."""
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check named {name!r}; checks: {[c.name for c in self.checks]}")

    def failures(self) -> list[str]:
        """Messages of the failed checks, then the failed template sweeps."""
        return [c.message for c in self.checks if not c.passed] + [
            s.line() for s in self.sweeps if not s.passed
        ]

    def result_line(self) -> str:
        """The closing ``RESULT: PASS ✓ — …`` or ``RESULT: FAIL ✗ — …`` line."""
        n, hit = self.total_samples, self.total_collisions
        if self.passed:
            return (
                f"RESULT: PASS ✓ — {hit}/{n} grasps in collision, declared FINGER_LENGTH "
                f"within {CONSTANT_TOLERANCE * 1e3:.0f} mm of the measured pad centre, declared "
                f"MAX_APERTURE within {CONSTANT_TOLERANCE * 1e3:.0f} mm of the measured "
                "inner-face gap"
            )
        problems = [f"{hit}/{n} grasps in collision"]
        if self.total_straddled != n:
            problems.append(f"object outside the pads in {n - self.total_straddled}/{n}")
        problems += [f"{c.name} wrong" for c in self.checks if not c.passed]
        return "RESULT: FAIL ✗ — " + ", ".join(problems)

    def to_text(self) -> str:
        """The human summary printed by ``scripts/validate_gripper.py``."""
        lines = [
            f"Gripper {self.gripper!r} (hand type {self.hand_type!r})",
            "Geometry, fully open, in the grasp_site frame:",
        ]
        lines += [f"  [{'PASS' if c.passed else 'FAIL'}] {c.message}" for c in self.checks]
        lines.append(f"Grasp sweep ({self.samples} samples per template, seed {self.seed}):")
        lines += [f"  {s.line()}" for s in self.sweeps]
        lines += [f"  [note] {s}" for s in self.skipped]
        lines.append(self.result_line())
        return "\n".join(lines)


def validate_gripper(
    name: str | GripperSetup,
    *,
    samples: int = 50,
    seed: int = 0,
    objects: Sequence[str] | None = None,
) -> ValidationReport:
    """Measure a bare gripper's geometry, compare it with its hand's declared constants and
    sweep sampled grasps of every template over catalog objects (default: every graspable one).
    """
    setup = get_gripper_setup(name)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples must be a positive integer, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if objects is None:
        objects = object_types("graspable")
    elif isinstance(objects, str):
        raise TypeError("objects must be a sequence of object type names, not one str")
    objects = [get_object_type(o).name for o in objects]

    hand = setup.hand()
    scene = BareGripperScene(setup)
    geometry = measure_gripper_geometry(scene)
    checks = geometry_checks(hand, geometry)
    sweeps: list[TemplateSweep] = []
    notes: list[str] = []
    for object_name in objects:
        found, skipped = sweep_object(setup, hand, object_name, int(samples), int(seed))
        sweeps += found
        notes += skipped
    report = ValidationReport(
        gripper=setup.name,
        hand_type=setup.hand_type,
        samples=int(samples),
        seed=int(seed),
        geometry=geometry,
        checks=tuple(checks),
        sweeps=tuple(sweeps),
        skipped=tuple(notes),
    )
    logger.info("%s: %s", setup.name, report.result_line())
    return report
