"""Compare a hand's declared constants with the measured geometry: one Check per constant."""

from __future__ import annotations

from dataclasses import dataclass

from mj_manipulator.apps.gripper_validation.geometry import GeometryMeasurement
from mj_manipulator.tsr.hands import ParallelJawGripper

__all__ = ["CONSTANT_TOLERANCE", "Check", "geometry_checks"]

#: Largest allowed difference between a declared constant and its measured value (m).
CONSTANT_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Check:
    """One pass/fail line of a validation report."""

    name: str
    passed: bool
    message: str


def _mm(value: float) -> str:
    return f"{round(value * 1e3, 1) + 0.0:.1f} mm"  # + 0.0 turns -0.0 into 0.0


def _signed_mm(value: float) -> str:
    return f"{round(value * 1e3, 1) + 0.0:+.1f} mm"


def geometry_checks(hand: ParallelJawGripper, g: GeometryMeasurement) -> list[Check]:
    """Opening axis, housing front and the three declared constants against the measurement."""
    tol = CONSTANT_TOLERANCE
    checks = []
    sx, sy, _ = g.pad_separation_xyz
    if g.opening_axis == "y":
        checks.append(
            Check(
                "opening axis",
                True,
                f"opening axis: the pads separate along grasp_site y "
                f"({_mm(sy)}; {_mm(sx)} along x)",
            )
        )
    else:
        checks.append(
            Check(
                "opening axis",
                False,
                f"opening axis: the pads separate along grasp_site x ({_mm(sx)}), not y "
                f"({_mm(sy)}) — rotate grasp_site by 90° about its z axis",
            )
        )

    front = g.housing_front
    if abs(front) <= tol:
        checks.append(
            Check(
                "housing",
                True,
                f"housing: forward-most point {_mm(front)} from grasp_site "
                f"({g.housing_front_geom}) — the site is at the palm",
            )
        )
    elif front > 0:
        checks.append(
            Check(
                "housing",
                False,
                f"housing intrudes {_mm(front)} past grasp_site ({g.housing_front_geom}) — "
                f"move grasp_site forward by {_mm(front)}",
            )
        )
    else:
        checks.append(
            Check(
                "housing",
                False,
                f"housing: grasp_site is {_mm(-front)} ahead of the housing's forward-most point "
                f"({g.housing_front_geom}) — move grasp_site back by {_mm(-front)} to the palm",
            )
        )
    site_hint = ""
    if abs(front) > tol:
        site_hint = (
            f" (after moving grasp_site to the palm it measures {g.finger_length - front:.4f} m)"
        )

    aperture_what = "inner-face gap"
    if g.opening_axis != "y":
        aperture_what += f" (along grasp_site {g.opening_axis})"
    for name, declared, measured, what, hint in (
        ("FINGER_LENGTH", hand.finger_length, g.finger_length, "pad centre", site_hint),
        ("MAX_APERTURE", hand.max_aperture, g.max_aperture, aperture_what, ""),
        (
            "PALM_OFFSET_FROM_MOUNT",
            hand.palm_offset_from_mount,
            g.palm_offset_from_mount,
            "housing front from the mount origin",
            "",
        ),
    ):
        delta = declared - measured
        if abs(delta) <= tol:
            message = (
                f"{name}: declared {_mm(declared)}, measured {what} {_mm(measured)} "
                f"(Δ {_signed_mm(delta)})"
            )
            checks.append(Check(name, True, message))
        else:
            message = (
                f"{name}: declared {declared:.4f} m but the measured {what} is "
                f"{measured:.4f} m (off by {_signed_mm(delta)}) — set {name} = "
                f"{measured:.4f}{hint}"
            )
            checks.append(Check(name, False, message))
    return checks
