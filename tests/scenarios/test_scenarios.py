"""Scenarios: scene parsing, worktop frame, footprints, scattering, apply/reset, discovery."""

from __future__ import annotations

import itertools
import math
import textwrap

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose, pose_inverse, rotation_about
from mj_manipulator.scenarios import (
    SEARCH_PATH_VARIABLE,
    Footprint,
    ScatterError,
    ScatterSettings,
    ScenarioLoadError,
    ScenarioSpec,
    ScenarioSpecError,
    WorktopPose,
    apply_scene,
    find_penetrations,
    fixture_list,
    footprint_of_pose,
    footprint_of_type,
    list_scenarios,
    load_scenario,
    parse_scene,
    pool_sizes,
    reset_scene,
    sample_layout,
    scatter_objects,
)
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.objects import get_object_type

RECYCLING_LIKE = {"objects": {"can": 5}, "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]}}
MIXED = {
    "objects": {"can": 6, "spam_can": 2, "cracker_box": 2},
    "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]},
    "spawn_count": 7,
}
# The catalog worktop plate (0.80 x 0.60 x 0.04 m), raised and turned so that the worktop
# frame differs from the world frame in every respect.
WORKTOP_PLATE_POSE = make_pose(rotation_about([0, 0, 1], 0.4), [0.45, -0.1, 0.70])


def floor_spec() -> mujoco.MjSpec:
    """A world with a floor plane and a light."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    spec.worldbody.add_light(pos=[0, 0, 3])
    return spec


def build_env(scene=MIXED, spec: mujoco.MjSpec | None = None) -> tuple[Environment, WorktopPose]:
    """Floor + catalog worktop plate + the scene's pools and fixtures; the reported worktop."""
    fixtures = {**fixture_list(scene), "worktop": [WORKTOP_PLATE_POSE]}
    env = Environment.from_spec(spec or floor_spec(), objects=pool_sizes(scene), fixtures=fixtures)
    return env, WorktopPose.from_object(env, "worktop_0", margin=0.03)


def worktop_footprints(env: Environment, worktop: WorktopPose, names) -> dict[str, Footprint]:
    """Footprints of objects ``names`` recomputed from their current poses."""
    return {
        n: footprint_of_pose(env.object_type_name(n), worktop.to_worktop(env.get_object_pose(n)))
        for n in names
    }


# ---------------------------------------------------------------------- parsing


class TestScenarioSpec:
    def test_parse_recycling_like_scene(self):
        spec = ScenarioSpec.from_dict(RECYCLING_LIKE)
        assert dict(spec.objects) == {"can": 5}
        (tote,) = spec.fixtures["yellow_tote"]
        np.testing.assert_allclose(tote, make_pose(translation=[0.0, 0.45, 0.0]))
        assert spec.spawn_count is None and spec.seed is None
        assert spec.pool() == ["can"] * 5 and spec.spawn_total == 5

    def test_subset_seed_and_round_trip(self):
        spec = parse_scene({**MIXED, "seed": 11})
        assert spec.pool_total == 10 and spec.spawn_total == 7 and spec.seed == 11
        assert spec.pool() == ["can"] * 6 + ["cracker_box"] * 2 + ["spam_can"] * 2
        again = parse_scene(spec.to_dict())
        assert dict(again.objects) == dict(spec.objects) and again.seed == 11
        np.testing.assert_array_equal(
            again.fixtures["yellow_tote"][0], spec.fixtures["yellow_tote"][0]
        )

    def test_fixture_given_as_4x4_pose(self):
        pose = make_pose(rotation_about([0, 0, 1], 0.5), [0.1, 0.2, 0.0])
        spec = parse_scene({"fixtures": {"recycle_bin": [pose]}})
        np.testing.assert_allclose(spec.fixtures["recycle_bin"][0], pose)

    def test_spec_is_read_only(self):
        spec = parse_scene(RECYCLING_LIKE)
        with pytest.raises(TypeError):
            spec.objects["can"] = 9
        with pytest.raises(ValueError):
            spec.fixtures["yellow_tote"][0][0, 3] = 1.0

    def test_empty_scene_is_valid(self):
        spec = parse_scene({})
        assert spec.pool() == [] and dict(spec.fixtures) == {}

    def test_unknown_key_lists_valid_keys(self):
        with pytest.raises(ScenarioSpecError, match=r"unknown key 'objs'.*objects, fixtures"):
            parse_scene({"objs": {"can": 1}})

    def test_unknown_object_type_lists_graspable_types(self):
        with pytest.raises(ValueError, match=r"scene\['objects'\].*'cann'.*can, cracker_box"):
            parse_scene({"objects": {"cann": 2}})

    def test_wrong_category_is_named(self):
        with pytest.raises(ScenarioSpecError, match=r"'yellow_tote' is a container.*graspable"):
            parse_scene({"objects": {"yellow_tote": 1}})
        with pytest.raises(ScenarioSpecError, match=r"'can' is a graspable.*recycle_bin"):
            parse_scene({"fixtures": {"can": [[0, 0, 0]]}})

    @pytest.mark.parametrize("count", [-1, 2.5, True, "3"])
    def test_bad_counts(self, count):
        with pytest.raises(ScenarioSpecError, match=r"scene\['objects'\]\['can'\]"):
            parse_scene({"objects": {"can": count}})

    @pytest.mark.parametrize(
        ("poses", "message"),
        [
            ([[0.0, 0.1]], r"\['yellow_tote'\]\[0\] must be \[x, y, z\] or a 4x4 pose"),
            ([[0.0, 0.1, np.nan]], r"\[0\] contains NaN"),
            ([np.diag([2.0, 1.0, 1.0, 1.0])], r"\[0\] rotation block"),
            ([[0, 0, 0], "here"], r"\[1\] must be"),
            ([0.0, 0.45, 0.0], r"wrap a single position in a list"),
            ("left", r"must be a list"),
        ],
    )
    def test_bad_fixture_poses(self, poses, message):
        with pytest.raises(ScenarioSpecError, match=r"scene\['fixtures'\].*" + message):
            parse_scene({"fixtures": {"yellow_tote": poses}})

    def test_bad_spawn_count_and_seed(self):
        with pytest.raises(ScenarioSpecError, match=r"spawn_count'\] = 6 exceeds the pool of 5"):
            parse_scene({**RECYCLING_LIKE, "spawn_count": 6})
        with pytest.raises(ScenarioSpecError, match=r"spawn_count'\] must be >= 0"):
            parse_scene({**RECYCLING_LIKE, "spawn_count": -1})
        with pytest.raises(ScenarioSpecError, match=r"seed'\] must be an integer"):
            parse_scene({**RECYCLING_LIKE, "seed": "abc"})

    def test_not_a_dict(self):
        with pytest.raises(TypeError, match="scene must be a dict"):
            parse_scene([("objects", {})])
        with pytest.raises(ScenarioSpecError, match=r"scene\['objects'\] must map"):
            parse_scene({"objects": ["can"]})


class TestEnvironmentHelpers:
    def test_pool_sizes_cover_every_scene(self):
        other = {"objects": {"can": 2, "ball": 3}, "fixtures": {"recycle_bin": [[0, 0, 0]] * 2}}
        assert pool_sizes(MIXED) == {"can": 6, "cracker_box": 2, "spam_can": 2}
        assert pool_sizes(MIXED, other) == {"ball": 3, "can": 6, "cracker_box": 2, "spam_can": 2}
        with_fixtures = pool_sizes(MIXED, other, include_fixtures=True)
        assert with_fixtures["recycle_bin"] == 2 and with_fixtures["yellow_tote"] == 1

    def test_fixture_list_in_worktop_or_world_frame(self):
        worktop = WorktopPose(WORKTOP_PLATE_POSE, (0.8, 0.6))
        local = fixture_list(RECYCLING_LIKE)
        world = fixture_list(RECYCLING_LIKE, worktop)
        np.testing.assert_allclose(local["yellow_tote"][0][:3, 3], [0.0, 0.45, 0.0])
        np.testing.assert_allclose(
            world["yellow_tote"][0], WORKTOP_PLATE_POSE @ local["yellow_tote"][0]
        )

    def test_env_built_from_helpers_has_hidden_pools(self):
        env, _ = build_env(MIXED)
        assert len(env.hidden_objects("can")) == 6 and len(env.hidden_objects("cracker_box")) == 2
        assert env.active_objects() == ["worktop_0", "yellow_tote_0"]


# ---------------------------------------------------------------------- worktop and footprints


class TestWorktopPose:
    def test_from_catalog_object_is_its_top_face(self):
        _, worktop = build_env(RECYCLING_LIKE)
        top = WORKTOP_PLATE_POSE[:3, 3] + [0, 0, get_object_type("worktop").height]
        np.testing.assert_allclose(worktop.pose[:3, 3], top)
        np.testing.assert_allclose(worktop.pose[:3, :3], WORKTOP_PLATE_POSE[:3, :3])
        assert worktop.size == (0.8, 0.6) and worktop.height == pytest.approx(0.74)
        assert worktop.usable_half_extents == pytest.approx((0.37, 0.27))

    def test_from_box_geom_matches_catalog_object(self):
        env, from_object = build_env(RECYCLING_LIKE)
        geom = env.object_geom_ids("worktop_0")[0]
        from_geom = WorktopPose.from_box_geom(env.model, env.data, geom)
        np.testing.assert_allclose(from_geom.pose, from_object.pose, atol=1e-12)
        assert from_geom.size == pytest.approx(from_object.size)
        with pytest.raises(ValueError, match="not a box"):
            WorktopPose.from_box_geom(env.model, env.data, "floor")

    def test_frame_conversions_are_inverse(self):
        worktop = WorktopPose(WORKTOP_PLATE_POSE, (0.8, 0.6))
        pose = make_pose(rotation_about([1, 2, 3], 0.7), [0.1, -0.2, 0.3])
        np.testing.assert_allclose(worktop.to_worktop(worktop.to_world(pose)), pose, atol=1e-12)
        np.testing.assert_allclose(worktop.to_world(pose), WORKTOP_PLATE_POSE @ pose)
        point = np.array([0.3, 0.2, 1.0])
        np.testing.assert_allclose(worktop.point_to_world(worktop.point_to_worktop(point)), point)
        np.testing.assert_allclose(
            worktop.point_to_worktop(point), (pose_inverse(WORKTOP_PLATE_POSE) @ [*point, 1])[:3]
        )

    def test_validation(self):
        with pytest.raises(ValueError, match="size must be two positive"):
            WorktopPose(np.eye(4), (0.8,))
        with pytest.raises(ValueError, match="margin must be"):
            WorktopPose(np.eye(4), (0.8, 0.6), margin=0.3)
        with pytest.raises(ValueError, match="pose"):
            WorktopPose(np.eye(3), (0.8, 0.6))
        assert not WorktopPose(np.eye(4), (1, 1)).pose.flags.writeable


def brute_force_gap(a: Footprint, b: Footprint, n: int = 400) -> float:
    """Gap between two footprints from densely sampled boundaries (positive part only)."""

    def boundary(fp: Footprint) -> np.ndarray:
        if fp.is_disc:
            t = np.linspace(0, 2 * np.pi, n, endpoint=False)
            return np.asarray(fp.center) + fp.radius * np.c_[np.cos(t), np.sin(t)]
        corners = fp.corners()
        t = np.linspace(0, 1, n // 4, endpoint=False)[:, None]
        return np.vstack(
            [c + t * (d - c) for c, d in zip(corners, np.roll(corners, -1, 0), strict=True)]
        )

    pa, pb = boundary(a), boundary(b)
    return float(np.min(np.linalg.norm(pa[:, None] - pb[None], axis=2)))


def random_footprint(rng: np.random.Generator) -> Footprint:
    centre = rng.uniform(-0.2, 0.2, 2)
    if rng.random() < 0.4:
        return Footprint.disc(centre, rng.uniform(0.02, 0.1))
    return Footprint.rectangle(centre, rng.uniform(0.02, 0.12, 2), rng.uniform(-np.pi, np.pi))


class TestFootprint:
    def test_distance_matches_brute_force(self):
        rng = np.random.default_rng(0)
        apart = overlapping = 0
        for _ in range(150):
            a, b = random_footprint(rng), random_footprint(rng)
            gap = a.distance(b)
            assert gap == pytest.approx(b.distance(a), abs=1e-12)
            sampled = brute_force_gap(a, b)
            if gap > 0:
                apart += 1
                # Sampling can only overestimate the true gap, by at most the sample spacing.
                assert gap <= sampled + 1e-12 and sampled - gap < 2e-3
            else:
                overlapping += 1
                assert _overlap_witness(a, b)
        assert apart > 30 and overlapping > 30

    def test_touching_and_nested_shapes(self):
        square = Footprint.rectangle((0, 0), (0.1, 0.1))
        assert square.distance(Footprint.disc((0.15, 0), 0.05)) == pytest.approx(0.0)
        assert square.distance(Footprint.rectangle((0.3, 0), (0.1, 0.1))) == pytest.approx(0.1)
        assert square.distance(Footprint.disc((0, 0), 0.01)) < 0  # disc inside the square
        diamond = Footprint.rectangle((0.3, 0), (0.1, 0.1), math.pi / 4)
        assert square.distance(diamond) == pytest.approx(0.3 - 0.1 - 0.1 * math.sqrt(2))

    def test_fits_inside(self):
        assert Footprint.disc((0.25, 0), 0.05).fits_inside(0.3, 0.3)
        assert not Footprint.disc((0.26, 0), 0.05).fits_inside(0.3, 0.3)
        long_box = Footprint.rectangle((0, 0), (0.2, 0.02))
        assert long_box.fits_inside(0.25, 0.25)
        assert not Footprint.rectangle((0, 0), (0.2, 0.02), math.pi / 2).fits_inside(0.25, 0.1)

    def test_object_footprints(self):
        can = footprint_of_type("can", 0.1, 0.2, 1.0)
        assert can.is_disc and can.radius == pytest.approx(0.033)
        box = footprint_of_type("cracker_box", 0, 0, 0.3)
        assert box.half_extents == pytest.approx((0.079, 0.030)) and box.yaw == pytest.approx(0.3)
        upright = footprint_of_pose(
            "yellow_tote", make_pose(rotation_about([0, 0, 1], 0.2), [1, 2, 0])
        )
        assert upright.yaw == pytest.approx(0.2) and upright.center == pytest.approx((1, 2))
        tilted = footprint_of_pose("cracker_box", make_pose(rotation_about([1, 0, 0], 0.5)))
        assert tilted.is_disc and tilted.radius >= 0.105  # covers the half height

    def test_bad_footprints(self):
        with pytest.raises(ValueError, match="exactly one"):
            Footprint((0, 0))
        with pytest.raises(ValueError, match="radius must be positive"):
            Footprint.disc((0, 0), -1)
        with pytest.raises(ValueError, match="center must be"):
            Footprint.disc((0, 0, 0), 1)


def _overlap_witness(a: Footprint, b: Footprint) -> bool:
    """True when some grid point lies inside both footprints grown by one grid step."""
    r = max(a.bounding_radius, b.bounding_radius)
    lo = np.minimum(a.center, b.center) - r
    hi = np.maximum(a.center, b.center) + r
    n = 160
    xs, ys = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    pts = np.c_[xs.ravel(), ys.ravel()]
    slack = float(np.max(hi - lo)) / (n - 1)  # one grid step, so thin overlaps are not missed

    def inside(fp: Footprint) -> np.ndarray:
        if fp.is_disc:
            return np.linalg.norm(pts - fp.center, axis=1) <= fp.radius + slack
        c, s = math.cos(fp.yaw), math.sin(fp.yaw)
        local = (pts - fp.center) @ np.array([[c, -s], [s, c]])
        return np.all(np.abs(local) <= np.asarray(fp.half_extents) + slack, axis=1)

    return bool(np.any(inside(a) & inside(b)))


# ---------------------------------------------------------------------- scattering


class TestSampleLayout:
    def test_layouts_are_inside_and_separated_for_many_seeds(self):
        worktop = WorktopPose(np.eye(4), (0.8, 0.6), margin=0.03)
        tote = footprint_of_pose("yellow_tote", make_pose(translation=[0.0, 0.45, 0.0]))
        keep_out = Footprint.disc((-0.4, 0.0), 0.15)
        types = ["can"] * 6 + ["spam_can"] * 2 + ["cracker_box"] * 2
        settings = ScatterSettings(clearance=0.03)
        for seed in range(10):
            layout = sample_layout(
                types,
                worktop,
                np.random.default_rng(seed),
                obstacles=tote,
                keep_out=keep_out,
                settings=settings,
            )
            assert [p.type_name for p in layout] == types
            for p in layout:
                assert p.footprint.fits_inside(0.37, 0.27)
                assert p.footprint.distance(tote) >= 0.03
                assert p.footprint.distance(keep_out) >= 0.03
            for p, q in itertools.combinations(layout, 2):
                assert p.footprint.distance(q.footprint) >= 0.03

    def test_same_seed_same_layout(self):
        worktop = WorktopPose(np.eye(4), (0.8, 0.6))
        a = sample_layout(["can"] * 5, worktop, np.random.default_rng(4))
        b = sample_layout(["can"] * 5, worktop, np.random.default_rng(4))
        c = sample_layout(["can"] * 5, worktop, np.random.default_rng(5))
        assert [(p.x, p.y, p.yaw) for p in a] == [(p.x, p.y, p.yaw) for p in b]
        assert [(p.x, p.y) for p in a] != [(p.x, p.y) for p in c]

    def test_impossible_fits_are_reported(self):
        worktop = WorktopPose(np.eye(4), (0.4, 0.3), margin=0.02)
        rng = np.random.default_rng(0)
        with pytest.raises(ScatterError, match=r"cannot fit 25 objects.*need .* m\^2"):
            sample_layout(["cracker_box"] * 25, worktop, rng)
        with pytest.raises(ScatterError, match="does not fit inside the worktop"):
            sample_layout(["cracker_box"], WorktopPose(np.eye(4), (0.15, 0.15), margin=0.0), rng)
        # Passes the area bound but cannot be packed: 7 cans in a 0.26 x 0.26 m square.
        settings = ScatterSettings(clearance=0.03, tries_per_object=100, restarts=5)
        with pytest.raises(ScatterError, match="could not fit 7 objects") as info:
            sample_layout(
                ["can"] * 7, WorktopPose(np.eye(4), (0.3, 0.3), margin=0.02), rng, settings=settings
            )
        assert info.value.requested == 7 and 0 < info.value.placed < 7

    def test_bad_arguments(self):
        worktop = WorktopPose(np.eye(4), (0.8, 0.6))
        with pytest.raises(TypeError, match=r"rng must be a numpy\.random\.Generator"):
            sample_layout(["can"], worktop, 3)
        with pytest.raises(ValueError, match="unknown object type"):
            sample_layout(["tin"], worktop, np.random.default_rng())
        with pytest.raises(TypeError, match="keep_out must hold Footprint"):
            sample_layout(["can"], worktop, np.random.default_rng(), keep_out=[(0, 0)])
        with pytest.raises(ValueError, match="clearance must be"):
            ScatterSettings(clearance=-0.1)


class TestScatterObjects:
    def test_objects_are_stable_separated_and_not_penetrating(self):
        env, worktop = build_env(MIXED)
        tote_fp = footprint_of_pose("yellow_tote", fixture_list(MIXED)["yellow_tote"][0])
        types = ["can"] * 6 + ["spam_can"] * 2 + ["cracker_box"] * 2
        result = scatter_objects(env, types, worktop, np.random.default_rng(1), obstacles=tote_fp)
        names = list(result.names)
        assert sorted(env.object_type_name(n) for n in names) == sorted(types)
        env.forward()
        assert find_penetrations(env, names, tolerance=0.001) == []
        assert all(c.dist > -0.001 for c in env.data.contact[: env.data.ncon])

        start = {n: env.get_object_pose(n) for n in names}
        env.step(int(0.5 / env.model.opt.timestep))
        for name in names:
            pose = env.get_object_pose(name)
            assert np.linalg.norm(pose[:3, 3] - start[name][:3, 3]) < 0.003, name
            assert pose[:3, 2] @ worktop.pose[:3, 2] > 0.9999, f"{name} tipped over"
            assert (
                np.linalg.norm(env.data.qvel[env.model.body_dofadr[env.object_body_id(name)] :][:6])
                < 0.05
            )

        footprints = worktop_footprints(env, worktop, names)
        ux, uy = worktop.usable_half_extents
        for name, fp in footprints.items():
            assert fp.fits_inside(ux + 1e-3, uy + 1e-3), name
            assert fp.distance(tote_fp) >= 0.03 - 1e-3, name
        for a, b in itertools.combinations(names, 2):
            assert footprints[a].distance(footprints[b]) >= 0.03 - 2e-3, (a, b)

    def test_same_seed_same_poses_in_separate_environments(self):
        poses = []
        for seed in (7, 7, 8):
            env, worktop = build_env(RECYCLING_LIKE)
            result = scatter_objects(env, ["can"] * 5, worktop, np.random.default_rng(seed))
            poses.append(np.stack([result.poses[n] for n in result.names]))
        np.testing.assert_array_equal(poses[0], poses[1])
        assert not np.allclose(poses[0], poses[2])

    def test_untracked_obstacle_is_found_by_contacts_and_avoided(self):
        spec = floor_spec()
        # A wide slab lying on the worktop that the layout sampler is not told about.
        corner = WORKTOP_PLATE_POSE @ make_pose(translation=[-0.15, 0.0, 0.04 + 0.02])
        slab = spec.worldbody.add_body(name="slab", pos=corner[:3, 3])
        slab.quat = [math.cos(0.2), 0, 0, math.sin(0.2)]
        slab.add_geom(name="slab", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.3, 0.02])
        env, worktop = build_env(RECYCLING_LIKE, spec)
        result = scatter_objects(env, ["can"] * 5, worktop, np.random.default_rng(0))
        assert result.redraws > 0
        env.forward()
        assert find_penetrations(env, result.names) == []
        slab_id = env.model.geom("slab").id
        touching = [c for c in env.data.contact[: env.data.ncon] if slab_id in (c.geom1, c.geom2)]
        assert all(c.dist > -0.001 for c in touching)

    def test_failure_activates_nothing(self):
        env, worktop = build_env({"objects": {"cracker_box": 2}})
        small = WorktopPose(worktop.pose, (0.12, 0.12), margin=0.0)
        with pytest.raises(ScatterError):
            scatter_objects(env, ["cracker_box"], small, np.random.default_rng(0))
        assert env.active_objects() == ["worktop_0"]
        with pytest.raises(ValueError, match=r"3 'cracker_box' requested.*only 2 hidden"):
            scatter_objects(env, ["cracker_box"] * 3, worktop, np.random.default_rng(0))


# ---------------------------------------------------------------------- apply and reset


class TestApplyScene:
    def test_record_describes_spawned_objects_and_fixtures(self):
        env, worktop = build_env(MIXED)
        record = apply_scene(env, MIXED, worktop, 3)
        assert record.seed == 3 and len(record.objects) == 7
        assert set(record.objects.values()) <= {"can", "spam_can", "cracker_box"}
        assert record.fixtures == {"yellow_tote_0": "yellow_tote"}
        expected = worktop.pose @ make_pose(translation=[0.0, 0.45, 0.0])
        np.testing.assert_allclose(env.get_object_pose("yellow_tote_0"), expected, atol=1e-12)
        assert sorted(env.active_objects()) == sorted(
            ["worktop_0", *record.fixtures, *record.objects]
        )
        for name, pose in record.poses.items():
            np.testing.assert_array_equal(pose, env.get_object_pose(name))
        assert record.object_names("can") == [n for n in record.objects if n.startswith("can_")]

    def test_spawn_subset_depends_on_seed_only(self):
        env, worktop = build_env(MIXED)
        picks = {s: sorted(apply_scene(env, MIXED, worktop, s).objects.values()) for s in range(8)}
        again = {s: sorted(apply_scene(env, MIXED, worktop, s).objects.values()) for s in range(8)}
        assert picks == again
        assert len({tuple(p) for p in picks.values()}) > 1

    def test_previous_objects_are_hidden_and_worktop_kept(self):
        env, worktop = build_env(MIXED)
        stray = env.activate("cracker_box", make_pose(translation=[2.0, 2.0, 0.0]))
        record = apply_scene(env, {"objects": {"can": 2}}, worktop, 0)
        assert sorted(env.active_objects()) == sorted(["worktop_0", *record.objects])
        assert not env.is_active(stray) and not env.is_active("yellow_tote_0")

    def test_settling_leaves_objects_upright_on_the_worktop(self):
        env, worktop = build_env(MIXED)
        record = apply_scene(env, MIXED, worktop, 5, settle_time=0.3)
        for name in record.objects:
            pose_worktop = worktop.to_worktop(env.get_object_pose(name))
            assert abs(pose_worktop[2, 3]) < 0.001 and pose_worktop[2, 2] > 0.9999, name

    def test_reset_same_and_new_layouts(self):
        env, worktop = build_env(MIXED)
        first = apply_scene(env, MIXED, worktop, np.random.default_rng(42))
        env.step(50)
        same = reset_scene(env, first)
        assert same.seed == first.seed and same.objects == first.objects
        for name in first.objects:
            np.testing.assert_array_equal(same.poses[name], first.poses[name])
        new = reset_scene(env, first, "new")
        assert new.seed != first.seed
        given = reset_scene(env, first, 12345)
        assert given.seed == 12345
        with pytest.raises(ValueError, match="seed must be 'same', 'new'"):
            reset_scene(env, first, "again")

    def test_scene_seed_is_the_default(self):
        env, worktop = build_env(MIXED)
        a = apply_scene(env, {**MIXED, "seed": 9}, worktop)
        b = apply_scene(env, {**MIXED, "seed": 9}, worktop)
        assert a.seed == b.seed == 9
        assert all(np.array_equal(a.poses[n], b.poses[n]) for n in a.objects)

    def test_keep_out_region_stays_free(self):
        env, worktop = build_env(MIXED)
        keep_out = Footprint.disc((0.0, -0.1), 0.18)
        record = apply_scene(env, MIXED, worktop, 2, keep_out=keep_out)
        for fp in worktop_footprints(env, worktop, record.objects).values():
            assert fp.distance(keep_out) >= 0.03 - 1e-3

    def test_same_scene_on_a_worktop_elsewhere(self):
        env, _ = build_env(RECYCLING_LIKE)
        elsewhere = WorktopPose(
            make_pose(rotation_about([0, 0, 1], -1.0), [-1.0, 1.5, 0.0]), (0.8, 0.6)
        )
        record = apply_scene(env, RECYCLING_LIKE, elsewhere, 0)
        tote_local = elsewhere.to_worktop(env.get_object_pose("yellow_tote_0"))
        np.testing.assert_allclose(tote_local[:3, 3], [0.0, 0.45, 0.0], atol=1e-12)
        for name in record.objects:
            local = elsewhere.to_worktop(env.get_object_pose(name))
            assert abs(local[0, 3]) < 0.4 and abs(local[1, 3]) < 0.3

    def test_missing_pool_fails_before_changing_anything(self):
        env, worktop = build_env(RECYCLING_LIKE)
        before = env.active_objects()
        with pytest.raises(ValueError, match=r"can: need 9, have 5.*pool_sizes"):
            apply_scene(env, {"objects": {"can": 9}}, worktop, 0)
        with pytest.raises(ValueError, match=r"recycle_bin: need 1, have 0"):
            apply_scene(env, {"fixtures": {"recycle_bin": [[0, 0, 0]]}}, worktop, 0)
        assert env.active_objects() == before

    def test_bad_arguments(self):
        env, worktop = build_env(RECYCLING_LIKE)
        with pytest.raises(TypeError, match="worktop must be a WorktopPose"):
            apply_scene(env, RECYCLING_LIKE, np.eye(4))
        with pytest.raises(TypeError, match="rng must be"):
            apply_scene(env, RECYCLING_LIKE, worktop, "seed")
        with pytest.raises(ValueError, match="settle_time"):
            apply_scene(env, RECYCLING_LIKE, worktop, 0, settle_time=-1)
        with pytest.raises(ValueError, match="unknown object 'table_0'"):
            apply_scene(env, RECYCLING_LIKE, worktop, 0, keep=["table_0"])


# ---------------------------------------------------------------------- discovery and loading

SCENARIO_FILE = '''
"""Stack nothing; just count.

Longer explanation that is not part of the description.
"""
from functools import reduce  # imported callables are not scenario functions

scene = {"objects": {"ball": 2}}


def count(robot, type_name="ball"):
    """How many objects of a type the robot sees."""
    return len(robot.find_objects(type_name))


def helper(x):
    return x


def _private(robot):
    return None
'''


def write(path, text: str):
    path.write_text(textwrap.dedent(text))
    return path


class TestDiscovery:
    def test_builtin_recycling_is_listed(self):
        infos = {info.name: info for info in list_scenarios()}
        recycling = infos["recycling"]
        assert recycling.description == "Sort every can on the worktop into the yellow tote."
        assert recycling.module == "mj_manipulator.demos.recycling"
        assert recycling.source.name == "recycling.py" and recycling.source.is_file()

    def test_extra_directories_and_environment_variable(self, tmp_path, monkeypatch):
        write(tmp_path / "counting.py", SCENARIO_FILE)
        write(tmp_path / "not_a_scenario.py", "x = 1\n")
        write(tmp_path / "_hidden.py", "scene = {}\n")
        write(tmp_path / "broken_at_import.py", 'raise RuntimeError("boom")\nscene = {}\n')
        write(tmp_path / "recycling.py", '"""A shadowed copy."""\nscene = {}\n')
        names = [info.name for info in list_scenarios([tmp_path])]
        assert names.count("recycling") == 1 and names[0] == "recycling"
        assert {"counting", "broken_at_import"} <= set(names)
        assert "not_a_scenario" not in names and "_hidden" not in names
        counting = next(i for i in list_scenarios([tmp_path]) if i.name == "counting")
        assert counting.description == "Stack nothing; just count." and counting.module is None

        other = tmp_path / "more"
        other.mkdir()
        write(other / "extra_task.py", '"""Extra."""\nscene = {"objects": {}}\n')
        monkeypatch.setenv(SEARCH_PATH_VARIABLE, str(other))
        assert "extra_task" in [info.name for info in list_scenarios()]
        monkeypatch.delenv(SEARCH_PATH_VARIABLE)
        monkeypatch.setenv("HOME", str(tmp_path))
        assert "extra_task" in [info.name for info in list_scenarios(["~/more"])]

    def test_package_names_are_search_entries(self):
        infos = list_scenarios(["mj_manipulator.demos"])
        assert [i.name for i in infos].count("recycling") == 1


class TestLoading:
    def test_load_builtin_by_name(self):
        scenario = load_scenario("recycling")
        assert scenario.name == "recycling"
        assert dict(scenario.spec.objects) == {"can": 5}
        assert "sort_all" in scenario.functions and "sort_one" in scenario.functions
        assert scenario.description.startswith("Sort every can")

    def test_load_by_path_and_by_name_from_search_path(self, tmp_path):
        path = write(tmp_path / "counting.py", SCENARIO_FILE)
        for source in (path, str(path)):
            scenario = load_scenario(source)
            assert scenario.name == "counting" and scenario.source == path.resolve()
            assert list(scenario.functions) == ["count"]
            assert dict(scenario.spec.objects) == {"ball": 2}
        assert load_scenario("counting", [tmp_path]).functions["count"].__name__ == "count"

    def test_unknown_name_lists_available_scenarios(self):
        with pytest.raises(ValueError, match=r"unknown scenario 'recyling'.*recycling"):
            load_scenario("recyling")

    def test_missing_file(self, tmp_path):
        with pytest.raises(FileNotFoundError, match="no scenario file"):
            load_scenario(tmp_path / "absent.py")

    def test_file_that_fails_to_import(self, tmp_path):
        path = write(tmp_path / "bad_task.py", "scene = {}\n1 / 0\n")
        with pytest.raises(ScenarioLoadError, match=r"bad_task\.py.*ZeroDivisionError") as info:
            load_scenario(path)
        assert isinstance(info.value.__cause__, ZeroDivisionError)
        assert isinstance(info.value, ImportError)
        with pytest.raises(ScenarioLoadError, match="bad_task"):
            load_scenario("bad_task", [tmp_path])

    def test_file_without_scene_or_with_a_bad_scene(self, tmp_path):
        with pytest.raises(ScenarioLoadError, match="defines no module-level `scene`"):
            load_scenario(write(tmp_path / "empty.py", "x = 1\n"))
        bad = write(tmp_path / "typo.py", 'scene = {"object": {"can": 1}}\n')
        with pytest.raises(ScenarioSpecError, match=r"typo\.py.*unknown key 'object'"):
            load_scenario(bad)


class TestBinding:
    def test_bound_functions_need_no_robot_argument(self, tmp_path):
        scenario = load_scenario(write(tmp_path / "counting.py", SCENARIO_FILE))
        robot = FakeRobot(["ball_0", "ball_1"])
        bound = scenario.bind(robot)
        count = bound["count"]
        assert count.func is scenario.functions["count"] and count.args == (robot,)
        assert count() == 2 and count(type_name="can") == 0
        assert count.__name__ == "count" and count.__doc__.startswith("How many")

    def test_recycling_sort_all_bound(self):
        robot = FakeRobot([f"can_{i}" for i in range(5)])
        summary = load_scenario("recycling").bind(robot)["sort_all"]()
        assert summary["sorted"] == [f"can_{i}" for i in range(5)]
        assert summary["remaining"] == 0 and summary["failed"] == []
        assert robot.in_tote == summary["sorted"] and robot.calls[-1] == "go_home"


# ---------------------------------------------------------------------- the recycling scenario


class FakeRobot:
    """Stands in for RobotBase: cans on a table, one tote, scripted failures."""

    def __init__(
        self,
        cans,
        *,
        unpickable=(),
        unplaceable=(),
        raising=(),
        report_sorted=False,
        holding_method=False,
    ):
        self.on_table = list(cans)
        self.in_tote: list[str] = []
        self.held: str | None = None
        self.unpickable, self.unplaceable, self.raising = (
            set(unpickable),
            set(unplaceable),
            set(raising),
        )
        self.report_sorted = report_sorted
        self.holding_method = holding_method
        self.calls: list[str] = []

    @property
    def holding(self):
        return (lambda: self.held) if self.holding_method else self.held

    def find_objects(self, type_name):
        visible = self.on_table + (self.in_tote if self.report_sorted else [])
        return [n for n in visible if n.startswith(type_name + "_")]

    def pickup(self, target=None):
        self.calls.append(f"pickup {target}")
        if target in self.raising:
            raise RuntimeError("planner exploded")
        if self.held is not None or target not in self.on_table or target in self.unpickable:
            return False
        self.on_table.remove(target)
        self.held = target
        return True

    def place(self, destination):
        self.calls.append(f"place {destination}")
        if self.held is None or destination != "yellow_tote":
            return False
        if self.held in self.unplaceable:
            self.on_table.append(self.held)  # dropped back on the table
            self.held = None
            return False
        self.in_tote.append(self.held)
        self.held = None
        return True

    def go_home(self):
        self.calls.append("go_home")
        return True


@pytest.fixture
def sort_all():
    return load_scenario("recycling").functions["sort_all"]


CANS = [f"can_{i}" for i in range(5)]


class TestRecycling:
    def test_scene_fits_the_catalog_worktop(self):
        scenario = load_scenario("recycling")
        env, worktop = build_env(scenario.spec)
        record = scenario.apply(env, worktop, 0, settle_time=0.2)
        assert len(record.object_names("can")) == 5
        tote = env.get_object_pose("yellow_tote_0")
        assert worktop.to_worktop(tote)[1, 3] == pytest.approx(0.45)
        env.forward()
        assert find_penetrations(env, record.objects) == []

    def test_scene_on_the_panda_scene(self, builtin_panda):
        scenario = load_scenario("recycling")
        spec = builtin_panda.spec()
        plate = make_pose(translation=[0.5, 0.0, 0.0])  # worktop 0.5 m in front of the base
        fixtures = {**fixture_list(scenario.spec), "worktop": [plate]}
        env = Environment.from_spec(spec, objects=pool_sizes(scenario.spec), fixtures=fixtures)
        mujoco.mj_resetDataKeyframe(env.model, env.data, env.model.key("home").id)
        worktop = WorktopPose.from_object(env, "worktop_0")
        base = Footprint.disc(worktop.point_to_worktop([0.0, 0.0, 0.0])[:2], 0.15)
        record = scenario.apply(env, worktop, 1, keep_out=base, settle_time=0.3)
        assert find_penetrations(env, record.objects) == []
        np.testing.assert_allclose(env.get_object_pose("yellow_tote_0")[:3, 3], [0.5, 0.45, 0.04])
        for name in record.objects:
            pose_worktop = worktop.to_worktop(env.get_object_pose(name))
            assert abs(pose_worktop[2, 3]) < 0.001 and pose_worktop[2, 2] > 0.9999, name

    def test_sorts_everything(self, sort_all):
        robot = FakeRobot(CANS, holding_method=True)
        summary = sort_all(robot)
        assert robot.in_tote == CANS and summary["attempts"] == 5 and summary["passes"] == 1

    def test_gives_up_on_a_can_that_cannot_be_picked(self, sort_all):
        robot = FakeRobot(CANS, unpickable={"can_2"})
        summary = sort_all(robot)
        assert summary["sorted"] == ["can_0", "can_1", "can_3", "can_4"]
        assert summary["failed"] == ["can_2"] and summary["remaining"] == 1
        # Pass 1 tries all five; pass 2 retries can_2 alone, sorts nothing, and stops.
        assert summary["attempts"] == 6 and summary["pickup_failures"] == 2

    def test_stops_when_every_pickup_fails(self, sort_all):
        robot = FakeRobot(CANS, unpickable=set(CANS))
        summary = sort_all(robot, max_attempts_per_object=10)
        assert summary["sorted"] == [] and summary["passes"] == 1 and summary["attempts"] == 5

    def test_terminates_when_sorted_cans_are_still_reported(self, sort_all):
        robot = FakeRobot(CANS, report_sorted=True)
        summary = sort_all(robot)
        assert summary["sorted"] == CANS and summary["remaining"] == 0 and summary["attempts"] == 5

    def test_exceptions_and_failed_places_are_counted_not_fatal(self, sort_all):
        robot = FakeRobot(CANS, raising={"can_0"}, unplaceable={"can_1"})
        summary = sort_all(robot, max_attempts_per_object=3)
        assert summary["sorted"] == ["can_2", "can_3", "can_4"]
        assert sorted(summary["failed"]) == ["can_0", "can_1"]
        assert summary["place_failures"] >= 1 and summary["pickup_failures"] >= 1
        assert summary["attempts"] <= 5 + 2 * 2

    def test_places_what_it_already_holds_first(self, sort_all):
        robot = FakeRobot(CANS[1:])
        robot.held = "can_0"
        summary = sort_all(robot)
        assert summary["sorted"][0] == "can_0" and len(summary["sorted"]) == 5

    def test_robot_without_holding(self, sort_all):
        class MinimalRobot(FakeRobot):
            holding = None  # a robot that does not report what it holds

        summary = sort_all(MinimalRobot(CANS))
        assert summary["sorted"] == CANS

    def test_sort_one_and_bad_argument(self, sort_all):
        sort_one = load_scenario("recycling").functions["sort_one"]
        robot = FakeRobot(CANS)
        assert sort_one(robot, "can_3") and robot.in_tote == ["can_3"]
        assert not sort_one(robot, "can_3")
        with pytest.raises(ValueError, match="max_attempts_per_object"):
            sort_all(robot, max_attempts_per_object=0)
