"""Grasp templates for two-finger parallel-jaw grippers.

Palm frame (the end-effector frame of every template): origin at the palm (the forward-most
point of the housing), z = approach, y = finger opening, x = y × z. The pad centres sit
``finger_length`` along +z, their inner faces ``max_aperture / 2`` either side along ±y when
fully open.

Object frames: origin at the object's centre. Cylinder: axis along object z, ``height`` is the
full height. Box: ``half_extents`` along object x, y, z. Sphere: ``radius``.

Depth is the distance from the palm to the object's centre along the approach. It always
keeps ``palm_clearance`` between the palm and the object. For round contact (cylinder side,
sphere) the object's centre line must fall on the pads (within ``pad_half_length`` of the pad
centre); for flat contact (box faces, the wall of a cylinder grasped from its top or bottom)
the pad centre must lie on the squeezed faces, at least ``min(pad_half_length, half depth)``
inside their edge.

Freedoms. Where the grasp may turn about an axis through the object (cylinder side: about the
axis; cylinder top/bottom: spin about the axis; sphere: any direction in an elevation band)
the depth is one fixed value, because a TSR cannot combine a free rotation with a translation
along the rotated approach. Box grasps and cylinder top/bottom grasps carry the whole depth
range; box grasps also slide along the face (the pads stay on it).

Objects wider than ``max_aperture - aperture_clearance`` across the squeezed direction get no
template: the method returns an empty list and logs why (so callers can try every template of
an object and keep what fits).
"""

from __future__ import annotations

import logging

import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.core.transforms import make_pose
from mj_manipulator.tsr.template import TSRTemplate

__all__ = ["ParallelJawGripper"]

logger = logging.getLogger(__name__)

_AXES = np.eye(3)
_FULL_TURN = (-np.pi, np.pi)
_BW_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


def _palm_rotation(approach: np.ndarray, opening: np.ndarray) -> np.ndarray:
    """Rotation whose columns are the palm axes x = y × z, y = opening, z = approach."""
    R = np.empty((3, 3))
    R[:, 1] = opening
    R[:, 2] = approach
    R[:, 0] = np.cross(opening, approach)
    return R


def _bounds(**ranges) -> np.ndarray:
    """6x2 bounds from keyword ranges over x, y, z, roll, pitch, yaw (others zero)."""
    Bw = np.zeros((6, 2))
    for key, (lo, hi) in ranges.items():
        Bw[_BW_NAMES.index(key)] = (lo, hi)
    return Bw


