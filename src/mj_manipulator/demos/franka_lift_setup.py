"""The Franka on a vertical lift, beside a high shelf: a robot with a controllable base.

Built on the Franka setup (same arm, hand, worktop and home pose), plus:

* a prismatic z joint ``lift`` on the arm's base body ``link0`` (0 to 0.6 m) with a stiff
  position servo; gravity compensation covers the whole arm, lift included;
* a ``LinearBase`` entity named ``"lift"`` that every session commands beside the arm;
* a shelf cabinet to the robot's left, whose top is too high for the arm to drop into a tote
  standing on it with the lift down. Scenes keep their meaning: the container of a scene (the
  recycling ``yellow_tote``) is stood on the shelf instead of the worktop, so
  ``--robot franka_lift --scenario recycling`` sorts the worktop cans onto the shelf;
* before each pickup and place the robot picks the lift height from which the goal is
  reachable (:meth:`FrankaLiftRobot.position_base`, the ``RobotBase`` hook), moves there
  and then runs the generic primitive. The lift stays where it is when that height works.
"""

from __future__ import annotations

import logging
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.arms.franka import (
    FRANKA_BASE_BODY,
    FRANKA_HOME,
    add_franka_ee_site,
    add_franka_finger_exclude,
    add_franka_gravcomp,
    add_franka_pad_friction,
    create_franka_arm,
    fix_franka_grip_force,
)
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.demos.franka_setup import (
    FRANKA_MODEL,
    FRANKA_WORKTOP_CENTRE,
    FRANKA_WORKTOP_SIZE,
)
from mj_manipulator.demos.setup_common import (
    WORKTOP_GEOM,
    TabletopRobot,
    add_worktop_table,
    resolve_scenario,
    scenario_pools,
)
from mj_manipulator.grippers.base import stiffen_finger_contacts
from mj_manipulator.grippers.franka import FrankaGripper
from mj_manipulator.model.linear_base import LinearBase
from mj_manipulator.scenarios import ScenarioSpec
from mj_manipulator.skills.base_height import BaseHeightChooser
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.model_source import model_spec
from mj_manipulator.world.models.actuation import Servo, add_servos
from mj_manipulator.world.models.parts import add_excludes
from mj_manipulator.world.objects import get_object_type

logger = logging.getLogger(__name__)

#: Physics timestep of the lift robot (s): 1 kHz, at which its lift servo and the
#: Menagerie's wrist servo gains were measured (see ``demos/franka_setup.py`` for 2 ms).
FRANKA_LIFT_TIMESTEP = 0.001
#: Name of the lift joint, its servo and the LinearBase entity.
LIFT_JOINT = "lift"
LIFT_ACTUATOR = "lift_servo"
LIFT_ENTITY = "lift"
#: Travel of the lift (m), its home position, speed (m/s) and acceleration (m/s^2).
LIFT_RANGE = (0.0, 0.6)
LIFT_HOME = 0.0
LIFT_SPEED = 0.25
LIFT_ACCELERATION = 0.8
#: Servo stiffness (N/m) and damping (N s/m) of the lift: the arm (about 18 kg) moves it.
LIFT_KP = 40000.0
LIFT_KD = 4000.0
LIFT_FORCE_LIMIT = 3000.0
#: The shelf cabinet: centre of its top face in the world (m) and its size (x, y).
SHELF_CENTRE = (0.0, 0.62, 0.42)
SHELF_SIZE = (0.66, 0.42)
SHELF_GEOM = "shelf"


def add_lift(spec: mujoco.MjSpec, base_body: str = FRANKA_BASE_BODY) -> None:
    """Put ``base_body`` on a vertical slide joint with a position servo (and keep keyframes)."""
    body = spec.body(base_body)
    if body is None:
        raise ValueError(f"no body named {base_body!r} in the spec")
    joint = body.add_joint()
    joint.name = LIFT_JOINT
    joint.type = mujoco.mjtJoint.mjJNT_SLIDE
    joint.axis = np.array([0.0, 0.0, 1.0])
    joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    joint.range = np.array(LIFT_RANGE, dtype=float)
    joint.armature = 1.0
    add_servos(
        spec,
        [Servo(LIFT_ACTUATOR, LIFT_JOINT, LIFT_KP, LIFT_KD, *LIFT_RANGE, LIFT_FORCE_LIMIT)],
    )
    add_excludes(spec, [("world", base_body)])  # the base slides along the floor it stands on
    for key in spec.keys:  # the lift's qpos comes first: home keyframes stand at the home height
        if len(key.qpos):
            key.qpos = [LIFT_HOME, *key.qpos]
        if len(key.ctrl):
            key.ctrl = [*key.ctrl, LIFT_HOME]


def add_shelf(spec: mujoco.MjSpec) -> None:
    """A static cabinet whose top face (geom ``shelf``) carries the tote."""
    cx, cy, top = SHELF_CENTRE
    body = spec.worldbody.add_body(name="shelf_cabinet", pos=[cx, cy, top / 2])
    body.add_geom(
        name=SHELF_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[SHELF_SIZE[0] / 2, SHELF_SIZE[1] / 2, top / 2],
        rgba=[0.45, 0.5, 0.55, 1.0],
        friction=[1.0, 0.01, 0.0001],
    )


