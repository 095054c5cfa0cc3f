"""Environment: construction, object registry (activate/hide), poses, snapshot/restore, fork."""

from __future__ import annotations

import logging

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose, pose_error, rotation_about
from mj_manipulator.world.environment import (
    HOME_KEYFRAME,
    PARK_DEPTH,
    Environment,
    EnvironmentState,
)
from mj_manipulator.world.objects import add_object_to_spec, get_object_type

TOTE_POSE = make_pose(translation=[0.6, 0.0, 0.0])


def floor_spec() -> mujoco.MjSpec:
    """A plain world: a floor plane and a light."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    spec.worldbody.add_light(pos=[0, 0, 3])
    return spec


def standing_at(x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """World pose of an upright object whose bottom centre is at (x, y, z)."""
    return make_pose(rotation_about([0, 0, 1], yaw), [x, y, z])


def contacts_of(env: Environment, name: str) -> int:
    """Number of active contacts that involve one of the object's geoms."""
    geoms = set(env.object_geom_ids(name))
    return sum(1 for c in env.data.contact[: env.data.ncon] if c.geom1 in geoms or c.geom2 in geoms)


def dofs_of(env: Environment, name: str) -> slice:
    """Slice of ``qvel`` holding a free object's six velocities."""
    adr = env.model.jnt_dofadr[env.model.body_jntadr[env.object_body_id(name)]]
    return slice(adr, adr + 6)


@pytest.fixture
def env() -> Environment:
    return Environment.from_spec(floor_spec(), objects={"can": 3, "spam_can": 1, "yellow_tote": 1})


class TestConstruction:
    def test_from_spec_model_and_path(self, tmp_path):
        spec = floor_spec()
        add_object_to_spec(spec, "can", "can_0", standing_at(0, 0))
        by_spec = Environment(spec)
        assert by_spec.object_names() == ["can_0"] and by_spec.is_active("can_0")

        path = tmp_path / "scene.xml"
        path.write_text(spec.to_xml())
        by_path = Environment(path)
        assert by_path.model.nbody == by_spec.model.nbody
        assert by_path.object_names() == ["can_0"]
        assert Environment(str(path)).model.ngeom == by_spec.model.ngeom

        by_model = Environment(by_spec.model)
        assert by_model.model is by_spec.model
        assert Environment.from_model(by_spec.model).object_names() == ["can_0"]
        assert by_model.data.time == 0.0

    def test_environment_from_spec_leaves_the_callers_spec_alone(self):
        spec = floor_spec()
        add_object_to_spec(spec, "can", "can_0")
        Environment(spec)
        assert spec.body("can_0").gravcomp == 0.0
        Environment.from_spec(spec, objects={"can": 2})
        assert spec.body("can_1") is None
        model = spec.compile()
        assert model.body_gravcomp[model.body("can_0").id] == 0.0

    def test_bad_sources(self, tmp_path):
        with pytest.raises(FileNotFoundError, match="source"):
            Environment(tmp_path / "missing.xml")
        with pytest.raises(TypeError, match="source must be"):
            Environment(42)
        with pytest.raises(TypeError, match="spec must be"):
            Environment.from_spec("scene.xml", objects={"can": 1})

    def test_bad_object_requests(self):
        with pytest.raises(ValueError, match=r"unknown object type 'mug'.*known types: .*can"):
            Environment.from_spec(floor_spec(), objects={"mug": 1})
        with pytest.raises(ValueError, match=r"objects\['can'\] must be >= 0"):
            Environment.from_spec(floor_spec(), objects={"can": -1})
        with pytest.raises(TypeError, match=r"objects\['can'\] must be an integer"):
            Environment.from_spec(floor_spec(), objects={"can": True})
        with pytest.raises(TypeError, match="objects must map"):
            Environment.from_spec(floor_spec(), objects=["can"])
        with pytest.raises(ValueError, match="fixtures"):
            Environment.from_spec(floor_spec(), fixtures={"worktop": [np.eye(3)]})

    def test_pool_names_start_hidden(self, env):
        assert env.object_names("can") == ["can_0", "can_1", "can_2"]
        assert env.object_names() == ["can_0", "can_1", "can_2", "spam_can_0", "yellow_tote_0"]
        assert env.active_objects() == []
        assert env.hidden_objects("can") == ["can_0", "can_1", "can_2"]
        assert env.object_type("spam_can_0") is get_object_type("spam_can")
        assert env.object_type_name("yellow_tote_0") == "yellow_tote"

    def test_numbering_continues_after_existing_instances(self):
        spec = floor_spec()
        add_object_to_spec(spec, "can", "can_0", standing_at(0, 0))
        env = Environment.from_spec(spec, objects={"can": 2})
        assert env.object_names("can") == ["can_0", "can_1", "can_2"]
        assert env.active_objects() == ["can_0"]

    def test_fixtures_are_placed_and_active(self):
        env = Environment.from_spec(
            floor_spec(), fixtures={"worktop": [[0.5, 0.0, 0.0]], "yellow_tote": [TOTE_POSE]}
        )
        assert env.active_objects() == ["worktop_0", "yellow_tote_0"]
        np.testing.assert_allclose(env.get_object_pose("worktop_0")[:3, 3], [0.5, 0, 0])
        np.testing.assert_allclose(env.get_object_pose("yellow_tote_0"), TOTE_POSE)

    def test_ids_match_mujoco_names(self, env):
        assert env.object_body_id("can_1") == env.model.body("can_1").id
        assert env.object_geom_ids("can_1") == [env.model.geom("can_1/body").id]
        assert len(env.object_geom_ids("yellow_tote_0")) == 5

    def test_unknown_names_list_known_ones(self, env):
        with pytest.raises(ValueError, match=r"unknown object 'can_9'.*can_0.*yellow_tote_0"):
            env.get_object_pose("can_9")
        for call in (env.hide, env.is_active, env.object_body_id, env.object_geom_ids):
            with pytest.raises(ValueError, match="unknown object"):
                call("nope")


