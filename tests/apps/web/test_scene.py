"""Scene mirroring on a real viser server: one frame per body with geoms, only moving bodies
are resent (and only when they moved), pool objects follow ``env.is_active``."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.apps.web.pose_buffer import PoseBuffer
from mj_manipulator.apps.web.scene import SceneMirror, moving_bodies

viser = pytest.importorskip("viser")


@pytest.fixture
def server():
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        srv = viser.ViserServer("127.0.0.1", 0, verbose=False)
    yield srv
    with contextlib.redirect_stdout(io.StringIO()):
        srv.stop()


class FakeEnv:
    def __init__(self, body):
        self.body = body
        self.active = True

    def object_names(self):
        return ["thing_0"]

    def object_body_id(self, name):
        return self.body

    def is_active(self, name):
        return self.active


def snapshot(model, data):
    buffer = PoseBuffer(model)
    buffer.capture(data)
    return buffer.snapshot()


def test_nodes_mirror_the_model(server, geom_model):
    model, data = geom_model
    mirror = SceneMirror(server.scene, model, snapshot(model, data))
    assert set(mirror.frames) == {0, model.body("thing").id}
    assert len(mirror.geoms) == 8  # floor, table and six solids; hidden and clear skipped
    thing = mirror.frames[model.body("thing").id]
    assert np.allclose(thing.position, data.xpos[model.body("thing").id])
    assert mirror.grid is not None


def test_only_moving_bodies_that_moved_are_sent(server, geom_model):
    model, data = geom_model
    assert moving_bodies(model).tolist() == [model.body("thing").id]
    mirror = SceneMirror(server.scene, model, snapshot(model, data), grid=False)
    assert mirror.update(snapshot(model, data)) == 0
    data.qpos[:3] = [0.3, -0.2, 0.8]
    mujoco.mj_forward(model, data)
    assert mirror.update(snapshot(model, data)) == 1
    assert np.allclose(mirror.frames[model.body("thing").id].position, [0.3, -0.2, 0.8])
    assert mirror.update(snapshot(model, data)) == 0
    mirror.invalidate()
    assert mirror.update(snapshot(model, data)) == 1


def test_inactive_objects_are_hidden(server, geom_model):
    model, data = geom_model
    env = FakeEnv(model.body("thing").id)
    mirror = SceneMirror(server.scene, model, snapshot(model, data), env=env)
    assert mirror.frames[env.body].visible and mirror.hidden_objects() == []
    env.active = False
    mirror.update_visibility()
    assert not mirror.frames[env.body].visible and mirror.hidden_objects() == ["thing_0"]


def test_contacts_and_colours(server, geom_model):
    model, data = geom_model
    mirror = SceneMirror(server.scene, model, snapshot(model, data))
    mirror.set_contacts(np.zeros((0, 3)))  # nothing drawn yet, nothing to hide
    mirror.set_contacts(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]))
    mirror.set_contacts(np.zeros((0, 3)))
    box = model.geom("box").id
    mirror.set_colour([box], (0, 0, 255))
    assert tuple(mirror.geoms[box].color) == (0, 0, 255)
    mirror.set_colour([box], None)
    assert tuple(mirror.geoms[box].color) == (255, 0, 0)


def test_a_chosen_geom_subset(server, geom_model):
    model, data = geom_model
    mirror = SceneMirror(
        server.scene, model, snapshot(model, data), geoms=[model.geom("box").id], grid=False
    )
    assert list(mirror.geoms) == [model.geom("box").id]
