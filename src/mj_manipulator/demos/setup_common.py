"""Pieces shared by the bundled robot setups: a worktop table and a tabletop RobotBase."""

from __future__ import annotations

import logging
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.scenarios import (
    Scenario,
    ScenarioSpec,
    WorktopPose,
    apply_scene,
    list_scenarios,
    load_scenario,
    parse_scene,
    pool_sizes,
)
from mj_manipulator.skills.robot import RobotBase

logger = logging.getLogger(__name__)

#: Name of the box geom whose top face is the worktop.
WORKTOP_GEOM = "worktop"


def add_worktop_table(
    spec: mujoco.MjSpec,
    centre: tuple[float, float, float],
    size: tuple[float, float],
    *,
    name: str = WORKTOP_GEOM,
) -> None:
    """Add a static table whose top face (the worktop) is centred at ``centre`` (world, m)."""
    cx, cy, top = centre
    if top <= 0:
        raise ValueError(f"centre z (the surface height) must be > 0, got {top}")
    body = spec.worldbody.add_body(name=f"{name}_table", pos=[cx, cy, top / 2])
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[size[0] / 2, size[1] / 2, top / 2],
        rgba=[0.55, 0.45, 0.35, 1.0],
        friction=[1.0, 0.01, 0.0001],
    )


def resolve_scenario(scenario: Any) -> tuple[ScenarioSpec, Scenario | None]:
    """(spec, scenario) from a name, a path, a Scenario, a scene dict or a ScenarioSpec."""
    if isinstance(scenario, Scenario):
        return scenario.spec, scenario
    if isinstance(scenario, ScenarioSpec):
        return scenario, None
    if isinstance(scenario, dict):
        return parse_scene(scenario), None
    loaded = load_scenario(scenario)
    return loaded.spec, loaded


def scenario_pools(scenario: Any = None) -> dict[str, int]:
    """Object pools for one scenario, or (None) for every built-in scenario at once."""
    if scenario is not None:
        spec, _ = resolve_scenario(scenario)
        return pool_sizes(spec, include_fixtures=True)
    specs = []
    for info in list_scenarios():
        try:
            specs.append(load_scenario(info.name).spec)
        except Exception as exc:  # a broken user scenario must not break the robot
            logger.warning("skipping scenario %s: %s", info.name, exc)
    return pool_sizes(*specs, include_fixtures=True) if specs else {}


class TabletopRobot(RobotBase):
    """A RobotBase whose worktop is the top face of a box geom and whose arms have homes."""

    def __init__(self, *args: Any, worktop_geom: str = WORKTOP_GEOM, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.worktop_geom = worktop_geom
        self.scene_record = None
        self.scenario: Scenario | None = None

    def get_worktop_pose(self) -> WorktopPose:
        """The worktop: top face of the ``worktop`` box geom."""
        return WorktopPose.from_box_geom(self.env.model, self.env.data, self.worktop_geom)

    def home_now(self) -> None:
        """Teleport every arm home with open grippers and forget all grasps."""
        gm = self.grasp_manager
        for obj in list(gm.grasped_objects):
            if gm.is_attached(obj):
                gm.detach_object(obj)
            gm.mark_released(obj)
        for arm in self.arms.values():
            home = arm.config.home if arm.config.home is not None else arm.get_joint_positions()
            arm.set_joint_positions(home)
            if len(arm.actuator_ids):
                self.env.data.ctrl[arm.actuator_ids] = home
            # Simulated grippers open instantly; a gripper without that ability is left as is.
            open_now = getattr(arm.gripper, "set_kinematic_position", None)
            if open_now is not None:
                open_now(0.0)
        mujoco.mj_forward(self.env.model, self.env.data)

    def reset(self, scene: Any = None, *, seed: int | None = None) -> Any:
        """Home the robot and (re)apply ``scene`` (defaults to the last one) with ``seed``."""
        if scene is not None:
            spec, self.scenario = resolve_scenario(scene)
        elif self.scene_record is not None:
            spec = self.scene_record.spec
        else:
            raise ValueError("reset() needs a scene the first time (name, path or scene dict)")
        self.home_now()
        rng = np.random.default_rng(check.seed(seed)) if seed is not None else self.rng
        self.scene_record = apply_scene(
            self.env, spec, self.get_worktop_pose(), rng, settle_time=0.3
        )
        self.home_now()
        if self.ctx is not None:
            self.ctx.hold()
        self._grasp_source = None
        return self.scene_record