class TestActivateHide:
    def test_activate_returns_first_hidden_instance(self, env):
        assert env.activate("can", standing_at(0, 0)) == "can_0"
        assert env.activate("can", standing_at(0.2, 0)) == "can_1"
        env.hide("can_0")
        assert env.activate("can", standing_at(0.4, 0)) == "can_0"
        assert env.active_objects("can") == ["can_0", "can_1"]

    def test_pool_exhaustion_names_type_and_count(self, env):
        for i in range(3):
            env.activate("can", standing_at(0.2 * i, 0))
        with pytest.raises(ValueError, match=r"all 3 instances of 'can' are already active"):
            env.activate("can", standing_at(0, 0.5))

    def test_activate_type_without_instances(self, env):
        with pytest.raises(ValueError, match=r"'ball' has no instances.*can, spam_can"):
            env.activate("ball", np.eye(4))
        with pytest.raises(ValueError, match="unknown object type"):
            env.activate("mug", np.eye(4))
        with pytest.raises(ValueError, match="pose"):
            env.activate("can", np.eye(3))

    def test_hidden_object_stays_put_without_contacts(self, env):
        env.activate("can", standing_at(0, 0, 0.3))  # something else moving around
        before = env.get_object_pose("can_1")
        assert before[2, 3] == PARK_DEPTH
        hidden_geoms = env.object_geom_ids("can_1")
        assert not env.model.geom_contype[hidden_geoms].any()
        assert not env.model.geom_conaffinity[hidden_geoms].any()
        assert (env.model.geom_rgba[hidden_geoms, 3] == 0).all()
        for _ in range(1000):
            env.step()
            assert contacts_of(env, "can_1") == 0
        np.testing.assert_allclose(env.get_object_pose("can_1"), before, atol=1e-12)
        assert not env.data.qvel[dofs_of(env, "can_1")].any()

    def test_hidden_objects_have_distinct_park_spots(self, env):
        spots = {tuple(env.get_object_pose(n)[:3, 3]) for n in env.object_names()}
        assert len(spots) == len(env.object_names())

    def test_pool_is_built_parked_so_mj_reset_data_keeps_it_parked(self, env):
        parked = {n: env.get_object_pose(n) for n in env.object_names()}
        mujoco.mj_resetData(env.model, env.data)
        for name, pose in parked.items():
            np.testing.assert_allclose(env.get_object_pose(name), pose, atol=1e-12)

    def test_active_object_falls_onto_floor_and_rests(self, env):
        name = env.activate("can", standing_at(0.1, -0.2, 0.3))
        env.step(1000)
        pose = env.get_object_pose(name)
        assert abs(pose[2, 3]) < 1e-3
        np.testing.assert_allclose(pose[:2, 3], [0.1, -0.2], atol=1e-3)
        assert contacts_of(env, name) > 0
        assert np.abs(env.data.qvel[dofs_of(env, name)]).max() < 1e-3

    def test_hide_removes_contacts_and_activate_restores_them(self, env):
        a = env.activate("can", standing_at(0, 0))
        b = env.activate("can", standing_at(0.05, 0))  # overlaps can a
        env.forward()
        assert contacts_of(env, b) > 0
        geoms = env.object_geom_ids(b)
        contype = env.model.geom_contype[geoms].copy()
        env.hide(b)
        assert not env.is_active(b) and contacts_of(env, b) == 0
        env.activate("can", standing_at(0.05, 0))  # b is the first hidden can again
        np.testing.assert_array_equal(env.model.geom_contype[geoms], contype)
        assert env.model.body_gravcomp[env.object_body_id(b)] == 0.0
        assert contacts_of(env, b) > 0 and env.is_active(a)

    def test_hide_all(self, env):
        env.activate("can", standing_at(0, 0))
        env.activate("spam_can", standing_at(0.3, 0))
        env.hide_all("can")
        assert env.active_objects() == ["spam_can_0"]
        env.hide_all()
        assert env.active_objects() == []

    def test_hidden_objects_discovered_in_a_path_scene_float_too(self, tmp_path):
        spec = floor_spec()
        add_object_to_spec(spec, "can", "can_0", standing_at(0, 0))
        path = tmp_path / "scene.xml"
        path.write_text(spec.to_xml())
        env = Environment(path)
        env.hide("can_0")
        before = env.get_object_pose("can_0")
        env.step(500)
        np.testing.assert_allclose(env.get_object_pose("can_0"), before, atol=1e-12)

    def test_model_without_gravcomp_warns_on_hide(self, caplog):
        spec = floor_spec()
        add_object_to_spec(spec, "can", "can_0", standing_at(0, 0))
        env = Environment(spec.compile())
        with caplog.at_level(logging.WARNING, logger="mj_manipulator.world.environment"):
            env.hide("can_0")
        assert "gravity compensation" in caplog.text