class ParallelJawGripper:
    """A parallel-jaw gripper that produces grasp :class:`TSRTemplate` lists for primitives.

    Subclasses for real hands set the class constants; the constructor arguments override them.
    """

    #: Palm to the pad centre along the approach (m).
    FINGER_LENGTH: float | None = None
    #: Inner-face gap between the pads when fully open (m).
    MAX_APERTURE: float | None = None
    #: Distance from the gripper's XML root body to the palm along the approach (m).
    PALM_OFFSET_FROM_MOUNT: float = 0.0
    #: Pad width along palm x (m).
    PAD_WIDTH: float = 0.02
    #: Half of the pad length along the approach (m).
    PAD_HALF_LENGTH: float = 0.01
    #: Axis of the root-body frame along which the fingers open ("x" or "y"; z is the approach).
    OPENING_AXIS_IN_MOUNT: str = "y"
    #: Extra palm clearance for flat faces (m): parts beside the fingers that reach ahead of
    #: the palm (the 2F-85 spring links) must clear a face that spans under them.
    FACE_CLEARANCE: float = 0.0
    #: Registry key / display name.
    NAME: str = "parallel_jaw"

    def __init__(
        self,
        finger_length: float | None = None,
        max_aperture: float | None = None,
        *,
        palm_offset_from_mount: float | None = None,
        pad_width: float | None = None,
        pad_half_length: float | None = None,
        palm_clearance: float = 0.005,
        aperture_clearance: float = 0.004,
    ) -> None:
        if finger_length is None:
            finger_length = self.FINGER_LENGTH
        if max_aperture is None:
            max_aperture = self.MAX_APERTURE
        if finger_length is None or max_aperture is None:
            raise TypeError("finger_length and max_aperture are required for a generic gripper")
        self.finger_length = check.positive(finger_length, "finger_length")
        self.max_aperture = check.positive(max_aperture, "max_aperture")
        if palm_offset_from_mount is None:
            palm_offset_from_mount = self.PALM_OFFSET_FROM_MOUNT
        self.palm_offset_from_mount = check.non_negative(
            palm_offset_from_mount, "palm_offset_from_mount"
        )
        self.pad_width = check.positive(
            self.PAD_WIDTH if pad_width is None else pad_width, "pad_width"
        )
        self.pad_half_length = check.positive(
            self.PAD_HALF_LENGTH if pad_half_length is None else pad_half_length, "pad_half_length"
        )
        self.palm_clearance = check.non_negative(palm_clearance, "palm_clearance")
        self.aperture_clearance = check.non_negative(aperture_clearance, "aperture_clearance")
        if self.aperture_clearance >= self.max_aperture:
            raise ValueError(
                f"aperture_clearance ({self.aperture_clearance}) must be below max_aperture "
                f"({self.max_aperture})"
            )

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(finger_length={self.finger_length:.4f}, "
            f"max_aperture={self.max_aperture:.4f})"
        )

    # ------------------------------------------------------------------ geometry helpers
    @property
    def usable_aperture(self) -> float:
        """Widest object (m) the open fingers clear with ``aperture_clearance`` to spare."""
        return self.max_aperture - self.aperture_clearance

    def fits(self, width: float) -> bool:
        """True when an object ``width`` wide across the fingers fits between the open pads."""
        return float(width) <= self.usable_aperture

    def T_mount_palm(self) -> np.ndarray:
        """Palm pose in the gripper's root-body frame (z approach, y along the opening axis)."""
        if self.OPENING_AXIS_IN_MOUNT == "y":
            R = np.eye(3)
        elif self.OPENING_AXIS_IN_MOUNT == "x":
            R = _palm_rotation(_AXES[2], _AXES[0])
        else:
            raise ValueError(
                f"OPENING_AXIS_IN_MOUNT must be 'x' or 'y', got {self.OPENING_AXIS_IN_MOUNT!r}"
            )
        return make_pose(R, [0.0, 0.0, self.palm_offset_from_mount])

    def pad_positions(self, T_world_palm, aperture: float | None = None) -> np.ndarray:
        """World positions (2, 3) of the two pad inner-face centres (+y pad first) at ``aperture``
        (default fully open)."""
        T = np.asarray(T_world_palm, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"T_world_palm must be 4x4, got shape {T.shape}")
        half = 0.5 * (self.max_aperture if aperture is None else float(aperture))
        centre = T[:3, 3] + self.finger_length * T[:3, 2]
        return np.array([centre + half * T[:3, 1], centre - half * T[:3, 1]])

    def _too_wide(self, width: float, what: str) -> bool:
        if self.fits(width):
            return False
        logger.info(
            "%s: %s is %.4f m wide, more than the usable aperture %.4f m; no template",
            type(self).__name__,
            what,
            width,
            self.usable_aperture,
        )
        return True

    def round_depth_range(self, radius: float) -> tuple[float, float] | None:
        """Allowed palm-to-centre depths for round contact, or None when the pads cannot reach."""
        lo = max(radius + self.palm_clearance, self.finger_length - self.pad_half_length)
        hi = self.finger_length + self.pad_half_length
        return (lo, hi) if lo <= hi else None

    def flat_depth_range(self, half_depth: float) -> tuple[float, float] | None:
        """Allowed palm-to-centre depths for flat faces spanning ±``half_depth`` along z."""
        slack = half_depth - min(self.pad_half_length, half_depth)
        clearance = self.palm_clearance + self.FACE_CLEARANCE
        lo = max(half_depth + clearance, self.finger_length - slack)
        hi = self.finger_length + slack
        return (lo, hi) if lo <= hi else None

    def _round_depth(self, radius: float, depth: float | None, what: str) -> float | None:
        if depth is not None:
            depth = check.positive(depth, "depth")
            if depth < radius + self.palm_clearance:
                raise ValueError(
                    f"depth {depth} puts the palm inside the {what} "
                    f"(needs >= radius + palm_clearance = {radius + self.palm_clearance})"
                )
            return depth
        span = self.round_depth_range(radius)
        if span is None:
            logger.info("%s: the pads cannot reach the centre of the %s", type(self).__name__, what)
            return None
        return max(self.finger_length, span[0])

    def _flat_span(self, half_depth: float, what: str) -> tuple[float, float] | None:
        span = self.flat_depth_range(half_depth)
        if span is None:
            logger.info("%s: the pads cannot reach the faces of the %s", type(self).__name__, what)
        return span

    def _info(self, **extra) -> dict:
        return {"hand": self.NAME, **extra}

    # ------------------------------------------------------------------ cylinders
    def grasp_cylinder_side(
        self, radius: float, height: float, *, depth: float | None = None
    ) -> list[TSRTemplate]:
        """Side grasps: approach towards the axis from any direction, fingers across the diameter.

        Two templates (the two finger orientations). Free: rotation about the axis (full turn)
        and a slide along the axis keeping the pads on the cylinder. ``depth`` (palm to axis)
        defaults to centring the axis on the pads, pushed out for palm clearance.
        """
        radius = check.positive(radius, "radius")
        height = check.positive(height, "height")
        if self._too_wide(2.0 * radius, "cylinder diameter"):
            return []
        d = self._round_depth(radius, depth, "cylinder")
        if d is None:
            return []
        slide = max(0.5 * height - 0.5 * self.pad_width, 0.0)
        templates = []
        for flip in (1.0, -1.0):
            R = _palm_rotation(-_AXES[0], flip * _AXES[1])
            templates.append(
                TSRTemplate(
                    np.eye(4),
                    make_pose(R, [d, 0.0, 0.0]),
                    _bounds(z=(-slide, slide), yaw=_FULL_TURN),
                    name="cylinder_side",
                    info=self._info(depth=d, width=2.0 * radius),
                )
            )
        return templates

    def grasp_cylinder_top(self, radius: float, height: float) -> list[TSRTemplate]:
        """Top grasp: approach down the axis (-z), fingers across the diameter, free spin and
        the full depth range."""
        return self._cylinder_end(radius, height, from_top=True)

    def grasp_cylinder_bottom(self, radius: float, height: float) -> list[TSRTemplate]:
        """Bottom grasp: approach up the axis (+z), fingers across the diameter, free spin and
        the full depth range."""
        return self._cylinder_end(radius, height, from_top=False)

    def _cylinder_end(self, radius: float, height: float, *, from_top: bool) -> list[TSRTemplate]:
        radius = check.positive(radius, "radius")
        height = check.positive(height, "height")
        if self._too_wide(2.0 * radius, "cylinder diameter"):
            return []
        span = self._flat_span(0.5 * height, "cylinder")
        if span is None:
            return []
        lo, hi = span
        sign = 1.0 if from_top else -1.0
        R = _palm_rotation(-sign * _AXES[2], _AXES[1])
        z_range = (lo, hi) if from_top else (-hi, -lo)
        return [
            TSRTemplate(
                np.eye(4),
                make_pose(R),
                _bounds(z=z_range, yaw=_FULL_TURN),
                name="cylinder_top" if from_top else "cylinder_bottom",
                info=self._info(depth_range=(lo, hi), width=2.0 * radius),
            )
        ]

    # ------------------------------------------------------------------ boxes
    def grasp_box_face_x(self, half_extents) -> list[TSRTemplate]:
        """Approach either x face (along ∓x), fingers squeezing across y; slide along z."""
        return self._box(half_extents, approach_axis=0, squeeze_axis=1, sides=(1.0, -1.0))

    def grasp_box_face_y(self, half_extents) -> list[TSRTemplate]:
        """Approach either y face (along ∓y), fingers squeezing across x; slide along z."""
        return self._box(half_extents, approach_axis=1, squeeze_axis=0, sides=(1.0, -1.0))

    def grasp_box_top(self, half_extents) -> list[TSRTemplate]:
        """Approach the +z face downwards, fingers across x or across y; slide along the other."""
        h = check.positive_vector(half_extents, "half_extents", 3)
        return self._box(h, 2, 0, sides=(1.0,)) + self._box(h, 2, 1, sides=(1.0,))

    def grasp_box_bottom(self, half_extents) -> list[TSRTemplate]:
        """Approach the -z face upwards, fingers across x or across y; slide along the other."""
        h = check.positive_vector(half_extents, "half_extents", 3)
        return self._box(h, 2, 0, sides=(-1.0,)) + self._box(h, 2, 1, sides=(-1.0,))

    def _box(self, half_extents, approach_axis: int, squeeze_axis: int, sides) -> list[TSRTemplate]:
        h = check.positive_vector(half_extents, "half_extents", 3)
        names = "xyz"
        if self._too_wide(2.0 * h[squeeze_axis], f"box across {names[squeeze_axis]}"):
            return []
        span = self._flat_span(h[approach_axis], "box")
        if span is None:
            return []
        lo, hi = span
        third = 3 - approach_axis - squeeze_axis
        slide = max(h[third] - 0.5 * self.pad_width, 0.0)
        templates = []
        for side in sides:
            face = ("+" if side > 0 else "-") + names[approach_axis]
            for flip in (1.0, -1.0):
                R = _palm_rotation(-side * _AXES[approach_axis], flip * _AXES[squeeze_axis])
                templates.append(
                    TSRTemplate(
                        make_pose(R),
                        np.eye(4),
                        _bounds(x=(-slide, slide), z=(-hi, -lo)),
                        name=f"box_face_{face}_across_{names[squeeze_axis]}",
                        info=self._info(depth_range=(lo, hi), width=2.0 * h[squeeze_axis]),
                    )
                )
        return templates

    # ------------------------------------------------------------------ spheres
    def grasp_sphere(
        self,
        radius: float,
        *,
        elevation: tuple[float, float] = (0.0, np.pi / 2),
        depth: float | None = None,
    ) -> list[TSRTemplate]:
        """Grasps aimed at the centre from any azimuth, approach elevation within ``elevation``
        (0 = horizontal, π/2 = straight down), any spin about the approach; fixed depth."""
        radius = check.positive(radius, "radius")
        lo_el, hi_el = (float(v) for v in elevation)
        if not (-np.pi / 2 <= lo_el <= hi_el <= np.pi / 2):
            raise ValueError(
                f"elevation must satisfy -pi/2 <= low <= high <= pi/2, got {elevation}"
            )
        if self._too_wide(2.0 * radius, "sphere diameter"):
            return []
        d = self._round_depth(radius, depth, "sphere")
        if d is None:
            return []
        # Zero displacement: palm on -x, approaching along +x. Roll spins about the approach,
        # pitch raises the palm (approach tilts down), yaw turns about the vertical.
        R = _palm_rotation(_AXES[0], _AXES[1])
        return [
            TSRTemplate(
                np.eye(4),
                make_pose(R, [-d, 0.0, 0.0]),
                _bounds(roll=_FULL_TURN, pitch=(lo_el, hi_el), yaw=_FULL_TURN),
                name="sphere",
                info=self._info(depth=d, width=2.0 * radius),
            )
        ]
