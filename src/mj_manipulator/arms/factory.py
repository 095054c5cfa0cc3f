"""Shared machinery of the robot factories: one description per robot, one builder."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from mj_manipulator.arms.eaik_solver import KinematicsNotDecomposableError, MuJoCoEAIKSolver
from mj_manipulator.arms.numerical_ik import NumericalIKSolver
from mj_manipulator.core.config import ArmConfig, KinematicLimits
from mj_manipulator.model.arm import Arm

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.core.protocols import Gripper, IKSolver
    from mj_manipulator.world.environment import Environment

logger = logging.getLogger(__name__)

#: Accepted ``with_ik`` strings.
IK_MODES = ("auto", "eaik", "numerical", "none")


@dataclass(frozen=True)
class ArmDescription:
    """Robot-specific facts a factory needs, by the names used in the robot's own MJCF."""

    name: str
    joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    home: np.ndarray
    default_ee_site: str
    #: 7-DOF only: joint index EAIK locks (measured coverage, see the robot module).
    locked_joint_index: int | None = None
    #: False when EAIK is known not to decompose the arm ("auto" goes numerical at once).
    analytic: bool = True
    #: Added to the error when the default EE site is missing (e.g. which helper adds it).
    missing_site_hint: str = ""

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for field_name in ("velocity_limits", "acceleration_limits", "home"):
            value = np.asarray(getattr(self, field_name), dtype=float)
            if value.shape != (n,):
                raise ValueError(f"{field_name} must have {n} entries, got {value.shape}")
        if len(self.actuator_names) != n:
            raise ValueError(f"actuator_names must have {n} entries")


def resolve_ik_mode(with_ik: Any) -> str:
    """Normalise ``with_ik``: True -> "auto", False -> "none", strings checked."""
    if with_ik is True:
        return "auto"
    if with_ik is False or with_ik is None:
        return "none"
    if not isinstance(with_ik, str):
        raise TypeError(f"with_ik must be one of {IK_MODES} or a bool, got {with_ik!r}")
    mode = with_ik.lower()
    if mode not in IK_MODES:
        raise ValueError(f"with_ik must be one of {IK_MODES} or a bool, got {with_ik!r}")
    return mode


def arm_base_body_id(arm: Arm) -> int:
    """Id of the body the arm's first joint is mounted on (the IK base frame)."""
    model = arm.model
    return int(model.body_parentid[model.jnt_bodyid[arm.joint_ids[0]]])


def make_ik_solver(
    arm: Arm,
    mode: str,
    *,
    locked_joint_index: int | None = None,
    analytic: bool = True,
    tcp_offset: np.ndarray | None = None,
    ik_kwargs: dict | None = None,
) -> IKSolver | None:
    """IK solver for ``arm`` according to ``mode`` ("auto", "eaik", "numerical", "none")."""
    mode = resolve_ik_mode(mode)
    if mode == "none":
        return None
    common = {
        "model": arm.model,
        "data": arm.data,
        "joint_ids": list(arm.joint_ids),
        "joint_qpos_indices": arm.joint_qpos_indices,
        "ee_site_id": arm.ee_site_id,
        "base_body_id": arm_base_body_id(arm),
        "joint_limits": arm.get_joint_limits(),
        "tcp_offset": tcp_offset,
    }
    kwargs = dict(ik_kwargs or {})
    if mode == "numerical" or (mode == "auto" and not analytic):
        return NumericalIKSolver(**common, **kwargs)
    try:
        if arm.dof == 7 and locked_joint_index is not None:
            kwargs.setdefault("fixed_joint_index", locked_joint_index)
        return MuJoCoEAIKSolver(**common, **kwargs)
    except KinematicsNotDecomposableError:
        if mode == "eaik":
            raise
        logger.info("arm %r does not decompose for EAIK; using numerical IK", arm.name)
        return NumericalIKSolver(**common)