class TestPoses:
    def test_round_trip_free_and_mocap(self, env):
        rng = np.random.default_rng(7)
        can = env.activate("can", standing_at(0, 0))
        tote = env.activate("yellow_tote", TOTE_POSE)
        for name in (can, tote):
            for _ in range(5):
                axis = rng.normal(size=3)
                pose = make_pose(rotation_about(axis, rng.uniform(-3, 3)), rng.uniform(-1, 1, 3))
                env.set_object_pose(name, pose)
                np.testing.assert_allclose(env.get_object_pose(name), pose, atol=1e-12)
                body = env.data.body(name)  # mj_forward ran: xpos/xmat agree too
                np.testing.assert_allclose(body.xpos, pose[:3, 3], atol=1e-12)
                np.testing.assert_allclose(body.xmat.reshape(3, 3), pose[:3, :3], atol=1e-9)

    def test_set_pose_zeroes_velocity(self, env):
        can = env.activate("can", standing_at(0, 0, 0.5))
        env.step(50)
        env.set_object_pose(can, standing_at(0, 0, 0.5))
        assert not env.data.qvel.any()

    def test_mocap_fixture_is_not_moved_by_physics(self, env):
        tote = env.activate("yellow_tote", TOTE_POSE)
        can = env.activate("can", standing_at(0.6, 0.0, 0.35))
        env.step(500)
        np.testing.assert_allclose(env.get_object_pose(tote), TOTE_POSE)
        assert env.is_active(can)

    def test_bad_pose_input(self, env):
        can = env.activate("can", standing_at(0, 0))
        with pytest.raises(ValueError, match="pose"):
            env.set_object_pose(can, np.zeros((4, 4)))
        with pytest.raises(ValueError, match="hidden"):
            env.set_object_pose("can_2", standing_at(0, 0))


