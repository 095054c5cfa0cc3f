"""Pieces shared by the bundled robot setups: a worktop table and a tabletop RobotBase."""

from __future__ import annotations

import logging
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core import validation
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
#: Fresh run seeds are drawn from [0, RUN_SEED_BOUND): short enough to type after ``--seed``.
RUN_SEED_BOUND = 2**31 - 1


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
        self._built_state: Any = None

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

    def reset(self, scene: Any = None, *, seed: int | None = None, from_built: bool = False) -> Any:
        """Home the robot and (re)apply ``scene`` (defaults to the last one) with ``seed``.

        ``seed`` is the run's one seed: the layout is drawn from it and the robot's
        generator (grasp choice, planner seeds) restarts from it, so the record's ``seed``
        replays the whole run. Without one, the scene's own ``seed`` is used, else a fresh
        one drawn from the robot's generator. ``from_built=True`` first restores the
        simulation to the state before the first reset (as built), so a reused robot runs
        a seed exactly as a freshly built one does (batch workers do this).
        """
        if scene is not None:
            spec, self.scenario = resolve_scenario(scene)
        elif self.scene_record is not None:
            spec = self.scene_record.spec
        else:
            raise ValueError("reset() needs a scene the first time (name, path or scene dict)")
        if self._built_state is None:
            self._built_state = self.env.snapshot()
        elif from_built:
            self.env.restore(self._built_state)
        run_seed = self._run_seed(seed, spec.seed)
        self.rng = np.random.default_rng(run_seed)
        self.home_now()
        self.scene_record = apply_scene(
            self.env, spec, self.get_worktop_pose(), run_seed, settle_time=0.3
        )
        self.home_now()
        if self.ctx is not None:
            self.ctx.hold()
        self._grasp_source = None
        return self.scene_record

    def _run_seed(self, seed: int | None, scene_seed: int | None) -> int:
        """The given seed, else the scene's, else a fresh one drawn from the robot's generator."""
        checked = validation.seed(seed)
        if isinstance(checked, np.random.Generator):
            return int(checked.integers(RUN_SEED_BOUND))
        if checked is not None:
            return int(checked)
        if scene_seed is not None:
            return int(scene_seed)
        return int(self.rng.integers(RUN_SEED_BOUND))
