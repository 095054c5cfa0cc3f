"""Shared fixtures: robot models from every source available on this machine.

Robot fixtures (``panda``, ``iiwa14``, ``ur5e``, ``robotiq_2f85``, the can scenes) are
parametrized over :data:`MODEL_SOURCES`: always the built-in models, and the MuJoCo Menagerie
ones as well when MENAGERIE_ROOT (or the mujoco-menagerie cache, or a quick download) has
them. A machine without the Menagerie runs every robot test on the built-in models and skips
nothing. ``builtin_<robot>`` fixtures give the built-in model alone, for tests where the
model does not matter. Tests that need the Menagerie itself (its meshes, arms that have no
built-in model) use ``menagerie_<robot>`` / ``<robot>_dir`` fixtures or carry
``@pytest.mark.menagerie("folder", ...)``; where those models are unavailable the tests are
deselected (not collected as skips).
"""

from __future__ import annotations

import pytest

from helpers import MODEL_SOURCES, RobotModel, menagerie_has
from mj_manipulator.world.menagerie import menagerie_model_dir
from mj_manipulator.world.models import builtin_model_names

#: Menagerie folder names of the robots with a built-in model.
PANDA, IIWA14, UR5E, ROBOTIQ_2F85 = (
    "franka_emika_panda",
    "kuka_iiwa_14",
    "universal_robots_ur5e",
    "robotiq_2f85",
)

#: Fixtures that only exist with the Menagerie, and the models each one needs.
MENAGERIE_FIXTURES = {
    "menagerie_panda": (PANDA,),
    "menagerie_iiwa14": (IIWA14,),
    "menagerie_ur5e": (UR5E,),
    "menagerie_robotiq_2f85": (ROBOTIQ_2F85,),
    "panda_dir": (PANDA,),
    "iiwa14_dir": (IIWA14,),
    "ur5e_dir": (UR5E,),
    "robotiq_2f85_dir": (ROBOTIQ_2F85,),
    "gen3_dir": ("kinova_gen3",),
    "xarm7_dir": ("ufactory_xarm7",),
}


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "menagerie(*names): needs these Menagerie models (all four built-in robots when none "
        "are named); deselected where they are unavailable",
    )


def _needed_models(item) -> set[str]:
    needed: set[str] = set()
    for mark in item.iter_markers("menagerie"):
        needed.update(mark.args or builtin_model_names())
    for fixture in getattr(item, "fixturenames", ()):
        needed.update(MENAGERIE_FIXTURES.get(fixture, ()))
    return needed


def pytest_collection_modifyitems(config, items):
    """Deselect the tests whose Menagerie models are unavailable (they are not robot tests
    that lack a model: each has a built-in counterpart or needs an arm only the Menagerie has)."""
    keep, drop = [], []
    for item in items:
        needed = _needed_models(item)
        (drop if needed and not menagerie_has(*sorted(needed)) else keep).append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep


@pytest.fixture(scope="session", params=MODEL_SOURCES)
def model_source(request) -> str:
    """``"builtin"``, and ``"menagerie"`` when available: the source of the robot fixtures."""
    return request.param


@pytest.fixture(scope="session")
def panda(model_source) -> RobotModel:
    """The Franka Emika Panda (with hand) from each available source."""
    return RobotModel(PANDA, model_source)


@pytest.fixture(scope="session")
def iiwa14(model_source) -> RobotModel:
    """The KUKA iiwa 14 from each available source."""
    return RobotModel(IIWA14, model_source)


@pytest.fixture(scope="session")
def ur5e(model_source) -> RobotModel:
    """The UR5e from each available source."""
    return RobotModel(UR5E, model_source)


@pytest.fixture(scope="session")
def robotiq_2f85(model_source) -> RobotModel:
    """The 2F-85 (Menagerie) or the 2F-85-class gripper (built-in), same source as the arms."""
    return RobotModel(ROBOTIQ_2F85, model_source)