class TestContainers:
    @pytest.mark.parametrize("container_type", ["yellow_tote", "recycle_bin"])
    def test_can_dropped_into_container_rests_inside_its_cavity(self, container_type):
        env = Environment.from_spec(floor_spec(), objects={"can": 2, container_type: 1})
        pose = make_pose(rotation_about([0, 0, 1], 0.4), [0.6, 0, 0])
        container = env.activate(container_type, pose)
        can = env.activate("can", standing_at(0.65, 0.05, 0.4))
        outside = env.activate("can", standing_at(-0.3, 0.0, 0.0))
        env.step(1500)
        opening = get_object_type(container_type).opening
        assert env.object_in_container(can, container)
        assert not env.object_in_container(outside, container)
        # Resting upright on the inner floor.
        can_pose = env.get_object_pose(can)
        assert can_pose[2, 3] == pytest.approx(opening.floor_height, abs=2e-3)
        np.testing.assert_allclose(can_pose[:3, 2], [0, 0, 1], atol=1e-3)

    def test_object_beside_the_tote_is_not_inside(self, env):
        tote = env.activate("yellow_tote", TOTE_POSE)
        can = env.activate("can", standing_at(0.6 + 0.5, 0.0, 0.0))  # beside the tote
        env.forward()
        assert not env.object_in_container(can, tote)
        with pytest.raises(ValueError, match="not a container"):
            env.object_in_container(tote, can)


class TestSnapshotRestore:
    def test_restore_is_exact_and_replays_bitwise(self, env):
        env.activate("can", standing_at(0, 0, 0.2))
        env.activate("spam_can", standing_at(0.3, 0, 0.1))
        env.data.ctrl[:] = 0.0
        env.step(100)
        state = env.snapshot()
        env.step(200)
        reference = env.data.qpos.copy()

        env.hide("can_0")
        env.activate("can", standing_at(0.5, 0.5, 0.5))
        env.activate("yellow_tote", TOTE_POSE)
        env.step(30)
        env.restore(state)
        assert env.active_objects() == ["can_0", "spam_can_0"]
        assert env.data.time == state.time
        np.testing.assert_array_equal(env.data.qpos, state.qpos)
        np.testing.assert_array_equal(env.data.qvel, state.qvel)
        np.testing.assert_array_equal(env.data.mocap_pos, state.mocap_pos)
        env.step(200)
        np.testing.assert_array_equal(env.data.qpos, reference)

    def test_restore_brings_model_fields_back(self, env):
        can = env.activate("can", standing_at(0, 0))
        state = env.snapshot()
        geoms = env.object_geom_ids(can)
        fields = (env.model.geom_contype[geoms].copy(), env.model.geom_rgba[geoms].copy())
        env.hide(can)
        env.restore(state)
        np.testing.assert_array_equal(env.model.geom_contype[geoms], fields[0])
        np.testing.assert_array_equal(env.model.geom_rgba[geoms], fields[1])
        assert env.model.body_gravcomp[env.object_body_id(can)] == 0.0
        assert env.is_active(can) and contacts_of(env, can) > 0

    def test_restore_hidden_state_after_activation(self, env):
        state = env.snapshot()
        can = env.activate("can", standing_at(0, 0))
        env.restore(state)
        assert not env.is_active(can)
        assert env.model.body_gravcomp[env.object_body_id(can)] == 1.0
        assert env.activate("can", standing_at(0, 0)) == can

    def test_snapshot_arrays_are_read_only_copies(self, env):
        state = env.snapshot()
        assert isinstance(state, EnvironmentState)
        env.activate("can", standing_at(0, 0, 0.3))
        assert not np.array_equal(state.qpos, env.data.qpos)
        with pytest.raises(ValueError):
            state.qpos[0] = 1.0

    def test_reset_returns_to_construction(self, env):
        initial = env.data.qpos.copy()
        env.activate("can", standing_at(0, 0, 0.3))
        env.step(10)
        env.reset()
        assert env.active_objects() == [] and env.data.time == 0.0
        np.testing.assert_array_equal(env.data.qpos, initial)

    def test_bad_state(self, env):
        other = Environment.from_spec(floor_spec(), objects={"can": 1})
        with pytest.raises(ValueError, match="different model"):
            env.restore(other.snapshot())
        with pytest.raises(TypeError, match="EnvironmentState"):
            env.restore({"qpos": env.data.qpos})


