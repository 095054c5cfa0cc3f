"""Gripper validation: geometry measured from the bare grippers (built-in, and Menagerie when
available), the seeded grasp sweep, the diagnoses for wrong setups, and the two scripts (exit
codes, viewer smoke test)."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import socket
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from helpers import menagerie_has
from mj_manipulator.apps.gripper_validation import (
    BareGripperScene,
    geom_support,
    get_gripper_setup,
    grasp_templates_for,
    gripper_setups,
    measure_gripper_geometry,
    register_gripper_setup,
    sample_template_poses,
    setups,
    validate_gripper,
)
from mj_manipulator.core.transforms import make_pose, rotation_about
from mj_manipulator.grippers import franka, robotiq
from mj_manipulator.tsr.hands import get_hand
from mj_manipulator.world.objects import ObjectType

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
#: The built-in grippers, always validated, and the Menagerie ones (with the models they need).
BUILTIN_GRIPPERS = ("franka_builtin", "robotiq_2f85_builtin")
MENAGERIE_GRIPPERS = {"franka": "franka_emika_panda", "robotiq_2f85": "robotiq_2f85"}
#: Every registered gripper whose model is available here.
GRIPPERS = (*BUILTIN_GRIPPERS, *(g for g, m in MENAGERIE_GRIPPERS.items() if menagerie_has(m)))
ALL_GRIPPERS = "franka, franka_builtin, robotiq_2f85, robotiq_2f85_builtin"
PROBE = ObjectType(name="probe", category="graspable", shape="sphere", size=(0.0005,), mass=0.001)


@pytest.fixture(params=sorted(GRIPPERS))
def gripper(request):
    """Name of a registered gripper whose model is available here."""
    return request.param


@pytest.fixture(scope="module")
def shipped_reports():
    """Full default validation (50 samples per template, seed 0) of every available gripper."""
    return {name: validate_gripper(name) for name in GRIPPERS}


def run_script(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ) if env is None else env,
        cwd=SCRIPTS.parent,
    )


# ---------------------------------------------------------------------------------- registry


def test_registry_knows_the_shipped_grippers():
    assert {*BUILTIN_GRIPPERS, *MENAGERIE_GRIPPERS} <= set(gripper_setups())
    for name in ("robotiq_2f85", "robotiq_2f85_builtin"):
        setup = get_gripper_setup(name)
        assert setup.hand_type == "robotiq_2f85"  # the built-in one fits the same template
        assert setup.mount_body == robotiq.ROBOTIQ_2F85_MOUNT_BODY
        assert setup.grasp_site_pos[2] == robotiq.ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT
        assert get_gripper_setup(setup) is setup
    assert get_gripper_setup("franka_builtin").hand_type == "franka"


def test_unknown_gripper_lists_the_known_ones():
    with pytest.raises(ValueError, match=f"known grippers: {ALL_GRIPPERS}"):
        get_gripper_setup("schunk")
    with pytest.raises(TypeError, match="name"):
        get_gripper_setup(3)


def test_register_rejects_duplicates_and_accepts_new_names(monkeypatch):
    monkeypatch.setattr(setups, "_SETUPS", dict(setups._SETUPS))
    copy = dataclasses.replace(get_gripper_setup("franka"), name="franka_copy")
    with pytest.raises(ValueError, match="already registered"):
        register_gripper_setup(get_gripper_setup("franka"))
    register_gripper_setup(copy)
    assert get_gripper_setup("franka_copy") is copy
    with pytest.raises(TypeError, match="setup"):
        register_gripper_setup("franka")


def test_setup_validates_its_fields():
    base = get_gripper_setup("franka")
    with pytest.raises(ValueError, match="grasp_site_pos"):
        dataclasses.replace(base, grasp_site_pos=(0.0, 0.0))
    with pytest.raises(ValueError, match="grasp_site_quat"):
        dataclasses.replace(base, grasp_site_quat=(0.0, 0.0, 0.0, 0.0))
    with pytest.raises(TypeError, match="load_spec"):
        dataclasses.replace(base, load_spec="hand.xml")


def test_moving_the_site_follows_its_own_approach_axis():
    # The 2F-85 site is rotated about z only, so its approach is still the mount's z.
    setup = get_gripper_setup("robotiq_2f85").with_site_moved(-0.02)
    np.testing.assert_allclose(
        setup.grasp_site_pos, (0.0, 0.0, robotiq.ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT - 0.02)
    )
    tilted = dataclasses.replace(
        get_gripper_setup("franka"), grasp_site_quat=(np.cos(0.25), np.sin(0.25), 0.0, 0.0)
    )  # 0.5 rad about x: the approach tilts towards -y
    moved = np.subtract(tilted.with_site_moved(0.01).grasp_site_pos, tilted.grasp_site_pos)
    np.testing.assert_allclose(moved, 0.01 * rotation_about([1, 0, 0], 0.5)[:, 2], atol=1e-12)


# ---------------------------------------------------------------------------------- geometry


@pytest.mark.parametrize(
    "kind, size",
    [
        (mujoco.mjtGeom.mjGEOM_BOX, [0.03, 0.01, 0.02]),
        (mujoco.mjtGeom.mjGEOM_SPHERE, [0.02, 0, 0]),
        (mujoco.mjtGeom.mjGEOM_CAPSULE, [0.01, 0.03, 0]),
        (mujoco.mjtGeom.mjGEOM_CYLINDER, [0.015, 0.025, 0]),
        (mujoco.mjtGeom.mjGEOM_ELLIPSOID, [0.01, 0.02, 0.03]),
    ],
)
def test_geom_support_matches_brute_force_surface_samples(kind, size):
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(pos=[0.1, -0.2, 0.3], quat=[0.8, 0.2, -0.4, 0.4])
    body.add_geom(type=kind, size=size, pos=[0.01, 0.02, -0.03], quat=[0.6, 0.0, 0.8, 0.0])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # Brute force: a dense cloud of points inside the geom, drawn in its own frame.
    rng = np.random.default_rng(0)
    centre, R = data.geom_xpos[0], data.geom_xmat[0].reshape(3, 3)
    a, b = size[0], size[1]
    extent = {
        mujoco.mjtGeom.mjGEOM_BOX: size,
        mujoco.mjtGeom.mjGEOM_SPHERE: [a, a, a],
        mujoco.mjtGeom.mjGEOM_CAPSULE: [a, a, a + b],
        mujoco.mjtGeom.mjGEOM_CYLINDER: [a, a, b],
        mujoco.mjtGeom.mjGEOM_ELLIPSOID: size,
    }[kind]
    local = rng.uniform(-1.0, 1.0, size=(200_000, 3)) * np.asarray(extent, dtype=float)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        inside = np.ones(len(local), dtype=bool)
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        inside = np.linalg.norm(local, axis=1) <= a
    elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axial = np.clip(local[:, 2], -b, b)
        inside = np.linalg.norm(local - np.outer(axial, [0, 0, 1]), axis=1) <= a
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        inside = np.hypot(local[:, 0], local[:, 1]) <= a
    else:
        inside = np.sum((local / np.asarray(size)) ** 2, axis=1) <= 1.0
    points = centre + local @ R.T
    cloud = points[inside]
    for direction in rng.normal(size=(20, 3)):
        u = direction / np.linalg.norm(direction)
        exact = geom_support(model, data, 0, u)
        brute = float(np.max(cloud @ u))
        assert brute <= exact + 1e-12  # no point of the geom lies beyond its support
        assert exact - brute < 0.001  # and the densest samples come close to it


def test_measured_geometry_matches_the_declared_constants(gripper):
    hand = get_hand(get_gripper_setup(gripper).hand_type)
    g = measure_gripper_geometry(BareGripperScene(gripper))
    assert g.opening_axis == "y"
    assert abs(g.finger_length - hand.finger_length) < 1e-3
    assert abs(g.max_aperture - hand.max_aperture) < 1e-3
    assert abs(g.housing_front) < 1e-3
    assert abs(g.palm_offset_from_mount - hand.palm_offset_from_mount) < 1e-3
    np.testing.assert_allclose(g.pad_midpoint_in_site[:2], 0.0, atol=1e-6)


def test_franka_pad_centre_is_the_main_pad_box_centre(panda_dir):
    scene = BareGripperScene("franka")
    g = measure_gripper_geometry(scene)
    model, data = scene.model, scene.data
    main_pad = max(scene.left_pad_geoms, key=lambda k: np.prod(model.geom_size[k]))
    site_z = data.site_xpos[scene.site_id] @ data.site_xmat[scene.site_id].reshape(3, 3)[:, 2]
    pad_z = data.geom_xpos[main_pad] @ data.site_xmat[scene.site_id].reshape(3, 3)[:, 2]
    assert g.finger_length == pytest.approx(pad_z - site_z, abs=1e-9)
    assert g.finger_length == pytest.approx(franka.FRANKA_FINGER_LENGTH, abs=1e-4)
    assert g.max_aperture == pytest.approx(2 * franka.FRANKA_FINGER_TRAVEL, abs=1e-6)


def test_housing_front_agrees_with_a_probe_sphere(gripper):
    """A 0.5 mm sphere on the approach axis touches the housing just behind the measured front
    and nothing just ahead of it (MuJoCo's own collision as the brute-force check)."""
    scene = BareGripperScene(gripper, PROBE)
    front = measure_gripper_geometry(scene).housing_front
    housing = set(scene.housing_geoms.tolist())

    def touches_housing(z_in_site):
        scene.place_site(make_pose(translation=[0.0, 0.0, -z_in_site]))  # probe at site z
        return any(c.geom in housing for c in scene.object_contacts(tolerance=0.0))

    assert touches_housing(front - 0.0006)
    assert not touches_housing(front + 0.0006)


def test_contacts_grow_with_the_push_into_the_can(gripper):
    scene = BareGripperScene(gripper, "can")
    hand = scene.setup.hand()
    template = hand.grasp_cylinder_side(0.033, 0.123)[0]
    T = template.in_object_frame().sample(0)
    gap = template.info["depth"] - 0.033  # palm to the can's surface
    depths = []
    for extra in (-0.001, 0.001, 0.003):
        scene.place_site(T @ make_pose(translation=[0.0, 0.0, gap + extra]))
        contacts = scene.object_contacts()
        depths.append(contacts[0].penetration if contacts else 0.0)
        if contacts:
            assert int(contacts[0].geom) in set(scene.housing_geoms.tolist())
            assert len({c.geom for c in contacts}) == len(contacts)  # one entry per geom
    assert depths[0] == 0.0
    assert depths[1] == pytest.approx(0.001, abs=3e-4)
    assert depths[2] == pytest.approx(0.003, abs=3e-4)


def test_scene_rejects_a_wrong_mount_and_a_missing_joint():
    base = get_gripper_setup("franka_builtin")
    with pytest.raises(ValueError, match="mount_body"):
        BareGripperScene(dataclasses.replace(base, mount_body="palm"))
    with pytest.raises(ValueError, match="open_qpos"):
        BareGripperScene(dataclasses.replace(base, open_qpos={"finger_joint9": 0.04}))
    with pytest.raises(ValueError, match="left_pad_body"):
        BareGripperScene(dataclasses.replace(base, left_pad_body="thumb"))
    with pytest.raises(ValueError, match="no collision geoms"):
        BareGripperScene(dataclasses.replace(base, left_pad_geoms=("left_finger_pad9",)))


def test_builtin_franka_pads_are_the_fingertip_boxes():
    scene = BareGripperScene("franka_builtin")
    names = [scene.geom_label(int(g)) for g in scene.left_pad_geoms]
    assert names == [f"left_finger_pad{k}" for k in range(1, 6)]
    g = measure_gripper_geometry(scene)
    assert g.finger_length == pytest.approx(franka.FRANKA_FINGER_LENGTH, abs=2e-4)
    assert g.max_aperture == pytest.approx(2 * franka.FRANKA_FINGER_TRAVEL, abs=1e-6)


# ---------------------------------------------------------------------------------- sweep


def test_templates_cover_the_shapes_and_label_repeats():
    hand = get_hand("franka")
    labelled, empty = grasp_templates_for(hand, "can")
    assert [t.label for t in labelled] == [
        "cylinder_side#0",
        "cylinder_side#1",
        "cylinder_top#0",
        "cylinder_bottom#0",
    ]
    assert empty == []
    labelled, empty = grasp_templates_for(hand, "cracker_box")  # 158 x 60 x 210 mm
    assert empty == ["grasp_box_face_y"]  # squeezing across x (158 mm) cannot fit
    assert all("across_y" in t.label for t in labelled)
    assert len(grasp_templates_for(hand, "ball")[0]) == 1


def test_samples_depend_only_on_seed_object_and_template():
    template = grasp_templates_for(get_hand("franka"), "can")[0][0].template
    a = sample_template_poses(template, "can", 0, 10, seed=3)
    np.testing.assert_array_equal(a, sample_template_poses(template, "can", 0, 10, seed=3))
    np.testing.assert_array_equal(a[:4], sample_template_poses(template, "can", 0, 4, seed=3))
    assert not np.allclose(a, sample_template_poses(template, "can", 0, 10, seed=4))
    assert not np.allclose(a, sample_template_poses(template, "can", 1, 10, seed=3))


@pytest.mark.parametrize("name", sorted(GRIPPERS))
def test_shipped_grippers_pass(shipped_reports, name):
    report = shipped_reports[name]
    assert report.passed, report.to_text()
    assert report.total_collisions == 0
    assert report.total_samples == 50 * len(report.sweeps)
    objects = {s.object_name for s in report.sweeps}
    assert objects == {"ball", "can", "cracker_box", "spam_can", "sugar_box"}
    assert all(c.passed for c in report.checks)
    assert report.check("FINGER_LENGTH").passed and report.check("MAX_APERTURE").passed
    last = report.to_text().splitlines()[-1]
    assert last.startswith(f"RESULT: PASS ✓ — 0/{report.total_samples} grasps in collision")
    assert "FINGER_LENGTH within 1 mm" in last and "MAX_APERTURE within 1 mm" in last


def test_same_seed_same_report_and_subsets_agree(shipped_reports):
    full = shipped_reports["franka_builtin"]
    again = validate_gripper("franka_builtin", objects=["can", "sugar_box"])
    assert again.sweeps == tuple(s for s in full.sweeps if s.object_name in ("can", "sugar_box"))
    assert again.geometry == full.geometry


def test_site_moved_back_into_the_housing_is_diagnosed(gripper):
    setup = get_gripper_setup(gripper)
    report = validate_gripper(setup.with_site_moved(-0.020), samples=10, objects=["can", "ball"])
    assert not report.passed
    housing = report.check("housing")
    assert not housing.passed
    assert "housing intrudes 20.0 mm past grasp_site" in housing.message
    assert "move grasp_site forward by 20.0 mm" in housing.message
    declared = setup.hand().finger_length
    measured = report.geometry.finger_length
    assert measured == pytest.approx(declared + 0.020, abs=1e-3)
    finger = report.check("FINGER_LENGTH")
    assert not finger.passed and f"set FINGER_LENGTH = {measured:.4f}" in finger.message
    assert "after moving grasp_site to the palm" in finger.message
    assert report.check("PALM_OFFSET_FROM_MOUNT").passed  # the constant is right, the site wrong
    assert report.total_collisions > 0
    bare = BareGripperScene(setup)
    housing_labels = {bare.geom_label(g) for g in bare.housing_geoms}
    hit = [s for s in report.sweeps if s.collisions]
    assert any(s.worst_geom in housing_labels for s in hit)
    assert all(0.0 < s.worst_penetration < 0.020 for s in hit)
    assert report.to_text().splitlines()[-1].startswith("RESULT: FAIL ✗ — ")


def test_site_ahead_of_the_palm_is_diagnosed(gripper):
    report = validate_gripper(
        get_gripper_setup(gripper).with_site_moved(0.003), samples=5, objects=["can"]
    )
    housing = report.check("housing")
    assert not housing.passed
    assert "3.0 mm ahead" in housing.message and "move grasp_site back by 3.0 mm" in housing.message
    assert report.total_collisions == 0  # too far from the object is not a collision


def test_wrong_finger_length_names_the_measured_value(gripper):
    setup = get_gripper_setup(gripper).with_hand_overrides(finger_length=0.060)
    report = validate_gripper(setup, samples=5, objects=["can"])
    finger = report.check("FINGER_LENGTH")
    assert not finger.passed
    measured = report.geometry.finger_length
    assert f"declared 0.0600 m but the measured pad centre is {measured:.4f} m" in finger.message
    assert f"set FINGER_LENGTH = {measured:.4f}" in finger.message
    assert "FINGER_LENGTH wrong" in report.result_line()
    assert report.check("MAX_APERTURE").passed


def test_wrong_max_aperture_names_the_measured_gap():
    setup = get_gripper_setup("franka_builtin").with_hand_overrides(max_aperture=0.085)
    report = validate_gripper(setup, samples=5, objects=["can"])
    aperture = report.check("MAX_APERTURE")
    assert not aperture.passed and "set MAX_APERTURE = 0.0800" in aperture.message


def test_site_turned_90_degrees_is_diagnosed(gripper):
    setup = get_gripper_setup(gripper)
    turn = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
    w1, v1 = setup.grasp_site_quat[0], np.array(setup.grasp_site_quat[1:])
    w2, v2 = turn[0], turn[1:]
    quat = (w1 * w2 - v1 @ v2, *(w1 * v2 + w2 * v1 + np.cross(v1, v2)))
    report = validate_gripper(
        dataclasses.replace(setup, grasp_site_quat=quat), samples=5, objects=["can"]
    )
    axis = report.check("opening axis")
    assert not axis.passed and "rotate grasp_site by 90°" in axis.message
    assert report.geometry.opening_axis == "x"
    assert report.check("MAX_APERTURE").passed  # the gap itself is still measured right
    assert report.total_collisions > 0  # the fingers now sweep through the object


def test_finger_length_too_long_leaves_the_object_outside_the_pads():
    setup = get_gripper_setup("franka_builtin").with_hand_overrides(finger_length=0.07)
    report = validate_gripper(setup, samples=20, objects=["sugar_box"])
    assert report.total_straddled < report.total_samples
    assert "object outside the pads" in report.result_line()


def test_validate_gripper_rejects_bad_arguments():
    with pytest.raises(ValueError, match="samples"):
        validate_gripper("franka", samples=0)
    with pytest.raises(ValueError, match="seed"):
        validate_gripper("franka", seed=-1)
    with pytest.raises(TypeError, match="objects"):
        validate_gripper("franka", objects="can")
    with pytest.raises(ValueError, match="unknown object type"):
        validate_gripper("franka", objects=["teapot"])
    with pytest.raises(ValueError, match="known grippers"):
        validate_gripper("teapot")


# ---------------------------------------------------------------------------------- scripts


def test_validate_script_exit_codes():
    script = str(SCRIPTS / "validate_gripper.py")
    ok = run_script(script, "--gripper", "franka_builtin", "--samples", "3", "--objects", "can")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert ok.stdout.strip().splitlines()[-1].startswith("RESULT: PASS ✓ — 0/12 grasps")
    bad = run_script(
        script, "--gripper", "franka_builtin", "--samples", "3", "--move-site", "-0.02"
    )
    assert bad.returncode == 1
    assert "move grasp_site forward by 20.0 mm" in bad.stdout
    assert bad.stdout.strip().splitlines()[-1].startswith("RESULT: FAIL ✗")


def test_validate_all_without_the_menagerie_validates_the_builtin_grippers(tmp_path):
    """No MENAGERIE_ROOT, an empty package cache and an unreachable download host."""
    env = {k: v for k, v in os.environ.items() if k != "MENAGERIE_ROOT"}
    env.update(MENAGERIE_CACHE_DIR=str(tmp_path), MENAGERIE_BASE_URL="http://127.0.0.1:9/x")
    script = str(SCRIPTS / "validate_gripper.py")
    result = run_script(script, "--all", "--samples", "2", "--objects", "can", env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = [line for line in result.stdout.splitlines() if line.startswith("RESULT")]
    assert len(lines) == 4
    assert sum(line.startswith("RESULT: PASS ✓") for line in lines) == 2
    for name in MENAGERIE_GRIPPERS:
        assert f"RESULT: NOT VALIDATED — the model of {name!r} is not available here" in lines
    single = run_script(script, "--gripper", "franka", "--samples", "2", env=env)
    assert single.returncode == 1 and "RESULT: FAIL ✗ — could not load" in single.stdout


def test_validate_script_rejects_bad_arguments():
    script = str(SCRIPTS / "validate_gripper.py")
    unknown = run_script(script, "--gripper", "schunk")
    assert unknown.returncode == 2
    assert f"known grippers: {ALL_GRIPPERS}" in unknown.stderr
    assert run_script(script).returncode == 2  # neither --gripper nor --all
    assert run_script(script, "--all", "--samples", "0").returncode == 2


def load_viewer_module():
    spec = importlib.util.spec_from_file_location(
        "visualize_grasps", SCRIPTS / "visualize_grasps.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Divergence theorem: positive and equal to the volume for a closed, outward-wound mesh."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.sum(np.einsum("ij,ij->i", a, np.cross(b, c)))) / 6.0


def test_viewer_primitive_meshes_are_closed_and_outward():
    viewer = load_viewer_module()  # importable without viser
    v, f = viewer.box_mesh(np.array([0.01, 0.02, 0.03]))
    assert signed_volume(v, f) == pytest.approx(8 * 0.01 * 0.02 * 0.03, rel=1e-12)
    n = 32
    v, f = viewer.cylinder_mesh(0.02, 0.05, segments=n)
    polygon_area = 0.5 * n * 0.02**2 * np.sin(2 * np.pi / n)
    assert signed_volume(v, f) == pytest.approx(polygon_area * 0.1, rel=1e-12)
    v, f = viewer.sphere_mesh(0.03)
    assert signed_volume(v, f) == pytest.approx(4 / 3 * np.pi * 0.03**3, rel=0.05)
    v, f = viewer.capsule_mesh(0.01, 0.02)
    exact = 4 / 3 * np.pi * 0.01**3 + np.pi * 0.01**2 * 0.04
    assert signed_volume(v, f) == pytest.approx(exact, rel=0.05)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_viewer_check_serves_http():
    pytest.importorskip("viser")
    port = free_port()
    result = run_script(
        str(SCRIPTS / "visualize_grasps.py"),
        *("--gripper", "franka_builtin", "--object", "can", "--samples", "3"),
        *("--port", str(port), "--check"),
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "OK: the viewer serves HTTP on port" in result.stdout
    assert "Grasp viewer: http://127.0.0.1:" in result.stdout


def test_viewer_rejects_unknown_names():
    script = str(SCRIPTS / "visualize_grasps.py")
    unknown = run_script(script, "--gripper", "schunk", "--object", "can", "--check")
    assert unknown.returncode == 2 and "known grippers" in unknown.stderr
    unknown = run_script(script, "--gripper", "franka", "--object", "teapot", "--check")
    assert unknown.returncode == 2 and "known objects" in unknown.stderr
