"""The registry of bare-gripper setups: how to load each gripper and where its grasp site is."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mj_manipulator.core.transforms import quat_to_matrix
from mj_manipulator.grippers import franka, robotiq
from mj_manipulator.grippers._robotiq_2f85_trajectory import (
    ROBOTIQ_2F85_TRAJECTORY,
    ROBOTIQ_2F85_TRAJECTORY_JOINTS,
)
from mj_manipulator.tsr.hands import ParallelJawGripper, get_hand
from mj_manipulator.world.models import BUILTIN_2F85_TRAJECTORY, BUILTIN_2F85_TRAJECTORY_JOINTS

__all__ = ["GripperSetup", "get_gripper_setup", "gripper_setups", "register_gripper_setup"]


@dataclass(frozen=True)
class GripperSetup:
    """How to build one bare gripper for validation: spec loader, grasp site, hand, open pose.

    ``load_spec`` returns the gripper's own MjSpec (root body ``mount_body`` directly under the
    world). The validator puts a site ``site_name`` on ``mount_body`` at ``grasp_site_pos`` /
    ``grasp_site_quat`` (replacing the pose of an existing site of that name). The pads are the
    collision geoms of ``left_pad_body`` / ``right_pad_body`` (their primitive geoms when they
    have any, otherwise all of them), or the geoms named in ``left_pad_geoms`` /
    ``right_pad_geoms`` when given. ``open_qpos`` sets the mechanism joints to fully open.
    ``hand_overrides`` go to :func:`~mj_manipulator.tsr.hands.get_hand` (e.g. to try a
    different ``finger_length``).
    """

    name: str
    hand_type: str
    load_spec: Callable[[], mujoco.MjSpec]
    mount_body: str
    grasp_site_pos: tuple[float, float, float]
    grasp_site_quat: tuple[float, float, float, float]
    left_pad_body: str
    right_pad_body: str
    open_qpos: Mapping[str, float] = field(default_factory=dict)
    hand_overrides: Mapping[str, float] = field(default_factory=dict)
    site_name: str = "grasp_site"
    left_pad_geoms: tuple[str, ...] = ()
    right_pad_geoms: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty str, got {self.name!r}")
        if not callable(self.load_spec):
            raise TypeError(f"load_spec must be callable, got {type(self.load_spec).__name__}")
        pos = np.asarray(self.grasp_site_pos, dtype=float)
        quat = np.asarray(self.grasp_site_quat, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"grasp_site_pos must be 3 finite numbers, got {self.grasp_site_pos}")
        if quat.shape != (4,) or not np.isfinite(quat).all() or np.linalg.norm(quat) < 1e-9:
            raise ValueError(
                f"grasp_site_quat must be a non-zero (w, x, y, z) quaternion, "
                f"got {self.grasp_site_quat}"
            )
        object.__setattr__(self, "grasp_site_pos", tuple(float(v) for v in pos))
        object.__setattr__(self, "grasp_site_quat", tuple(float(v) for v in quat))
        object.__setattr__(self, "open_qpos", dict(self.open_qpos))
        object.__setattr__(self, "hand_overrides", dict(self.hand_overrides))
        object.__setattr__(self, "left_pad_geoms", tuple(self.left_pad_geoms))
        object.__setattr__(self, "right_pad_geoms", tuple(self.right_pad_geoms))

    def hand(self) -> ParallelJawGripper:
        """The grasp-template generator whose declared constants are being checked."""
        return get_hand(self.hand_type, **self.hand_overrides)

    def with_site_moved(self, forward: float) -> GripperSetup:
        """A copy with the grasp site moved ``forward`` metres along its own approach axis."""
        approach = quat_to_matrix(self.grasp_site_quat)[:, 2]
        pos = np.asarray(self.grasp_site_pos) + float(forward) * approach
        return dataclasses.replace(self, grasp_site_pos=tuple(pos))

    def with_hand_overrides(self, **overrides: float) -> GripperSetup:
        """A copy whose hand is built with these constructor overrides (e.g. finger_length)."""
        return dataclasses.replace(self, hand_overrides={**self.hand_overrides, **overrides})


def _franka_hand_spec(model: str) -> Callable[[], mujoco.MjSpec]:
    """Loader of the Franka hand alone (the ``hand`` entry point) from one model source."""

    def load() -> mujoco.MjSpec:
        from mj_manipulator.world.model_source import model_spec

        return model_spec("franka_emika_panda", model, entry="hand")

    return load


def _robotiq_2f85_spec(model: str) -> Callable[[], mujoco.MjSpec]:
    """Loader of the 2F-85 with its grasp site and pad friction from one model source."""
    return lambda: robotiq.load_robotiq_2f85_spec(model=model)


def _franka_setup(
    name: str, model: str, pads: tuple[tuple[str, ...], tuple[str, ...]] = ((), ())
) -> GripperSetup:
    return GripperSetup(
        name=name,
        hand_type="franka",
        load_spec=_franka_hand_spec(model),
        mount_body=franka.FRANKA_HAND_BODY,
        grasp_site_pos=(0.0, 0.0, franka.FRANKA_PALM_OFFSET_FROM_HAND),
        grasp_site_quat=(1.0, 0.0, 0.0, 0.0),
        left_pad_body="left_finger",
        right_pad_body="right_finger",
        open_qpos={
            "finger_joint1": franka.FRANKA_FINGER_TRAVEL,
            "finger_joint2": franka.FRANKA_FINGER_TRAVEL,
        },
        left_pad_geoms=pads[0],
        right_pad_geoms=pads[1],
    )


def _robotiq_2f85_setup(name: str, model: str, open_qpos: Mapping[str, float]) -> GripperSetup:
    return GripperSetup(
        name=name,
        hand_type="robotiq_2f85",
        load_spec=_robotiq_2f85_spec(model),
        mount_body=robotiq.ROBOTIQ_2F85_MOUNT_BODY,
        grasp_site_pos=(0.0, 0.0, robotiq.ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT),
        # base_mount opens the fingers along x: -90 degrees about z maps the palm's y onto it.
        grasp_site_quat=(float(np.sqrt(0.5)), 0.0, 0.0, -float(np.sqrt(0.5))),
        left_pad_body="left_pad",
        right_pad_body="right_pad",
        open_qpos=open_qpos,
    )


def _open(table: np.ndarray, joints: tuple[str, ...]) -> dict[str, float]:
    return dict(zip(joints, (float(v) for v in table[0, 1:]), strict=True))


#: The built-in Franka fingers are boxes too: only the fingertip pad boxes are the pads.
_BUILTIN_FRANKA_PADS = (
    tuple(f"left_finger_pad{k}" for k in range(1, 6)),
    tuple(f"right_finger_pad{k}" for k in range(1, 6)),
)

#: Menagerie models (``franka``, ``robotiq_2f85``) and the built-in ones (``*_builtin``).
_SETUPS: dict[str, GripperSetup] = {
    "franka": _franka_setup("franka", "menagerie"),
    "robotiq_2f85": _robotiq_2f85_setup(
        "robotiq_2f85",
        "menagerie",
        _open(ROBOTIQ_2F85_TRAJECTORY, ROBOTIQ_2F85_TRAJECTORY_JOINTS),
    ),
    "franka_builtin": _franka_setup("franka_builtin", "builtin", _BUILTIN_FRANKA_PADS),
    "robotiq_2f85_builtin": _robotiq_2f85_setup(
        "robotiq_2f85_builtin",
        "builtin",
        _open(BUILTIN_2F85_TRAJECTORY, BUILTIN_2F85_TRAJECTORY_JOINTS),
    ),
}


def gripper_setups() -> list[str]:
    """Names of the registered bare-gripper setups, sorted."""
    return sorted(_SETUPS)


def get_gripper_setup(name: str | GripperSetup) -> GripperSetup:
    """The registered setup called ``name``; a GripperSetup passes through unchanged."""
    if isinstance(name, GripperSetup):
        return name
    if not isinstance(name, str):
        raise TypeError(f"name must be a gripper name (str), got {type(name).__name__}")
    try:
        return _SETUPS[name]
    except KeyError:
        raise ValueError(
            f"unknown gripper {name!r}; known grippers: {', '.join(gripper_setups())}"
        ) from None


def register_gripper_setup(setup: GripperSetup, *, replace: bool = False) -> None:
    """Add a bare-gripper setup to the registry (``replace`` to overwrite one)."""
    if not isinstance(setup, GripperSetup):
        raise TypeError(f"setup must be a GripperSetup, got {type(setup).__name__}")
    if setup.name in _SETUPS and not replace:
        raise ValueError(f"gripper {setup.name!r} is already registered (pass replace=True)")
    _SETUPS[setup.name] = setup