class TestFork:
    def test_fork_starts_equal_with_own_model_and_data(self, env):
        env.activate("can", standing_at(0, 0, 0.2))
        env.step(20)
        fork = env.fork()
        assert fork.model is not env.model and fork.data is not env.data
        np.testing.assert_array_equal(fork.data.qpos, env.data.qpos)
        np.testing.assert_array_equal(fork.data.xpos, env.data.xpos)
        assert fork.active_objects() == env.active_objects()

    def test_nothing_done_in_the_fork_leaks_into_the_parent(self, env):
        can = env.activate("can", standing_at(0, 0))
        state = env.snapshot()
        contype = env.model.geom_contype.copy()
        fork = env.fork()
        fork.hide(can)
        fork.activate("can", standing_at(0.3, 0, 0.4))
        fork.activate("yellow_tote", TOTE_POSE)
        fork.set_object_pose("yellow_tote_0", standing_at(1, 1))
        fork.step(100)
        assert env.active_objects() == [can]
        np.testing.assert_array_equal(env.model.geom_contype, contype)
        np.testing.assert_array_equal(env.data.qpos, state.qpos)
        np.testing.assert_array_equal(env.data.mocap_pos, state.mocap_pos)
        assert env.data.time == state.time

    def test_nothing_done_in_the_parent_leaks_into_the_fork(self, env):
        fork = env.fork()
        state = fork.snapshot()
        contype = fork.model.geom_contype.copy()
        env.activate("can", standing_at(0, 0, 0.3))
        env.activate("yellow_tote", TOTE_POSE)
        env.step(100)
        assert fork.active_objects() == []
        np.testing.assert_array_equal(fork.model.geom_contype, contype)
        np.testing.assert_array_equal(fork.data.qpos, state.qpos)

    def test_model_sharing_fork_isolates_data_and_refuses_model_changes(self, env):
        can = env.activate("can", standing_at(0, 0))
        fork = env.fork(share_model=True)
        assert fork.model is env.model and fork.data is not env.data
        qpos = env.data.qpos.copy()
        fork.set_object_pose(can, standing_at(0.5, 0.5, 0.5))
        fork.step(50)
        np.testing.assert_array_equal(env.data.qpos, qpos)
        with pytest.raises(RuntimeError, match="shares its parent's model"):
            fork.hide(can)
        with pytest.raises(RuntimeError, match="shares its parent's model"):
            fork.activate("can", standing_at(0.2, 0))
        fork.restore(env.snapshot())  # same registry state: allowed
        np.testing.assert_array_equal(fork.data.qpos, env.data.qpos)

    def test_parent_snapshot_restores_into_fork(self, env):
        env.activate("can", standing_at(0, 0, 0.2))
        state = env.snapshot()
        fork = env.fork()
        fork.hide_all()
        fork.restore(state)
        assert fork.active_objects() == ["can_0"]
        fork.step(50)
        env.step(50)
        np.testing.assert_array_equal(fork.data.qpos, env.data.qpos)


class TestStepping:
    def test_step_counts_and_validates(self, env):
        dt = env.model.opt.timestep
        env.step(3)
        assert env.data.time == pytest.approx(3 * dt)
        env.step(0)
        assert env.data.time == pytest.approx(3 * dt)
        with pytest.raises(ValueError, match="n must be >= 0"):
            env.step(-1)
        for bad in (1.5, True):
            with pytest.raises(TypeError, match="n must be an integer"):
                env.step(bad)

    def test_forward_updates_kinematics(self, env):
        can = env.activate("can", standing_at(0, 0))
        adr = env.model.jnt_qposadr[env.model.body_jntadr[env.object_body_id(can)]]
        env.data.qpos[adr : adr + 3] = [0.1, 0.2, 0.3]
        env.forward()
        np.testing.assert_allclose(env.data.body(can).xpos, [0.1, 0.2, 0.3])


def test_mj_environment_reexport():
    import mj_environment

    assert mj_environment.Environment is Environment