def shelf_variant(spec: ScenarioSpec) -> ScenarioSpec:
    """The scene with its container fixture stood on the shelf instead of the worktop.

    The shelf holds one container; a scene with more is a ValueError.
    """
    shelf = np.array(SHELF_CENTRE) - np.array(FRANKA_WORKTOP_CENTRE)  # in the worktop frame
    fixtures: dict[str, Any] = {}
    containers = 0
    for type_name, poses in spec.fixtures.items():
        if not get_object_type(type_name).is_container:
            fixtures[type_name] = [p.tolist() for p in poses]
            continue
        containers += len(poses)
        fixtures[type_name] = [shelf.tolist() for _ in poses]
    if containers > 1:
        raise ValueError(f"the lift robot's shelf holds one container; the scene has {containers}")
    scene = spec.to_dict()
    scene["fixtures"] = fixtures
    return ScenarioSpec.from_dict(scene)


class FrankaLiftRobot(TabletopRobot):
    """The Franka on a lift: arm ``"franka"`` and the LinearBase entity ``"lift"``."""

    def __init__(self, *args: Any, lift: LinearBase, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lift = lift
        self.entities[lift.name] = lift
        self._chooser: BaseHeightChooser | None = None

    @property
    def base_chooser(self) -> BaseHeightChooser:
        """The lift-height chooser of the arm (built on first use)."""
        if self._chooser is None:
            self._chooser = BaseHeightChooser(self.arms["franka"], self.lift, self.grasp_manager)
        return self._chooser

    def choose_base_height(self, goals: Any) -> float:
        """The lift position for ``goals``: EE poses (4x4, world) or TSRs the hand should reach."""
        return self.base_chooser.choose(goals, self.rng).position

    def position_base(self, primitive: str, target: str | None, arm: str | None) -> None:
        """Move the lift to a height from which the pickup or place goal is reachable."""
        self.base_chooser.position_for(self, primitive, target, arm)

    def home_now(self) -> None:
        """Teleport the arm home, the lift to its home height, grippers open, no grasps."""
        self.lift.set_position(LIFT_HOME)
        super().home_now()

    def reset(self, scene: Any = None, *, seed: int | None = None) -> Any:
        """Home the robot and apply ``scene`` with its totes on the shelf."""
        if scene is not None:
            spec, scenario = resolve_scenario(scene)
            record = super().reset(shelf_variant(spec), seed=seed)
            self.scenario = scenario
            return record
        return super().reset(None, seed=seed)


def _franka_spec(model: str) -> mujoco.MjSpec:
    """The Franka scene model (from ``model``'s source) with the hand fixes of the Franka setup."""
    spec = model_spec(FRANKA_MODEL, model)
    add_franka_ee_site(spec)
    add_franka_finger_exclude(spec)
    add_franka_pad_friction(spec)
    stiffen_finger_contacts(spec, ["left_finger", "right_finger"])
    spec.option.timestep = FRANKA_LIFT_TIMESTEP
    return spec


def build_franka_lift_robot(
    scenario: Any = None, *, seed: int | None = None, model: str = "auto"
) -> FrankaLiftRobot:
    """Build the Franka-on-a-lift robot; pools are sized for ``scenario`` (name, path or spec).

    ``model`` is ``"auto"`` (the Menagerie when available, else built-in), ``"menagerie"``
    or ``"builtin"``, as for the Franka setup.
    """
    # 1. The Franka model with a lift under its base; gravity compensation on the whole
    #    moving subtree (lift included) so the servos only carry dynamics.
    spec = _franka_spec(model)
    add_lift(spec)
    add_franka_gravcomp(spec)
    # 2. The worktop of the Franka setup and the shelf beside it.
    add_worktop_table(spec, FRANKA_WORKTOP_CENTRE, FRANKA_WORKTOP_SIZE)
    add_shelf(spec)
    # 3. Environment, gripper, grasp manager, arm and the lift entity.
    env = Environment.from_spec(spec, objects=scenario_pools(scenario))
    fix_franka_grip_force(env.model)
    grasp_manager = GraspManager(env.model, env.data)
    gripper = FrankaGripper(env.model, env.data, arm_name="franka")
    arm = create_franka_arm(env, gripper=gripper, grasp_manager=grasp_manager)
    arm.config.home = np.array(FRANKA_HOME, dtype=float)
    lift = LinearBase.from_joint(
        env,
        LIFT_ENTITY,
        LIFT_JOINT,
        velocity=LIFT_SPEED,
        acceleration=LIFT_ACCELERATION,
        actuator_name=LIFT_ACTUATOR,
    )
    # 4. Home: lift down, arm at home with matching servo targets, gripper open.
    lift.set_position(LIFT_HOME)
    arm.set_joint_positions(arm.config.home)
    env.data.ctrl[arm.actuator_ids] = arm.config.home
    gripper.set_kinematic_position(0.0)
    mujoco.mj_forward(env.model, env.data)
    # 5. The robot, with the scene applied (totes on the shelf).
    robot = FrankaLiftRobot(
        env,
        {"franka": arm},
        grasp_manager=grasp_manager,
        seed=seed,
        worktop_geom=WORKTOP_GEOM,
        lift=lift,
    )
    if scenario is not None:
        robot.reset(scenario, seed=seed)
    return robot
