"""The loop-side pose copy: throttled by wall time, consistent snapshots, optional contacts."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.apps.web.pose_buffer import PoseBuffer


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class Ctx:
    def __init__(self, data):
        self.data = data


def test_the_tick_hook_copies_at_most_rate_hz(geom_model):
    model, data = geom_model
    clock = FakeClock()
    buffer = PoseBuffer(model, rate_hz=10.0, clock=clock)
    ctx = Ctx(data)
    for k in range(100):  # 1 s of 100 Hz ticks
        clock.now = k * 0.01
        buffer.tick_hook(ctx)
    assert buffer.copies == 10 and buffer.version == 10


def test_snapshots_are_copies_of_the_data(geom_model):
    model, data = geom_model
    buffer = PoseBuffer(model)
    buffer.capture(data)
    snap = buffer.snapshot()
    assert np.allclose(snap.xpos, data.xpos) and np.allclose(snap.xquat, data.xquat)
    assert np.allclose(snap.qpos, data.qpos) and snap.version == 1
    data.qpos[2] += 1.0
    mujoco.mj_forward(model, data)
    assert not np.allclose(snap.xpos, data.xpos)  # the snapshot did not change
    assert len(snap.contacts) == 0


def test_contacts_are_copied_only_when_asked(geom_model):
    model, data = geom_model
    data.qpos[2] = 0.0  # drop the thing into the floor
    mujoco.mj_forward(model, data)
    assert data.ncon > 0
    buffer = PoseBuffer(model)
    buffer.capture(data)
    assert len(buffer.snapshot().contacts) == 0
    buffer.copy_contacts = True
    buffer.capture(data)
    contacts = buffer.snapshot().contacts
    assert len(contacts) == data.ncon
    assert np.allclose(contacts, data.contact.pos[: data.ncon])


def test_rate_must_be_positive(geom_model):
    with pytest.raises(ValueError, match="rate_hz"):
        PoseBuffer(geom_model[0], rate_hz=0.0)
