"""Shared fixtures: Menagerie model paths that skip cleanly when models are unavailable."""

from __future__ import annotations

import pytest

from mj_manipulator.world.menagerie import MenagerieNotFoundError, menagerie_model_dir


def _require(name: str):
    try:
        return menagerie_model_dir(name)
    except MenagerieNotFoundError as exc:
        pytest.skip(f"Menagerie model {name!r} unavailable (set MENAGERIE_ROOT): {exc}")


@pytest.fixture(scope="session")
def panda_dir():
    """Folder of the Menagerie Franka Emika Panda."""
    return _require("franka_emika_panda")


@pytest.fixture(scope="session")
def iiwa14_dir():
    """Folder of the Menagerie KUKA iiwa 14."""
    return _require("kuka_iiwa_14")


@pytest.fixture(scope="session")
def ur5e_dir():
    """Folder of the Menagerie UR5e."""
    return _require("universal_robots_ur5e")


@pytest.fixture(scope="session")
def robotiq_2f85_dir():
    """Folder of the Menagerie Robotiq 2F-85."""
    return _require("robotiq_2f85")


@pytest.fixture(scope="session")
def gen3_dir():
    """Folder of the Menagerie Kinova Gen3."""
    return _require("kinova_gen3")


@pytest.fixture(scope="session")
def xarm7_dir():
    """Folder of the Menagerie uFactory xArm 7."""
    return _require("ufactory_xarm7")


FRANKA_JOINTS = [f"joint{i}" for i in range(1, 8)]
IIWA_HOME_FOR_TESTS = [0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]


def _add_can_and_pedestal(spec, can_mass):
    import mujoco

    can = spec.worldbody.add_body(name="can", pos=[2.0, 0.0, 0.40])
    can.add_freejoint(name="can_free")
    can.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.033, 0.0615, 0],
        mass=can_mass,
        friction=[1.5, 0.05, 0.001],
    )
    pedestal = spec.worldbody.add_body(name="pedestal", pos=[2.0, 0.0, 0.0])
    pedestal.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.1])


def _place_can_between_fingers(env, arm, finger_length):
    import mujoco

    model, data = env.model, env.data
    T = arm.get_ee_pose()
    approach = T[:3, 2]
    pad_centre = T[:3, 3] + approach * finger_length
    can_centre = pad_centre + approach * (0.0615 - 0.02)
    bottom = can_centre[2] - 0.0615
    model.body_pos[model.body("pedestal").id] = [can_centre[0], can_centre[1], bottom - 0.1005]
    adr = model.jnt_qposadr[model.joint("can_free").id]
    data.qpos[adr : adr + 3] = can_centre
    data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(model, data)


def build_franka_can_scene(panda_dir, *, can_mass: float = 0.1, stiffen: bool = False):
    """Menagerie Panda at its home keyframe with a can standing on a pedestal between the
    open fingers (top-down grasp). Returns (env, arm) with a FrankaGripper attached."""
    import mujoco
    import numpy as np

    from mj_manipulator.core.config import ArmConfig, KinematicLimits
    from mj_manipulator.grippers.franka import (
        FRANKA_FINGER_LENGTH,
        FRANKA_PALM_OFFSET_FROM_HAND,
        FrankaGripper,
    )
    from mj_manipulator.model.arm import Arm, add_subtree_gravcomp
    from mj_manipulator.world.environment import Environment

    spec = mujoco.MjSpec.from_file(str(panda_dir / "scene.xml"))
    add_subtree_gravcomp(spec, "link0")
    spec.body("hand").add_site(name="grasp_site", pos=[0, 0, FRANKA_PALM_OFFSET_FROM_HAND])
    exclude = spec.add_exclude()
    exclude.bodyname1, exclude.bodyname2 = "left_finger", "right_finger"
    if stiffen:
        from mj_manipulator.grippers.base import stiffen_finger_contacts

        stiffen_finger_contacts(spec, ["left_finger", "right_finger"])
    _add_can_and_pedestal(spec, can_mass)
    env = Environment(spec)
    mujoco.mj_resetDataKeyframe(env.model, env.data, env.model.key("home").id)
    mujoco.mj_forward(env.model, env.data)
    arm = Arm(
        env,
        ArmConfig(
            name="franka",
            joint_names=FRANKA_JOINTS,
            kinematic_limits=KinematicLimits(np.full(7, 1.0), np.full(7, 4.0)),
            ee_site="grasp_site",
        ),
    )
    arm.gripper = FrankaGripper(env.model, env.data, arm_name="franka")
    _place_can_between_fingers(env, arm, FRANKA_FINGER_LENGTH)
    return env, arm


def build_iiwa_robotiq_can_scene(iiwa14_dir, *, can_mass: float = 0.1):
    """Menagerie iiwa 14 with the Menagerie 2F-85 attached (constant-force fix applied), wrist
    pointing down, a can on a pedestal between the open pads. Returns (env, arm)."""
    import mujoco
    import numpy as np

    from mj_manipulator.core.config import ArmConfig, KinematicLimits
    from mj_manipulator.grippers.robotiq import (
        ROBOTIQ_2F85_FINGER_LENGTH,
        RobotiqGripper,
        attach_robotiq_2f85,
        fix_robotiq_grip_force,
    )
    from mj_manipulator.model.arm import Arm, add_subtree_gravcomp
    from mj_manipulator.world.environment import Environment

    spec = mujoco.MjSpec.from_file(str(iiwa14_dir / "scene.xml"))
    site = attach_robotiq_2f85(spec, "attachment_site")
    add_subtree_gravcomp(spec, "base")
    _add_can_and_pedestal(spec, can_mass)
    env = Environment(spec)
    fix_robotiq_grip_force(env.model)
    q = np.array(IIWA_HOME_FOR_TESTS)
    env.data.qpos[:7] = q
    env.data.ctrl[:7] = q
    mujoco.mj_forward(env.model, env.data)
    arm = Arm(
        env,
        ArmConfig(
            name="iiwa",
            joint_names=FRANKA_JOINTS,
            kinematic_limits=KinematicLimits(np.full(7, 1.0), np.full(7, 4.0)),
            ee_site=site,
        ),
    )
    arm.gripper = RobotiqGripper(env.model, env.data, arm_name="iiwa")
    _place_can_between_fingers(env, arm, ROBOTIQ_2F85_FINGER_LENGTH)
    return env, arm


@pytest.fixture
def franka_can_scene(panda_dir):
    """(env, arm) with a can between the open Franka fingers; see build_franka_can_scene."""
    return build_franka_can_scene(panda_dir)


@pytest.fixture
def make_franka_can_scene(panda_dir):
    """Factory for independent (env, arm) copies of the Franka-and-can scene."""
    return lambda **kw: build_franka_can_scene(panda_dir, **kw)


@pytest.fixture
def iiwa_robotiq_can_scene(iiwa14_dir, robotiq_2f85_dir):
    """(env, arm) of the iiwa 14 with an attached 2F-85 and a can between its pads."""
    return build_iiwa_robotiq_can_scene(iiwa14_dir)
