"""The compiled-model cache: keys follow the spec's content, hits equal fresh compiles."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import pytest

from mj_manipulator.core import model_cache

CUBE_OBJ = "\n".join(
    [f"v {x} {y} {z}" for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    + ["f 1 2 4 3", "f 5 7 8 6", "f 1 5 6 2", "f 3 4 8 7", "f 1 3 7 5", "f 2 6 8 4"]
)
XML = """<mujoco model="cached">
  <compiler meshdir="meshes"/>
  <option timestep="0.002"/>
  <asset><mesh name="cube" file="cube.obj" scale="0.05 0.05 0.05"/></asset>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="link" pos="0 0 0.5">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom name="rod" type="capsule" size="0.02 0.2" friction="0.8 0.01 0.001"/>
      <body name="tip" pos="0 0 0.3"><joint name="slide" type="slide"/>
        <geom name="box" type="mesh" mesh="cube"/></body>
    </body>
  </worldbody>
  <tendon><fixed name="couple"><joint joint="hinge" coef="1"/><joint joint="slide" coef="0.5"/>
  </fixed></tendon>
  <actuator><position name="servo" joint="hinge" kp="50"/></actuator>
  <keyframe><key name="home" qpos="0.1 0.02"/></keyframe>
</mujoco>
"""


@pytest.fixture
def model_dir(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "cube.obj").write_text(CUBE_OBJ)
    (tmp_path / "model.xml").write_text(XML)
    return tmp_path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("MJM_CACHE_DIR", str(folder))
    monkeypatch.delenv("MJM_MODEL_CACHE", raising=False)
    return folder


def _spec(model_dir):
    return mujoco.MjSpec.from_file(str(model_dir / "model.xml"))


def _model_bytes(model: mujoco.MjModel) -> bytes:
    buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return buffer.tobytes()


def test_key_is_stable_and_follows_every_kind_of_change(model_dir):
    base = model_cache.spec_key(_spec(model_dir))
    assert base is not None and base == model_cache.spec_key(_spec(model_dir))
    changes = {
        "geom friction": lambda s: s.geom("rod").friction.__setitem__(0, 0.7),
        "body position": lambda s: s.body("tip").pos.__setitem__(2, 0.31),
        "new geom": lambda s: s.body("tip").add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE),
        "new body": lambda s: s.worldbody.add_body(name="extra"),
        "joint type": lambda s: setattr(s.joint("slide"), "type", mujoco.mjtJoint.mjJNT_HINGE),
        "keyframe": lambda s: setattr(s.keys[0], "qpos", [0.2, 0.02]),
        "option": lambda s: setattr(s.option, "timestep", 0.001),
        "compiler": lambda s: setattr(s.compiler, "autolimits", not s.compiler.autolimits),
        "actuator gain": lambda s: s.actuator("servo").gainprm.__setitem__(0, 60.0),
        "mesh scale": lambda s: s.mesh("cube").scale.__setitem__(0, 0.06),
        "visual": lambda s: setattr(s.visual.global_, "fovy", 50.0),
        "exclude": lambda s: s.add_exclude(bodyname1="link", bodyname2="tip"),
    }
    keys = {}
    for name, change in changes.items():
        spec = _spec(model_dir)
        change(spec)
        keys[name] = model_cache.spec_key(spec)
        assert keys[name] != base, name
    assert len(set(keys.values())) == len(keys)


def test_key_follows_the_mesh_file(model_dir):
    before = model_cache.spec_key(_spec(model_dir))
    mesh = model_dir / "meshes" / "cube.obj"
    stat = mesh.stat()
    os.utime(mesh, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
    assert model_cache.spec_key(_spec(model_dir)) != before
    mesh.unlink()
    assert model_cache.spec_key(_spec(model_dir)) is None  # missing file: not cached


def test_cache_is_off_by_default(model_dir, cache):
    model_cache.compile_spec(_spec(model_dir))
    assert not cache.exists()


def test_hit_equals_a_fresh_compile(model_dir, cache):
    fresh = _spec(model_dir).compile()
    with model_cache.enabled():
        first = model_cache.compile_spec(_spec(model_dir))
        assert len(list(cache.glob("*.mjb"))) == 1
        spec = _spec(model_dir)
        hit = model_cache.compile_spec(spec)
    assert _model_bytes(hit) == _model_bytes(fresh) == _model_bytes(first)
    assert spec.bodies[1].id < 0  # a hit leaves the spec uncompiled


def test_environment_variable_wins(model_dir, cache, monkeypatch):
    monkeypatch.setenv("MJM_MODEL_CACHE", "0")
    with model_cache.enabled():
        model_cache.compile_spec(_spec(model_dir))
    assert not cache.exists()
    monkeypatch.setenv("MJM_MODEL_CACHE", "1")
    model_cache.compile_spec(_spec(model_dir))
    assert len(list(cache.glob("*.mjb"))) == 1


def test_unreadable_entries_are_replaced_and_old_ones_evicted(model_dir, cache, monkeypatch):
    with model_cache.enabled():
        model_cache.compile_spec(_spec(model_dir))
        (entry,) = cache.glob("*.mjb")
        entry.write_bytes(b"not a model")
        model = model_cache.compile_spec(_spec(model_dir))
        assert model.nbody == 3 and entry.stat().st_size > 100
        monkeypatch.setattr(model_cache, "MAX_ENTRIES", 2)
        for k in range(3):
            spec = _spec(model_dir)
            spec.option.timestep = 0.001 * (k + 1)
            model_cache.compile_spec(spec)
    assert len(list(cache.glob("*.mjb"))) == 2


def test_keying_the_bundled_robots_is_safe():
    """Keys of the bundled robots' models from every available source, in a child process
    (a binding crash must not kill pytest)."""
    from helpers import MODEL_SOURCES

    code = textwrap.dedent(
        f"""
        from mj_manipulator.core.model_cache import spec_key
        from mj_manipulator.world.model_source import model_spec
        for source in {list(MODEL_SOURCES)!r}:
            for name in ("franka_emika_panda", "kuka_iiwa_14", "universal_robots_ur5e"):
                spec = model_spec(name, source)
                key = spec_key(spec)
                spec.compile()
                assert key is not None and spec_key(spec) == key, (source, name)
        print("ok")
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