@pytest.fixture(scope="session")
def builtin_panda() -> RobotModel:
    """The built-in Panda only (tests in which the model does not matter)."""
    return RobotModel(PANDA, "builtin")


@pytest.fixture(scope="session")
def builtin_iiwa14() -> RobotModel:
    """The built-in iiwa 14 only."""
    return RobotModel(IIWA14, "builtin")


@pytest.fixture(scope="session")
def builtin_ur5e() -> RobotModel:
    """The built-in UR5e only."""
    return RobotModel(UR5E, "builtin")


@pytest.fixture(scope="session")
def menagerie_panda() -> RobotModel:
    """The Menagerie Panda (tests deselected without it)."""
    return RobotModel(PANDA, "menagerie")


@pytest.fixture(scope="session")
def menagerie_iiwa14() -> RobotModel:
    """The Menagerie iiwa 14 (tests deselected without it)."""
    return RobotModel(IIWA14, "menagerie")


@pytest.fixture(scope="session")
def menagerie_ur5e() -> RobotModel:
    """The Menagerie UR5e (tests deselected without it)."""
    return RobotModel(UR5E, "menagerie")


@pytest.fixture(scope="session")
def menagerie_robotiq_2f85() -> RobotModel:
    """The Menagerie Robotiq 2F-85 (tests deselected without it)."""
    return RobotModel(ROBOTIQ_2F85, "menagerie")


@pytest.fixture(scope="session")
def panda_dir():
    """Folder of the Menagerie Panda, for tests of its files (deselected without it)."""
    return menagerie_model_dir(PANDA)


@pytest.fixture(scope="session")
def iiwa14_dir():
    """Folder of the Menagerie iiwa 14 (deselected without it)."""
    return menagerie_model_dir(IIWA14)


@pytest.fixture(scope="session")
def ur5e_dir():
    """Folder of the Menagerie UR5e (deselected without it)."""
    return menagerie_model_dir(UR5E)


@pytest.fixture(scope="session")
def robotiq_2f85_dir():
    """Folder of the Menagerie Robotiq 2F-85 (deselected without it)."""
    return menagerie_model_dir(ROBOTIQ_2F85)


@pytest.fixture(scope="session")
def gen3_dir():
    """Folder of the Menagerie Kinova Gen3 (no built-in model; tests deselected without it)."""
    return menagerie_model_dir("kinova_gen3")


@pytest.fixture(scope="session")
def xarm7_dir():
    """Folder of the Menagerie uFactory xArm 7 (no built-in model; deselected without it)."""
    return menagerie_model_dir("ufactory_xarm7")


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


def build_franka_can_scene(panda: RobotModel, *, can_mass: float = 0.1, stiffen: bool = False):
    """The Panda (``panda``: its model source) at its home keyframe with a can standing on a
    pedestal between the open fingers (top-down grasp). Returns (env, arm) with a FrankaGripper."""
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

    spec = panda.spec()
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


def build_iiwa_robotiq_can_scene(iiwa14: RobotModel, *, can_mass: float = 0.1):
    """The iiwa 14 with a 2F-85 of the same source attached (constant-force fix applied), wrist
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

    spec = iiwa14.spec()
    site = attach_robotiq_2f85(spec, "attachment_site", model=iiwa14.source)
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
def franka_can_scene(panda):
    """(env, arm) with a can between the open Franka fingers; see build_franka_can_scene."""
    return build_franka_can_scene(panda)


@pytest.fixture
def make_franka_can_scene(panda):
    """Factory for independent (env, arm) copies of the Franka-and-can scene."""
    return lambda **kw: build_franka_can_scene(panda, **kw)


@pytest.fixture
def iiwa_robotiq_can_scene(iiwa14):
    """(env, arm) of the iiwa 14 with an attached 2F-85 and a can between its pads."""
    return build_iiwa_robotiq_can_scene(iiwa14)
