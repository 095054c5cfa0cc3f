"""Model queries: name lookups with helpful errors, body-tree walks, spec subtree edits."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.mujoco_model import (
    add_subtree_gravcomp,
    body_path,
    is_descendant,
    name_to_id,
    rigidly_attached,
    spec_body,
    spec_subtree,
    subtree_bodies,
    subtree_mask,
)

XML = """
<mujoco>
  <worldbody>
    <body name="base">
      <geom size="0.1"/>
      <body name="link1">
        <joint name="j1" type="hinge"/><geom size="0.1"/>
        <body name="flange"><geom size="0.05"/>
          <body name="tool"><geom size="0.02"/></body>
        </body>
      </body>
    </body>
    <body name="other"><geom size="0.1"/></body>
  </worldbody>
</mujoco>
"""

BODY = mujoco.mjtObj.mjOBJ_BODY


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(XML)


def ids(model, *names):
    return [model.body(n).id for n in names]


def test_name_to_id_names_the_kind_and_the_argument(model):
    assert name_to_id(model, BODY, "link1", "body") == model.body("link1").id
    with pytest.raises(ValueError, match=r"no body named 'nope' in the model; bodies: \["):
        name_to_id(model, BODY, "nope", "body")
    with pytest.raises(ValueError, match=r"^left_finger: no body named 'nope'"):
        name_to_id(model, BODY, "nope", "body", argument="left_finger")
    with pytest.raises(ValueError, match="joints: \\['j1'\\]"):
        name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, "j9", "joint")
    with pytest.raises(TypeError, match="body name must be a string"):
        name_to_id(model, BODY, 3, "body")


def test_body_path_and_ancestry(model):
    base, link1, flange, tool, other = ids(model, "base", "link1", "flange", "tool", "other")
    assert body_path(model, tool, base) == [tool, flange, link1]
    assert body_path(model, tool, tool) == []
    assert body_path(model, tool, other) is None
    assert body_path(model, other, 0) == [other]
    assert is_descendant(model, tool, link1) and is_descendant(model, tool, tool)
    assert not is_descendant(model, link1, tool) and not is_descendant(model, tool, other)


def test_rigidly_attached_stops_at_joints(model):
    base, link1, tool = ids(model, "base", "link1", "tool")
    assert rigidly_attached(model, tool, link1)  # flange and tool have no joint
    assert rigidly_attached(model, tool, tool)
    assert not rigidly_attached(model, tool, base)  # link1's hinge lies on the way
    assert not rigidly_attached(model, base, tool)  # not below it at all


def test_subtree_mask_and_bodies(model):
    link1, flange, tool, other = ids(model, "link1", "flange", "tool", "other")
    np.testing.assert_array_equal(subtree_bodies(model, link1), [link1, flange, tool])
    mask = subtree_mask(model, [link1, other], include_roots=False)
    assert np.flatnonzero(mask).tolist() == [flange, tool]


def test_spec_body_subtree_and_gravcomp():
    spec = mujoco.MjSpec.from_string(XML)
    assert spec_body(spec, "flange").name == "flange"
    with pytest.raises(ValueError, match=r"^finger_bodies: no body named 'thumb' in the spec"):
        spec_body(spec, "thumb", argument="finger_bodies")
    assert sorted(b.name for b in spec_subtree(spec, "link1")) == ["flange", "link1", "tool"]
    assert add_subtree_gravcomp(spec, "flange", 0.5) == 2
    compiled = spec.compile()
    assert compiled.body_gravcomp[compiled.body("tool").id] == 0.5
    assert compiled.body_gravcomp[compiled.body("link1").id] == 0.0
    with pytest.raises(ValueError, match="root_body: no body named 'nope'"):
        add_subtree_gravcomp(spec, "nope")