def test_objects_on_a_franka_scene(builtin_panda):
    """Pooled objects added to the Panda scene: a can dropped on a worktop rests on its top."""
    spec = builtin_panda.spec()
    worktop_pose = make_pose(translation=[0.0, -0.9, 0.3])
    env = Environment.from_spec(spec, objects={"can": 2}, fixtures={"worktop": [worktop_pose]})
    assert env.model.body("link7").id > 0  # still the Panda scene
    assert env.active_objects() == ["worktop_0"]
    if env.model.nkey:
        mujoco.mj_resetDataKeyframe(env.model, env.data, 0)
        env.forward()
    top = worktop_pose[2, 3] + get_object_type("worktop").height
    can = env.activate("can", standing_at(0.1, -0.9, top + 0.02))
    dp, _ = pose_error(env.get_object_pose(can), standing_at(0.1, -0.9, top + 0.02))
    assert dp < 1e-12
    env.step(800)
    assert env.get_object_pose(can)[2, 3] == pytest.approx(top, abs=2e-3)
    assert env.get_object_pose("can_1")[2, 3] == PARK_DEPTH
    fork = env.fork()
    fork.hide(can)
    assert env.is_active(can)


class TestHomeKeyframe:
    """An Environment starts at (and resets to) the model's ``home`` keyframe, else qpos0."""

    @staticmethod
    def home_of(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        key = model.key(HOME_KEYFRAME)
        return key.qpos.copy(), key.ctrl.copy()

    def test_panda_starts_at_home(self, builtin_panda):
        env = Environment(builtin_panda.spec())
        qpos, ctrl = self.home_of(env.model)
        np.testing.assert_array_equal(env.data.qpos, qpos)
        np.testing.assert_array_equal(env.data.ctrl, ctrl)
        assert not np.array_equal(env.data.qpos, env.model.qpos0)
        # mj_forward ran: the hand sits where the home configuration puts it
        scratch = mujoco.MjData(env.model)
        scratch.qpos[:] = qpos
        mujoco.mj_kinematics(env.model, scratch)
        np.testing.assert_allclose(env.data.body("hand").xpos, scratch.body("hand").xpos)

    def test_every_constructor_starts_at_home(self, builtin_panda):
        spec = builtin_panda.spec()
        by_spec = Environment(spec)
        qpos, _ = self.home_of(by_spec.model)
        for env in (Environment.from_model(by_spec.model), Environment(by_spec.model)):
            np.testing.assert_array_equal(env.data.qpos, qpos)
        pooled = Environment.from_spec(spec, objects={"can": 2})
        arm = slice(0, qpos.size)
        np.testing.assert_array_equal(pooled.data.qpos[arm], qpos)
        assert pooled.active_objects() == []
        assert pooled.get_object_pose("can_0")[2, 3] == PARK_DEPTH

    def test_reset_and_fork_return_to_home(self, builtin_panda):
        env = Environment.from_spec(builtin_panda.spec(), objects={"can": 1})
        home = env.data.qpos.copy()
        env.activate("can", standing_at(0.5, 0.0, 0.3))
        env.data.qpos[:7] = 0.1
        env.step(5)
        fork = env.fork()
        state = env.snapshot()
        env.reset()
        np.testing.assert_array_equal(env.data.qpos, home)
        assert env.active_objects() == [] and env.data.time == 0.0
        env.restore(state)  # snapshots still bring back what they captured
        np.testing.assert_array_equal(env.data.qpos, state.qpos)
        np.testing.assert_array_equal(fork.data.qpos, state.qpos)  # forks copy the live state
        fork.reset()
        np.testing.assert_array_equal(fork.data.qpos, home)

    def test_model_without_home_starts_at_qpos0(self):
        spec = floor_spec()
        spec.compiler.degree = False
        link = spec.worldbody.add_body(name="link", pos=[0, 0, 1])
        link.add_joint(name="hinge", type=mujoco.mjtJoint.mjJNT_HINGE, ref=0.3)
        link.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0])
        spec.add_key(name="elsewhere", qpos=[1.0])  # only "home" is special
        env = Environment(spec)
        assert env.model.nkey == 1
        np.testing.assert_array_equal(env.data.qpos, env.model.qpos0)
        assert env.data.qpos[0] == pytest.approx(0.3)
        env.data.qpos[0] = 2.0
        env.reset()
        np.testing.assert_array_equal(env.data.qpos, env.model.qpos0)
