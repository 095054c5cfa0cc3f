"""Object catalog: metadata, compiled mass/inertia against analytic values, container openings."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose, quat_to_matrix, rotation_about
from mj_manipulator.world.objects import (
    ObjectType,
    add_object_to_spec,
    catalog,
    container_parts,
    get_object_type,
    object_types,
    register_object_type,
)

SOLID_TYPES = [n for n in object_types() if not get_object_type(n).is_container]
CONTAINER_TYPES = object_types("container")


def _compile_alone(type_name: str, mount: str | None = None) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    add_object_to_spec(spec, type_name, f"{type_name}_0", mount=mount)
    return spec.compile()


def _compiled_inertia_tensor(model: mujoco.MjModel, body_id: int) -> np.ndarray:
    """Body inertia tensor about the COM, expressed in the body frame."""
    R = quat_to_matrix(model.body_iquat[body_id])
    return R @ np.diag(model.body_inertia[body_id]) @ R.T


def _solid_box_inertia(mass: float, full_size) -> np.ndarray:
    x, y, z = full_size
    return mass / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])


def _solid_inertia(object_type: ObjectType) -> np.ndarray:
    m = object_type.mass
    if object_type.shape == "box":
        return _solid_box_inertia(m, object_type.size)
    if object_type.shape == "cylinder":
        r, h = object_type.size
        side = m * (3 * r * r + h * h) / 12.0
        return np.diag([side, side, m * r * r / 2.0])
    r = object_type.size[0]
    return np.eye(3) * 0.4 * m * r * r


def _shift_to(inertia_com: np.ndarray, mass: float, offset: np.ndarray) -> np.ndarray:
    """Parallel-axis theorem: inertia about a point ``offset`` away from the COM."""
    d = np.asarray(offset, dtype=float)
    return inertia_com + mass * (d @ d * np.eye(3) - np.outer(d, d))


class TestCatalogLookup:
    def test_required_types_exist_with_categories(self):
        names = object_types()
        for name in ("can", "spam_can", "cracker_box", "sugar_box", "yellow_tote", "recycle_bin"):
            assert name in names
        assert names == sorted(names)
        assert "can" in object_types("graspable")
        assert set(object_types("container")) >= {"yellow_tote", "recycle_bin"}
        assert "worktop" in object_types("fixture")

    def test_can_and_tote_dimensions(self):
        can = get_object_type("can")
        assert (can.shape, can.radius, can.height) == ("cylinder", 0.033, 0.123)
        tote = get_object_type("yellow_tote")
        assert tote.size == (0.60, 0.38, 0.29)
        assert tote.opening.wall_thickness == 0.02 and tote.opening.floor_thickness == 0.02
        np.testing.assert_allclose(tote.opening.inner_size, (0.56, 0.34, 0.27))
        assert tote.opening.rim_height == 0.29

    def test_unknown_type_lists_known_ones(self):
        with pytest.raises(ValueError, match=r"unknown object type 'mug'.*can.*yellow_tote"):
            get_object_type("mug")
        with pytest.raises(TypeError):
            get_object_type(3)
        with pytest.raises(ValueError, match="category"):
            object_types("furniture")

    def test_object_type_passes_through(self):
        can = get_object_type("can")
        assert get_object_type(can) is can
        assert {can: "hashable"}[can] == "hashable"  # frozen record, usable as a key

    def test_register_custom_type(self, monkeypatch):
        monkeypatch.setattr(catalog, "_REGISTRY", dict(catalog._REGISTRY))
        cube = ObjectType("cube", "graspable", "box", (0.05, 0.05, 0.05), mass=0.1)
        register_object_type(cube)
        assert get_object_type("cube") is cube
        with pytest.raises(ValueError, match="already exists"):
            register_object_type(cube)
        register_object_type(cube, replace=True)


class TestObjectTypeValidation:
    @pytest.mark.parametrize(
        ("kwargs", "match"),
        [
            (dict(shape="cone"), "shape"),
            (dict(category="tool"), "category"),
            (dict(size=(0.03,)), "size of a cylinder"),
            (dict(size=(0.03, -0.1)), "size of a cylinder"),
            (dict(mass=0.0), "mass"),
            (dict(friction=(1.0, 0.1)), "friction"),
            (dict(condim=2), "condim"),
            (dict(wall_thickness=0.01), "only for containers"),
            (dict(name="bad name"), "name"),
        ],
    )
    def test_bad_fields_raise(self, kwargs, match):
        fields = dict(name="thing", category="graspable", shape="cylinder", size=(0.03, 0.1))
        fields["mass"] = 0.1
        fields.update(kwargs)
        with pytest.raises(ValueError, match=match):
            ObjectType(**fields)

    def test_container_needs_box_and_room_inside(self):
        with pytest.raises(ValueError, match="shape 'box'"):
            ObjectType("pot", "container", "cylinder", (0.1, 0.2), 1.0, wall_thickness=0.01)
        with pytest.raises(ValueError, match="no inner cavity"):
            ObjectType(
                "slab", "container", "box", (0.1, 0.1, 0.1), 1.0, wall_thickness=0.06,
                floor_thickness=0.01,
            )  # fmt: skip


class TestGeometryHelpers:
    def test_cylinder_grasp_geometry(self):
        g = get_object_type("can").grasp_geometry()
        assert g.shape == "cylinder" and g.radius == 0.033 and g.height == 0.123
        np.testing.assert_allclose(g.half_extents, (0.033, 0.033, 0.0615))
        np.testing.assert_allclose(g.center, (0.0, 0.0, 0.0615))

    def test_box_grasp_geometry(self):
        g = get_object_type("sugar_box").grasp_geometry()
        assert g.radius is None
        np.testing.assert_allclose(2 * np.array(g.half_extents), (0.089, 0.038, 0.175))
        assert g.height == pytest.approx(0.175)

    def test_sphere_height_is_diameter(self):
        ball = get_object_type("ball")
        assert ball.height == pytest.approx(2 * ball.radius)

    def test_opening_only_for_containers(self):
        assert get_object_type("can").opening is None
        with pytest.raises(ValueError, match="not a container"):
            container_parts(get_object_type("can"))

    def test_opening_contains(self):
        opening = get_object_type("yellow_tote").opening
        assert opening.contains(opening.center)
        assert opening.contains((0.27, 0.16, 0.1))
        assert not opening.contains((0.29, 0.0, 0.1))  # inside the +x wall
        assert not opening.contains((0.0, 0.0, 0.01))  # inside the floor
        assert not opening.contains((0.27, 0.0, 0.1), margin=0.02)


class TestCompiledMassAndInertia:
    @pytest.mark.parametrize("type_name", SOLID_TYPES)
    def test_solid_matches_analytic(self, type_name):
        object_type = get_object_type(type_name)
        model = _compile_alone(type_name)
        assert model.body_mass[1] == pytest.approx(object_type.mass, rel=1e-12)
        np.testing.assert_allclose(model.body_ipos[1], object_type.center, atol=1e-12)
        np.testing.assert_allclose(
            _compiled_inertia_tensor(model, 1), _solid_inertia(object_type), rtol=1e-9, atol=1e-12
        )

    @pytest.mark.parametrize("type_name", CONTAINER_TYPES)
    def test_container_matches_outer_minus_cavity(self, type_name):
        """Uniform-density shell: outer solid box minus the cavity box, about the COM."""
        object_type = get_object_type(type_name)
        opening = object_type.opening
        outer = np.array(object_type.size)
        inner = np.array(opening.inner_size)
        density = object_type.mass / (np.prod(outer) - np.prod(inner))
        m_outer, m_inner = density * np.prod(outer), density * np.prod(inner)
        c_outer = np.array(object_type.center)
        c_inner = np.array(opening.center)
        com = (m_outer * c_outer - m_inner * c_inner) / object_type.mass
        expected = _shift_to(_solid_box_inertia(m_outer, outer), m_outer, c_outer - com)
        expected -= _shift_to(_solid_box_inertia(m_inner, inner), m_inner, c_inner - com)

        model = _compile_alone(type_name)
        assert model.body_mass[1] == pytest.approx(object_type.mass, rel=1e-12)
        np.testing.assert_allclose(model.body_ipos[1], com, atol=1e-12)
        np.testing.assert_allclose(_compiled_inertia_tensor(model, 1), expected, rtol=1e-9)

    @pytest.mark.parametrize("type_name", CONTAINER_TYPES)
    def test_walls_bound_the_opening_exactly(self, type_name):
        object_type = get_object_type(type_name)
        opening = object_type.opening
        model = _compile_alone(type_name)
        c, h = np.array(opening.center), np.array(opening.inner_half_extents)
        lows = model.geom_pos - model.geom_size
        highs = model.geom_pos + model.geom_size
        for g in range(model.ngeom):  # no part reaches into the cavity box
            overlap = np.minimum(highs[g], c + h) - np.maximum(lows[g], c - h)
            assert np.any(overlap <= 1e-12), model.geom(g).name
        # Parts touch the cavity on all five closed sides ...
        assert np.isclose(highs[:, 2], c[2] - h[2]).any()  # floor top
        for axis in (0, 1):
            assert np.isclose(lows[:, axis], c[axis] + h[axis]).any()
            assert np.isclose(highs[:, axis], c[axis] - h[axis]).any()
        # ... and together span exactly the outer box, whose top is the rim.
        half_x, half_y = object_type.size[0] / 2, object_type.size[1] / 2
        np.testing.assert_allclose(highs.max(axis=0), [half_x, half_y, opening.rim_height])
        np.testing.assert_allclose(lows.min(axis=0), [-half_x, -half_y, 0.0], atol=1e-12)
        site = model.site(f"{type_name}_0/opening")
        np.testing.assert_allclose(model.site_pos[site.id], opening.center)


class TestAddObjectToSpec:
    def test_pose_and_default_mounts(self):
        spec = mujoco.MjSpec()
        pose = make_pose(rotation_about([0, 0, 1], 0.7), [0.3, -0.2, 0.5])
        add_object_to_spec(spec, "can", "can_0", pose)
        add_object_to_spec(spec, "yellow_tote", "yellow_tote_0", pose)
        model = spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        for name in ("can_0", "yellow_tote_0"):
            body = data.body(name)
            np.testing.assert_allclose(body.xpos, pose[:3, 3], atol=1e-12)
            np.testing.assert_allclose(body.xmat.reshape(3, 3), pose[:3, :3], atol=1e-9)
        assert (
            model.jnt_type[model.body_jntadr[model.body("can_0").id]] == mujoco.mjtJoint.mjJNT_FREE
        )
        assert model.body_mocapid[model.body("yellow_tote_0").id] == 0
        assert model.geom("can_0/body").id >= 0

    def test_mount_override(self):
        spec = mujoco.MjSpec()
        add_object_to_spec(spec, "can", "can_0", mount="mocap")
        add_object_to_spec(spec, "worktop", "worktop_0", mount="free")
        model = spec.compile()
        assert model.nmocap == 1 and model.njnt == 1

    def test_bad_input(self):
        spec = mujoco.MjSpec()
        add_object_to_spec(spec, "can", "can_0")
        with pytest.raises(ValueError, match="already a body"):
            add_object_to_spec(spec, "can", "can_0")
        with pytest.raises(ValueError, match="mount"):
            add_object_to_spec(spec, "can", "can_1", mount="weld")
        with pytest.raises(ValueError, match="instance_name"):
            add_object_to_spec(spec, "can", "")
        with pytest.raises(ValueError, match="unknown object type"):
            add_object_to_spec(spec, "mug", "mug_0")
        with pytest.raises(ValueError, match="pose"):
            add_object_to_spec(spec, "can", "can_2", np.eye(3))
        with pytest.raises(TypeError, match="spec"):
            add_object_to_spec("scene.xml", "can", "can_3")

    @pytest.mark.parametrize("type_name", object_types("graspable"))
    def test_graspables_stand_on_the_floor_at_their_frame(self, type_name):
        """Object frame is the bottom centre: dropped from 1 cm it rests with z ~ 0, upright."""
        spec = mujoco.MjSpec()
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
        add_object_to_spec(spec, type_name, "obj", make_pose(translation=[0, 0, 0.01]))
        model = spec.compile()
        data = mujoco.MjData(model)
        for _ in range(600):
            mujoco.mj_step(model, data)
        assert abs(data.qpos[2]) < 1e-3
        assert np.linalg.norm(data.qvel) < 1e-2
        np.testing.assert_allclose(data.body("obj").xmat.reshape(3, 3)[:, 2], [0, 0, 1], atol=1e-3)
