"""TSR, TSRChain and TSRTemplate: sampling, distance, projection, containment, wrapping."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose, pose_inverse, rotation_about
from mj_manipulator.tsr import (
    TSR,
    TSRChain,
    TSRTemplate,
    instantiate_all,
    matrix_to_rpy,
    rpy_to_matrix,
    wrap_angle,
)
from mj_manipulator.tsr import rpy as rpy_mod

BW_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniform random rotation (from a normalised Gaussian quaternion)."""
    w, x, y, z = rng.normal(size=4)
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def random_pose(rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    return make_pose(random_rotation(rng), rng.uniform(-scale, scale, 3))


def random_bounds(rng: np.random.Generator, free: list[str]) -> np.ndarray:
    """Bounds with the named coordinates free (random interval), the others fixed (random value)."""
    Bw = np.zeros((6, 2))
    for k, name in enumerate(BW_NAMES):
        if name in free:
            if k < 3:
                lo = rng.uniform(-0.2, 0.1)
                Bw[k] = (lo, lo + rng.uniform(0.02, 0.3))
            else:
                lo = rng.uniform(-np.pi, np.pi)
                Bw[k] = (lo, lo + rng.uniform(0.2, 2.0))
        else:
            v = rng.uniform(-0.1, 0.1) if k < 3 else rng.uniform(-np.pi, np.pi)
            Bw[k] = (v, v)
    return Bw


def metric(tsr: TSR, T_a: np.ndarray, T_b: np.ndarray, rotation_weight: float = 1.0):
    """The documented TSR metric, computed straight from end-effector poses (vectorised in T_b):
    translation of the carried TSR-frame origin plus weighted geodesic angle."""
    Te_w = pose_inverse(tsr.Tw_e)
    anchor_a = (T_a @ Te_w)[:3, 3]
    anchor_b = (T_b @ Te_w)[..., :3, 3]
    translation = np.linalg.norm(anchor_b - anchor_a, axis=-1)
    return translation + rotation_weight * geodesic_angle(T_a[:3, :3], T_b[..., :3, :3])


def geodesic_angle(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Angle of R_aᵀ R_b via atan2(sin, cos), accurate near zero (vectorised in R_b)."""
    M = np.einsum("ji,...jk->...ik", R_a, R_b)
    skew = np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        axis=-1,
    )
    cos = 0.5 * (np.trace(M, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), cos)


def brute_force_min(tsr: TSR, T_query: np.ndarray) -> float:
    """Smallest metric value over a grid of the TSR's free coordinates, ends included
    (always >= the true minimum)."""
    free = np.flatnonzero(tsr.free_dimensions)
    per_axis = {0: 1, 1: 20_001, 2: 401, 3: 61}[len(free)]
    axes = [np.linspace(*tsr.Bw[k], per_axis) for k in free]
    grid = np.tile(tsr.Bw[:, 0], (per_axis ** len(free), 1))
    for col, values in zip(free, np.meshgrid(*axes, indexing="ij"), strict=True):
        grid[:, col] = values.ravel()
    return float(metric(tsr, T_query, tsr.poses_at(grid)).min())


# ---------------------------------------------------------------------------------- rpy


class TestRollPitchYaw:
    def test_convention_is_fixed_axis_xyz(self):
        r, p, y = 0.3, -0.7, 2.1
        expected = rotation_about([0, 0, 1], y) @ rotation_about([0, 1, 0], p)
        expected = expected @ rotation_about([1, 0, 0], r)
        np.testing.assert_allclose(rpy_to_matrix([r, p, y]), expected, atol=1e-12)

    def test_matrix_to_rpy_round_trips_rotations_including_gimbal_lock(self):
        rng = np.random.default_rng(1)
        rotations = [random_rotation(rng) for _ in range(200)]
        rotations += [rpy_to_matrix([0.4, s * np.pi / 2, -1.0]) for s in (1, -1)]
        for R in rotations:
            rpy = matrix_to_rpy(R)
            assert -np.pi / 2 - 1e-12 <= rpy[1] <= np.pi / 2 + 1e-12
            np.testing.assert_allclose(rpy_to_matrix(rpy), R, atol=1e-9)

    def test_batched_matches_single(self):
        rpy = np.random.default_rng(2).uniform(-4, 4, (7, 3))
        batch = rpy_to_matrix(rpy)
        for k in range(7):
            np.testing.assert_allclose(batch[k], rpy_to_matrix(rpy[k]), atol=1e-14)

    def test_wrap_angle(self):
        np.testing.assert_allclose(
            wrap_angle([np.pi, -np.pi, 3 * np.pi / 2, 7.0]),
            [-np.pi, -np.pi, -np.pi / 2, 7.0 - 2 * np.pi],
        )


# ---------------------------------------------------------------------------------- validation


class TestConstruction:
    def test_defaults_are_a_point_at_the_origin(self):
        tsr = TSR()
        assert tsr.contains(np.eye(4))
        assert not tsr.free_dimensions.any()

    @pytest.mark.parametrize(
        "kwargs, error",
        [
            ({"Bw": np.zeros((6, 3))}, ValueError),
            ({"Bw": [[0, 1]] * 5}, ValueError),
            ({"Bw": np.array([[1.0, 0.0]] + [[0.0, 0.0]] * 5)}, ValueError),
            ({"Bw": np.full((6, 2), np.nan)}, ValueError),
            ({"Bw": "wide"}, TypeError),
            ({"T0_w": np.eye(3)}, ValueError),
            ({"Tw_e": 2.0 * np.eye(4)}, ValueError),
            ({"T0_w": "world"}, TypeError),
        ],
    )
    def test_bad_input_names_the_argument(self, kwargs, error):
        with pytest.raises(error, match="|".join(kwargs)):
            TSR(**kwargs)

    def test_arrays_are_read_only_copies(self):
        T0_w = np.eye(4)
        tsr = TSR(T0_w=T0_w)
        T0_w[0, 3] = 5.0
        assert tsr.T0_w[0, 3] == 0.0
        with pytest.raises(ValueError):
            tsr.Bw[0, 0] = 1.0

    def test_sample_batch_rejects_bad_n(self):
        with pytest.raises(ValueError, match="n must"):
            TSR().sample_batch(np.random.default_rng(0), -1)
        with pytest.raises(TypeError, match="rng"):
            TSR().sample("seed")


# ---------------------------------------------------------------------------------- sampling


class TestSampling:
    def test_samples_lie_inside_the_bounds_for_any_frames(self):
        rng = np.random.default_rng(3)
        for _ in range(20):
            tsr = TSR(random_pose(rng), random_pose(rng, 0.3), random_bounds(rng, list(BW_NAMES)))
            lo, hi = tsr.Bw[:, 0], tsr.Bw[:, 1]
            for _ in range(10):
                bw = tsr.sample_bw(rng)
                assert np.all(bw >= lo) and np.all(bw <= hi)
            for pose in tsr.sample_batch(rng, 20):
                assert tsr.contains(pose, tol=1e-9)

    def test_sample_is_pose_at_of_the_drawn_displacement(self):
        rng = np.random.default_rng(4)
        tsr = TSR(random_pose(rng), random_pose(rng, 0.3), random_bounds(rng, ["x", "yaw"]))
        bw = tsr.sample_bw(np.random.default_rng(9))
        np.testing.assert_allclose(tsr.sample(np.random.default_rng(9)), tsr.pose_at(bw))
        D = make_pose(rpy_to_matrix(bw[3:]), bw[:3])
        np.testing.assert_allclose(tsr.pose_at(bw), tsr.T0_w @ D @ tsr.Tw_e, atol=1e-12)

    def test_same_seed_same_samples_different_seed_different_samples(self):
        rng = np.random.default_rng(5)
        tsr = TSR(random_pose(rng), random_pose(rng, 0.3), random_bounds(rng, list(BW_NAMES)))
        a = tsr.sample_batch(np.random.default_rng(42), 5)
        b = tsr.sample_batch(np.random.default_rng(42), 5)
        c = tsr.sample_batch(np.random.default_rng(43), 5)
        np.testing.assert_array_equal(a, b)
        assert not np.allclose(a, c)
        np.testing.assert_array_equal(tsr.sample(7), tsr.sample(7))

    def test_samples_cover_the_free_range(self):
        Bw = np.zeros((6, 2))
        Bw[0] = (-0.1, 0.1)
        Bw[5] = (-np.pi, np.pi)
        tsr = TSR(Bw=Bw)
        poses = tsr.sample_batch(np.random.default_rng(6), 2000)
        xs = poses[:, 0, 3]
        yaws = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])
        assert xs.min() < -0.09 and xs.max() > 0.09
        assert yaws.min() < -3.0 and yaws.max() > 3.0


# ---------------------------------------------------------------------------------- distance


class TestDistance:
    def test_hand_computed_example_with_rotated_tsr_frame(self):
        # TSR frame turned 90° about world z: its free x axis is the world y axis.
        T0_w = make_pose(rotation_about([0, 0, 1], np.pi / 2), [1.0, 2.0, 0.5])
        Bw = np.zeros((6, 2))
        Bw[0] = (-0.1, 0.1)
        tsr = TSR(T0_w=T0_w, Bw=Bw)
        R = T0_w[:3, :3]
        along_free = make_pose(R, [1.0, 2.05, 0.5])
        across = make_pose(R, [1.05, 2.0, 0.5])
        past_end = make_pose(R, [1.0, 2.3, 0.5])
        assert tsr.contains(along_free)
        assert tsr.distance(across)[0] == pytest.approx(0.05)
        d, bw = tsr.distance(past_end)
        assert d == pytest.approx(0.2)
        np.testing.assert_allclose(bw, [0.1, 0, 0, 0, 0, 0], atol=1e-12)

    def test_end_effector_offset_is_removed_before_comparing(self):
        # EE 0.3 m along the TSR x axis; TSR free to turn about its z axis (a circle of poses).
        Bw = np.zeros((6, 2))
        Bw[5] = (-np.pi, np.pi)
        Tw_e = make_pose(rotation_about([0, 1, 0], np.pi / 2), [0.3, 0.0, 0.0])
        tsr = TSR(T0_w=make_pose(translation=[0.5, 0.0, 0.0]), Tw_e=Tw_e, Bw=Bw)
        # Any EE pose on the circle is inside; its yaw is recovered.
        turned = tsr.pose_at([0, 0, 0, 0, 0, 2.0])
        assert (
            np.linalg.norm(turned[:3, 3] - [0.5 + 0.3 * np.cos(2.0), 0.3 * np.sin(2.0), 0]) < 1e-12
        )
        d, bw = tsr.distance(turned)
        assert d < 1e-9 and bw[5] == pytest.approx(2.0)

    def test_translation_only_distance_is_clamp_distance(self):
        Bw = np.zeros((6, 2))
        Bw[:3] = [(-0.1, 0.1), (-0.2, 0.2), (0.0, 0.0)]
        tsr = TSR(Bw=Bw)
        d, bw = tsr.distance(make_pose(translation=[0.4, -0.25, 0.12]))
        assert d == pytest.approx(np.linalg.norm([0.3, 0.05, 0.12]))
        np.testing.assert_allclose(bw[:3], [0.1, -0.2, 0.0])

    def test_point_tsr_distance_is_translation_plus_weighted_angle(self):
        pose = make_pose(rotation_about([1, 2, 3], 0.4), [0.2, 0.3, 0.4])
        tsr = TSR.from_pose(pose)
        moved = pose @ make_pose(rotation_about([0, 0, 1], 0.25), [0.0, 0.03, 0.04])
        assert tsr.distance(moved)[0] == pytest.approx(0.05 + 0.25)
        assert tsr.distance(moved, rotation_weight=0.1)[0] == pytest.approx(0.05 + 0.025)
        assert tsr.contains(pose) and not tsr.contains(moved)
        with pytest.raises(ValueError, match="rotation_weight"):
            tsr.distance(moved, rotation_weight=-1.0)

    @pytest.mark.parametrize(
        "free",
        [
            [],
            ["x", "y", "z"],
            ["yaw"],
            ["roll"],
            ["pitch"],
            ["z", "yaw"],
            ["x", "pitch"],
            ["roll", "yaw"],
            ["pitch", "yaw"],
            ["roll", "pitch", "yaw"],
        ],
    )
    def test_distance_and_closest_pose_match_brute_force_for_random_frames(self, free):
        rng = np.random.default_rng(len(free) * 100 + sum(BW_NAMES.index(f) for f in free))
        gap_tol = {0: 1e-9, 1: 1e-6, 2: 2e-3, 3: 0.03}[len(free)]  # grid resolution
        for trial in range(4):
            tsr = TSR(random_pose(rng), random_pose(rng, 0.3), random_bounds(rng, free))
            query = tsr.sample(rng) @ random_pose(rng, 0.1)
            if trial >= 2:
                query = random_pose(rng)  # far away, arbitrary orientation
            d, bw = tsr.distance(query)
            closest = tsr.closest_pose(query)
            # The reported point is inside the bounds and realises the reported distance.
            assert np.all(bw >= tsr.Bw[:, 0] - 1e-12) and np.all(bw <= tsr.Bw[:, 1] + 1e-12)
            np.testing.assert_allclose(closest, tsr.pose_at(bw), atol=1e-12)
            assert metric(tsr, query, closest) == pytest.approx(d, abs=1e-9)
            assert tsr.contains(closest)
            # No sample of the TSR is closer, and dense sampling gets close to it.
            brute = brute_force_min(tsr, query)
            assert d <= brute + 1e-9
            assert brute - d < gap_tol

    @pytest.mark.parametrize("free", [["roll", "pitch"], ["roll", "yaw"], ["roll", "pitch", "yaw"]])
    def test_closest_rotation_never_loses_to_a_grid_over_many_boxes(self, free):
        rng = np.random.default_rng(len(free))
        for _ in range(8):
            Bw = random_bounds(rng, free)
            Bw[:3] = 0.0
            tsr = TSR(T0_w=make_pose(random_rotation(rng)), Bw=Bw)
            query = make_pose(random_rotation(rng))
            d, _ = tsr.distance(query)
            assert d <= brute_force_min(tsr, query) + 1e-9

    def test_closest_point_is_locally_optimal_for_all_six_free(self):
        rng = np.random.default_rng(11)
        for _ in range(5):
            tsr = TSR(random_pose(rng), random_pose(rng, 0.3), random_bounds(rng, list(BW_NAMES)))
            query = random_pose(rng)
            d, bw = tsr.distance(query)
            lo, hi = tsr.Bw[:, 0], tsr.Bw[:, 1]
            perturbed = np.clip(bw + rng.normal(scale=1e-3, size=(2000, 6)), lo, hi)
            values = metric(tsr, query, tsr.poses_at(perturbed))
            assert values.min() >= d - 1e-9
            assert tsr.contains(tsr.project(query))

    def test_projection_is_idempotent_and_identity_inside(self):
        rng = np.random.default_rng(12)
        tsr = TSR(random_pose(rng), random_pose(rng, 0.3), random_bounds(rng, ["x", "z", "yaw"]))
        inside = tsr.sample(rng)
        np.testing.assert_allclose(tsr.project(inside), inside, atol=1e-9)
        outside = random_pose(rng)
        once = tsr.project(outside)
        np.testing.assert_allclose(tsr.project(once), once, atol=1e-9)

    def test_closest_pose_does_not_depend_on_rotation_weight(self):
        rng = np.random.default_rng(13)
        tsr = TSR(random_pose(rng), random_pose(rng, 0.3), random_bounds(rng, ["y", "roll"]))
        query = random_pose(rng)
        _, bw_1 = tsr.distance(query, rotation_weight=1.0)
        _, bw_2 = tsr.distance(query, rotation_weight=0.01)
        np.testing.assert_allclose(bw_1, bw_2)

    def test_contains_respects_tolerance(self):
        Bw = np.zeros((6, 2))
        Bw[0] = (0.0, 0.1)
        tsr = TSR(Bw=Bw)
        just_out = make_pose(translation=[0.1 + 1e-4, 0, 0])
        assert not tsr.contains(just_out)
        assert tsr.contains(just_out, tol=2e-4)


# ---------------------------------------------------------------------------------- wrapping


class TestAngleWrapping:
    def _yaw_tsr(self, lo, hi):
        Bw = np.zeros((6, 2))
        Bw[5] = (lo, hi)
        return TSR(T0_w=make_pose(rotation_about([1, 1, 0], 0.7), [0.1, 0.2, 0.3]), Bw=Bw)

    @staticmethod
    def _yawed(tsr, yaw):
        return tsr.T0_w @ make_pose(rotation_about([0, 0, 1], yaw))

    def test_interval_through_pi(self):
        tsr = self._yaw_tsr(3 * np.pi / 4, 5 * np.pi / 4)
        d, bw = tsr.distance(self._yawed(tsr, -np.pi + 0.1))  # = π + 0.1, inside
        assert d < 1e-9
        assert bw[5] == pytest.approx(np.pi + 0.1)  # reported inside the bounds, not wrapped
        d, bw = tsr.distance(self._yawed(tsr, 0.0))
        assert d == pytest.approx(3 * np.pi / 4)
        assert bw[5] in (pytest.approx(3 * np.pi / 4), pytest.approx(5 * np.pi / 4))

    def test_nearer_end_is_chosen_across_the_seam(self):
        tsr = self._yaw_tsr(-0.5, 0.5)
        d, bw = tsr.distance(self._yawed(tsr, np.pi - 0.1))  # nearer to +0.5 (2.54) than -0.5
        assert bw[5] == pytest.approx(0.5)
        assert d == pytest.approx(np.pi - 0.6)
        d, bw = tsr.distance(self._yawed(tsr, -np.pi + 0.1))
        assert bw[5] == pytest.approx(-0.5)

    @pytest.mark.parametrize("lo, hi", [(-np.pi, np.pi), (0.0, 2 * np.pi), (-5.0, 5.0)])
    def test_full_circle_contains_every_yaw(self, lo, hi):
        tsr = self._yaw_tsr(lo, hi)
        for yaw in np.linspace(-np.pi, np.pi, 37):
            d, bw = tsr.distance(self._yawed(tsr, yaw))
            assert d < 1e-9
            assert lo <= bw[5] <= hi

    def test_bounds_outside_minus_pi_pi(self):
        tsr = self._yaw_tsr(4.0, 4.5)  # same set as [4 - 2π, 4.5 - 2π]
        assert tsr.contains(self._yawed(tsr, 4.2 - 2 * np.pi))
        assert not tsr.contains(self._yawed(tsr, 3.9))


# ---------------------------------------------------------------------------------- serialisation


def test_to_dict_round_trips_through_json():
    rng = np.random.default_rng(14)
    tsr = TSR(random_pose(rng), random_pose(rng), random_bounds(rng, ["x", "yaw"]))
    again = TSR.from_dict(json.loads(json.dumps(tsr.to_dict())))
    for attr in ("T0_w", "Tw_e", "Bw"):
        np.testing.assert_allclose(getattr(again, attr), getattr(tsr, attr))
    with pytest.raises(ValueError, match="missing"):
        TSR.from_dict({"T0_w": np.eye(4).tolist()})


def test_transformed_and_end_effector_offset():
    rng = np.random.default_rng(15)
    tsr = TSR(random_pose(rng), random_pose(rng), random_bounds(rng, ["z", "yaw"]))
    T_new_old = random_pose(rng)
    T_e_f = random_pose(rng, 0.2)
    bw = tsr.sample_bw(rng)
    np.testing.assert_allclose(tsr.transformed(T_new_old).pose_at(bw), T_new_old @ tsr.pose_at(bw))
    np.testing.assert_allclose(
        tsr.with_end_effector_offset(T_e_f).pose_at(bw), tsr.pose_at(bw) @ T_e_f
    )


# ---------------------------------------------------------------------------------- chains


def door_chain(hinge_pose: np.ndarray, handle_radius: float = 0.4) -> TSRChain:
    """Link 1: door turns 0..90° about the hinge z axis. Link 2: hand at the handle, free to slide
    5 cm up or down, approach horizontal towards the door."""
    hinge_bounds = np.zeros((6, 2))
    hinge_bounds[5] = (0.0, np.pi / 2)
    hinge = TSR(T0_w=hinge_pose, Tw_e=make_pose(translation=[handle_radius, 0, 0]), Bw=hinge_bounds)
    grasp_bounds = np.zeros((6, 2))
    grasp_bounds[2] = (-0.05, 0.05)
    grasp = TSR(Tw_e=make_pose(rotation_about([0, 1, 0], np.pi / 2), [0, -0.1, 0]), Bw=grasp_bounds)
    return TSRChain([hinge, grasp])


class TestTSRChain:
    def test_pose_is_the_product_of_the_links(self):
        chain = door_chain(make_pose(translation=[1.0, 0.0, 0.8]))
        T = chain.pose_at([[0, 0, 0, 0, 0, np.pi / 2], [0, 0, 0.05, 0, 0, 0]])
        # Door turned 90°: handle at hinge + 0.4 y; hand 0.1 m further along -x(link) = +x world.
        np.testing.assert_allclose(T[:3, 3], [1.1, 0.4, 0.85], atol=1e-12)

    def test_samples_are_contained_and_reproducible(self):
        chain = door_chain(make_pose(rotation_about([0, 0, 1], 0.3), [1.0, 0.5, 0.8]))
        a = chain.sample_batch(np.random.default_rng(1), 5)
        np.testing.assert_array_equal(a, chain.sample_batch(np.random.default_rng(1), 5))
        np.testing.assert_array_equal(chain.sample(3), chain.sample(3))
        for pose in a:
            assert chain.contains(pose)

    def test_chain_of_one_matches_the_tsr(self):
        rng = np.random.default_rng(2)
        tsr = TSR(random_pose(rng), random_pose(rng), random_bounds(rng, ["x", "yaw"]))
        query = random_pose(rng)
        d_chain, bw_chain = TSRChain([tsr]).distance(query)
        d, bw = tsr.distance(query)
        assert d_chain == pytest.approx(d)
        np.testing.assert_allclose(bw_chain[0], bw)

    def test_distance_matches_brute_force(self):
        rng = np.random.default_rng(3)
        chain = door_chain(make_pose(rotation_about([0, 0, 1], -0.4), [0.7, -0.2, 0.9]))
        last = chain.tsrs[-1]
        anchor_inv = pose_inverse(last.Tw_e)
        samples = chain.sample_batch(np.random.default_rng(0), 40_000)
        for _ in range(4):
            query = chain.sample(rng) @ random_pose(rng, 0.08)
            d, bw = chain.distance(query)
            closest = chain.pose_at(bw)
            translation = np.linalg.norm(
                (samples @ anchor_inv)[:, :3, 3] - (query @ anchor_inv)[:3, 3], axis=1
            )
            brute = (translation + geodesic_angle(query[:3, :3], samples[:, :3, :3])).min()
            assert d <= brute + 1e-9
            assert brute - d < 5e-3
            np.testing.assert_allclose(chain.closest_pose(query), closest, atol=1e-9)

    def test_validation_and_round_trip(self):
        with pytest.raises(ValueError):
            TSRChain([])
        with pytest.raises(TypeError):
            TSRChain([np.eye(4)])
        chain = door_chain(np.eye(4))
        again = TSRChain.from_dict(json.loads(json.dumps(chain.to_dict())))
        bw = chain.sample_bw(np.random.default_rng(0))
        np.testing.assert_allclose(again.pose_at(bw), chain.pose_at(bw))


# ---------------------------------------------------------------------------------- templates


class TestTemplates:
    def test_instantiate_places_the_region_on_the_object(self):
        rng = np.random.default_rng(4)
        template = TSRTemplate(
            random_pose(rng, 0.1),
            random_pose(rng, 0.1),
            random_bounds(rng, ["z", "yaw"]),
            name="demo",
        )
        T_world_object = random_pose(rng)
        placed = template.instantiate(T_world_object)
        local = template.in_object_frame()
        for seed in range(5):
            np.testing.assert_allclose(
                placed.sample(seed), T_world_object @ local.sample(seed), atol=1e-12
            )
        assert len(instantiate_all([template, template], T_world_object)) == 2

    def test_reanchored_instantiates_on_another_object_frame(self):
        rng = np.random.default_rng(5)
        template = TSRTemplate(
            random_pose(rng, 0.1), random_pose(rng, 0.1), random_bounds(rng, ["x", "yaw"])
        )
        T_bottom_centre = make_pose(translation=[0, 0, 0.06])
        T_world_bottom = random_pose(rng)
        np.testing.assert_allclose(
            template.reanchored(T_bottom_centre).instantiate(T_world_bottom).sample(1),
            template.instantiate(T_world_bottom @ T_bottom_centre).sample(1),
            atol=1e-12,
        )

    def test_round_trip_and_validation(self):
        template = TSRTemplate(np.eye(4), np.eye(4), np.zeros((6, 2)), name="x", info={"a": 1})
        again = TSRTemplate.from_dict(json.loads(json.dumps(template.to_dict())))
        assert again.name == "x" and again.info == {"a": 1}
        with pytest.raises(ValueError, match="T_object_w"):
            TSRTemplate(np.eye(3), np.eye(4), np.zeros((6, 2)))
        with pytest.raises(ValueError, match="T_world_object"):
            template.instantiate(np.zeros((4, 4)))


class TestFreeYawClosedForm:
    """closest_rpy_free_yaw (roll/pitch box, free yaw) against ascent and dense grids."""

    @staticmethod
    def _boxes(rng, n):
        for k in range(n):
            lo = np.array([rng.uniform(-1.2, 0.3), rng.uniform(-1.9, 0.3), rng.uniform(-4.0, 1.0)])
            hi = lo + np.array([rng.uniform(0.0, 1.6), rng.uniform(0.0, 2.0), 2 * np.pi])
            if k % 5 == 0:
                hi[0] = lo[0]  # roll fixed
            if k % 7 == 0:
                lo[:2], hi[:2] = [-0.1, -0.1], [0.1, 0.1]  # the upright-carry box
            yield lo, hi

    def test_never_loses_to_coordinate_ascent(self):
        rng = np.random.default_rng(21)
        for lo, hi in self._boxes(rng, 400):
            Q = random_rotation(rng)
            if rng.random() < 0.4:  # near the box
                Q = rpy_mod.rpy_to_matrix(rng.uniform(lo, hi))
                Q = Q @ rpy_mod.rpy_to_matrix(rng.normal(0.0, 0.1, 3))
            fast, angle = rpy_mod.closest_rpy_free_yaw(Q, lo, hi)
            assert np.all(fast >= lo - 1e-12) and np.all(fast <= hi + 1e-12)
            assert angle == pytest.approx(
                rpy_mod.rotation_angle(Q, rpy_mod.rpy_to_matrix(fast)), abs=1e-12
            )
            _, ascent = rpy_mod.closest_rpy_by_ascent(
                Q, lo, hi, [a for a in range(3) if hi[a] > lo[a]]
            )
            assert angle <= ascent + 1e-10

    def test_matches_a_dense_grid(self):
        rng = np.random.default_rng(22)
        for lo, hi in list(self._boxes(rng, 30)):
            Q = random_rotation(rng)
            _, angle = rpy_mod.closest_rpy_free_yaw(Q, lo, hi)
            axes = [np.linspace(lo[i], hi[i], 41 if i < 2 else 181) for i in range(3)]
            grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
            best = float(rpy_mod._angles(Q, grid).min())
            assert angle <= best + 1e-10
            assert best - angle < 0.03  # grid resolution

    def test_inside_the_box_is_exact_and_used_by_closest_rpy_in_box(self):
        lo, hi = np.array([-0.1, -0.1, -np.pi]), np.array([0.1, 0.1, np.pi])
        Q = rpy_mod.rpy_to_matrix([0.05, -0.03, 1.0])
        out, angle = rpy_mod.closest_rpy_in_box(Q, lo, hi)
        np.testing.assert_allclose(out, [0.05, -0.03, 1.0], atol=1e-12)
        assert angle < 1e-12
        tilted = rpy_mod.rpy_to_matrix([0.3, -0.25, 2.0])
        out, angle = rpy_mod.closest_rpy_in_box(tilted, lo, hi)
        assert out[0] == pytest.approx(0.1) and out[1] == pytest.approx(-0.1)
        assert angle == pytest.approx(rpy_mod.rotation_angle(tilted, rpy_mod.rpy_to_matrix(out)))
