"""Free-joint queries: which bodies float and where their qpos lives."""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.core.free_joints import (
    free_joint_bodies,
    free_joint_of,
    free_qpos_adr,
    write_free_joint_pose,
)
from mj_manipulator.core.transforms import make_pose, rotation_about

XML = """
<mujoco>
  <worldbody>
    <body name="hinged"><joint name="h" type="hinge"/><geom size="0.1"/></body>
    <body name="box" pos="0 0 1">
      <freejoint name="box_free"/><geom type="box" size=".1 .1 .1"/>
    </body>
    <body name="fixed" pos="1 0 0"><geom size="0.1"/></body>
  </worldbody>
</mujoco>
"""


def _model():
    model = mujoco.MjModel.from_xml_string(XML)
    return model, mujoco.MjData(model)


def test_free_joint_of_finds_only_free_joints():
    model, _ = _model()
    box = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "box")
    hinged = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hinged")
    fixed = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "fixed")
    assert free_joint_of(model, box) == model.joint("box_free").id
    assert free_joint_of(model, hinged) is None
    assert free_joint_of(model, fixed) is None


def test_qpos_address_and_body_map():
    model, _ = _model()
    assert free_qpos_adr(model, "box") == model.jnt_qposadr[model.joint("box_free").id] == 1
    assert free_qpos_adr(model, "hinged") is None
    assert free_qpos_adr(model, "no_such_body") is None
    assert free_joint_bodies(model) == {"box": model.joint("box_free").id}


def test_write_pose_round_trips_through_mujoco():
    model, data = _model()
    pose = make_pose(rotation_about([0.3, 0.4, 0.5], 1.1), [0.2, -0.3, 0.7])
    data.qvel[:] = 1.0
    write_free_joint_pose(data, free_qpos_adr(model, "box"), pose, dof_adr=1)
    mujoco.mj_forward(model, data)
    box = model.body("box").id
    np.testing.assert_allclose(data.xpos[box], pose[:3, 3], atol=1e-12)
    np.testing.assert_allclose(data.xmat[box].reshape(3, 3), pose[:3, :3], atol=1e-12)
    assert np.all(data.qvel[1:7] == 0.0) and data.qvel[0] == 1.0  # the hinge keeps its speed