def build_arm(
    env: Environment,
    description: ArmDescription,
    *,
    ee_site: str | None = None,
    with_ik: Any = "auto",
    tcp_offset: np.ndarray | None = None,
    gripper: Gripper | None = None,
    grasp_manager: Any | None = None,
    prefix: str = "",
    ik_kwargs: dict | None = None,
) -> Arm:
    """Build the generic Arm for ``description``; names get ``prefix`` prepended.

    With a prefix (a model attached as ``spec.attach(child, prefix="left/")``) the joint,
    actuator and EE-site names are looked up as ``prefix + name`` and the arm is named
    after the prefix ("left"); without one it is named after the robot.
    """
    if not isinstance(prefix, str):
        raise TypeError(f"prefix must be a string, got {type(prefix).__name__}")
    mode = resolve_ik_mode(with_ik)
    site = description.default_ee_site if ee_site is None else ee_site
    if not isinstance(site, str) or not site:
        raise ValueError(f"ee_site must be a non-empty site name, got {ee_site!r}")
    if (
        site == description.default_ee_site
        and description.missing_site_hint
        and mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_SITE, prefix + site) < 0
    ):
        raise ValueError(
            f"no site named {prefix + site!r} in the model; {description.missing_site_hint}"
        )
    config = ArmConfig(
        name=_arm_name(description.name, prefix),
        joint_names=[prefix + n for n in description.joint_names],
        actuator_names=_existing_actuators(
            env.model, [prefix + n for n in description.actuator_names]
        ),
        kinematic_limits=KinematicLimits(
            velocity=np.array(description.velocity_limits, dtype=float),
            acceleration=np.array(description.acceleration_limits, dtype=float),
        ),
        ee_site=prefix + site,
        tcp_offset=tcp_offset,
        home=np.array(description.home, dtype=float),
    )
    arm = Arm(env, config, gripper=gripper, grasp_manager=grasp_manager)
    arm.ik_solver = make_ik_solver(
        arm,
        mode,
        locked_joint_index=description.locked_joint_index,
        analytic=description.analytic,
        tcp_offset=config.tcp_offset,
        ik_kwargs=ik_kwargs,
    )
    return arm


def _arm_name(robot_name: str, prefix: str) -> str:
    """The robot's name, or the prefix without its trailing separator ("left/" -> "left")."""
    stripped = prefix.rstrip("/_-.:")
    return stripped if stripped else robot_name


def _existing_actuators(model: mujoco.MjModel, names: list[str]) -> list[str] | None:
    """``names`` when all exist in the model, else None (a kinematic-only model)."""
    missing = [n for n in names if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) < 0]
    if missing:
        logger.debug("actuators %s not in the model; the arm is kinematic-only", missing)
        return None
    return names


def arm_factory(description: ArmDescription, name: str, doc: str):
    """A ``create_<robot>_arm(env, *, ee_site, with_ik, ...)`` function for one description.

    Every bundled robot module builds its factory with this, so the keyword interface
    (``ee_site``, ``with_ik``, ``tcp_offset``, ``gripper``, ``grasp_manager``, ``prefix``,
    ``ik_kwargs``) is defined once, in :func:`build_arm`.
    """

    def create(
        env: Environment,
        *,
        ee_site: str | None = None,
        with_ik: Any = "auto",
        tcp_offset: np.ndarray | None = None,
        gripper: Gripper | None = None,
        grasp_manager: Any | None = None,
        prefix: str = "",
        ik_kwargs: dict | None = None,
    ) -> Arm:
        return build_arm(
            env,
            description,
            ee_site=ee_site,
            with_ik=with_ik,
            tcp_offset=tcp_offset,
            gripper=gripper,
            grasp_manager=grasp_manager,
            prefix=prefix,
            ik_kwargs=ik_kwargs,
        )

    create.__name__ = create.__qualname__ = name
    create.__doc__ = doc
    return create
