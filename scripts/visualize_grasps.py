"""Web viewer: a bare gripper teleported through TSR-sampled grasps of one catalog object.

    uv run python scripts/visualize_grasps.py --gripper robotiq_2f85 --object can
    uv run python scripts/visualize_grasps.py --gripper franka --object spam_can --samples 50
    uv run python scripts/visualize_grasps.py --gripper franka --object can --check  # smoke test

Open the printed address in a browser. Pick a template in the dropdown and move the sample
slider: the open gripper jumps to that grasp with its grasp site on the sampled palm pose. The
gripper turns red when any of its collision geoms penetrates the object; the panel names the
geoms and depths. Samples are drawn exactly as ``scripts/validate_gripper.py`` draws them (same
seed, same poses). ``--move-site`` / ``--finger-length`` try a change before editing the code.

Needs the ``viewer`` extra (``uv pip install viser``). A busy port makes viser take the next
free one; the address printed is the one actually served.
"""

from __future__ import annotations

import argparse
import sys
import time
import urllib.request

import mujoco
import numpy as np

from mj_manipulator.apps.gripper_validation import (
    BareGripperScene,
    GraspContact,
    get_gripper_setup,
    grasp_templates_for,
    gripper_setups,
    sample_template_poses,
)
from mj_manipulator.core.transforms import pose_inverse, pose_to_pos_quat
from mj_manipulator.world.menagerie import MenagerieNotFoundError
from mj_manipulator.world.objects import get_object_type, object_types

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
HOUSING_RGB = (150, 150, 160)
FINGER_RGB = (200, 200, 210)
COLLISION_RGB = (230, 40, 40)
TOUCHING_RGB = (140, 0, 0)
OBJECT_RGB = (110, 150, 220)


# ---------------------------------------------------------------------------------- meshes


def box_mesh(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and outward-wound triangles of a box with half sizes ``half``."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
        ]
    )  # fmt: skip
    return corners * half, faces


def sphere_mesh(
    radius: float, rings: int = 12, segments: int = 24
) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    vertices = radius * np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    vertices = vertices.reshape(-1, 3)
    faces = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            faces += [[a, c, d], [a, d, b]]
    return vertices, np.array(faces)


def cylinder_mesh(
    radius: float, half_height: float, segments: int = 32
) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder along z."""
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi)], -1)
    bottom = np.column_stack([ring, np.full(segments, -half_height)])
    top = np.column_stack([ring, np.full(segments, half_height)])
    vertices = np.vstack([bottom, top, [[0, 0, -half_height], [0, 0, half_height]]])
    nb, nt = 2 * segments, 2 * segments + 1
    faces = []
    for j in range(segments):
        k = (j + 1) % segments
        faces += [[j, k, segments + k], [j, segments + k, segments + j]]
        faces += [[nb, k, j], [nt, segments + j, segments + k]]
    return vertices, np.array(faces)


def capsule_mesh(radius: float, half_length: float) -> tuple[np.ndarray, np.ndarray]:
    """A capsule along z: a sphere whose upper and lower halves are pushed apart."""
    vertices, faces = sphere_mesh(radius)
    vertices = vertices.copy()
    vertices[:, 2] += np.where(vertices[:, 2] >= 0.0, half_length, -half_length)
    return vertices, faces


def geom_mesh(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Triangles of one geom in its own frame, or None for planes and height fields."""
    kind = model.geom_type[geom]
    size = model.geom_size[geom]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return box_mesh(size)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return sphere_mesh(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return cylinder_mesh(size[0], size[1])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return capsule_mesh(size[0], size[1])
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        vertices, faces = sphere_mesh(1.0)
        return vertices * size, faces
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        return model.mesh_vert[v0 : v0 + nv].copy(), model.mesh_face[f0 : f0 + nf].copy()
    return None


def geom_pose_in_body(data: mujoco.MjData, geom: int, body: int) -> np.ndarray:
    """Pose (4x4) of a geom in a body's frame, from the current forward kinematics."""
    T_world_geom, T_world_body = np.eye(4), np.eye(4)
    T_world_geom[:3, :3] = data.geom_xmat[geom].reshape(3, 3)
    T_world_geom[:3, 3] = data.geom_xpos[geom]
    T_world_body[:3, :3] = data.xmat[body].reshape(3, 3)
    T_world_body[:3, 3] = data.xpos[body]
    return pose_inverse(T_world_body) @ T_world_geom


def visual_geoms(model: mujoco.MjModel, bodies: set[int]) -> list[int]:
    """Non-colliding geoms of ``bodies`` in visible groups (0-2)."""
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in bodies
        and not (model.geom_contype[g] or model.geom_conaffinity[g])
        and model.geom_group[g] <= 2
    ]


# ---------------------------------------------------------------------------------- viewer


class GraspViewer:
    """The viser scene and panel of one gripper and one object."""

    def __init__(self, scene: BareGripperScene, grasps, server, *, show_visual: bool) -> None:
        self.scene = scene
        self.grasps = grasps  # label -> (poses (n, 4, 4), contacts per sample)
        self.server = server
        model, data = scene.model, scene.data
        scene.place_site(np.eye(4))
        mount = scene.mount_id

        for g in scene.object_geoms:  # neutral and see-through, so red always means the gripper
            self._add_geom(f"/object/geom_{g}", g, None, OBJECT_RGB, opacity=0.6)
        server.scene.add_frame("/object/frame", axes_length=0.05, axes_radius=0.001)

        pad_geoms = set(scene.left_pad_geoms) | set(scene.right_pad_geoms)
        housing = set(int(g) for g in scene.housing_geoms)
        self.frame = server.scene.add_frame("/gripper", show_axes=False)
        if show_visual:
            bodies = {int(model.geom_bodyid[g]) for g in scene.gripper_geoms}
            drawn = visual_geoms(model, bodies)
        else:
            drawn = [int(g) for g in scene.gripper_geoms]
        self.meshes = {}
        for g in drawn:
            rgb = HOUSING_RGB if g in housing or show_visual else FINGER_RGB
            if g in pad_geoms:
                rgb = (90, 90, 100)
            handle = self._add_geom(f"/gripper/geom_{g}", g, geom_pose_in_body(data, g, mount), rgb)
            if handle is not None:
                self.meshes[g] = (handle, rgb)
        pos, quat = pose_to_pos_quat(scene.T_mount_site)
        server.scene.add_frame(
            "/gripper/grasp_site", axes_length=0.04, axes_radius=0.0015, position=pos, wxyz=quat
        )

        server.initial_camera.position = (0.32, -0.32, 0.22)
        server.initial_camera.look_at = (0.0, 0.0, 0.0)
        server.initial_camera.up = (0.0, 0.0, 1.0)

        labels = list(grasps)
        counts = {label: sum(bool(c) for c in grasps[label][1]) for label in labels}
        n = len(next(iter(grasps.values()))[0])
        server.gui.add_markdown(
            f"**{scene.setup.name}** on **{scene.object_type.name}** — "
            f"{sum(counts.values())}/{n * len(labels)} sampled grasps in collision"
        )
        self.template = server.gui.add_dropdown(
            "template", [f"{label}" for label in labels], initial_value=labels[0]
        )
        self.sample = server.gui.add_slider("sample", 0, max(n - 1, 0), 1, 0)
        self.next_hit = server.gui.add_button("next collision")
        self.status = server.gui.add_markdown("")
        self.table = server.gui.add_markdown(
            "\n".join(f"- `{label}`: {counts[label]}/{n} in collision" for label in labels)
        )
        self.template.on_update(lambda _: self.show())
        self.sample.on_update(lambda _: self.show())
        self.next_hit.on_click(lambda _: self.jump_to_next_collision())
        self.show()

    def _add_geom(
        self,
        name: str,
        geom: int,
        T_body_geom: np.ndarray | None,
        rgb,
        opacity: float | None = None,
    ):
        model, data = self.scene.model, self.scene.data
        triangles = geom_mesh(model, geom)
        if triangles is None:
            return None
        if T_body_geom is None:  # world-fixed: use the current world pose
            T_body_geom = np.eye(4)
            T_body_geom[:3, :3] = data.geom_xmat[geom].reshape(3, 3)
            T_body_geom[:3, 3] = data.geom_xpos[geom]
        pos, quat = pose_to_pos_quat(T_body_geom)
        vertices, faces = triangles
        return self.server.scene.add_mesh_simple(
            name,
            vertices.astype(np.float32),
            faces.astype(np.uint32),
            color=rgb,
            position=pos,
            wxyz=quat,
            flat_shading=True,
            opacity=opacity,
        )

    def show(self) -> None:
        """Teleport the gripper to the selected sample and colour it by its contacts."""
        poses, contacts = self.grasps[self.template.value]
        k = int(self.sample.value)
        pos, quat = pose_to_pos_quat(self.scene.mount_pose_for(poses[k]))
        self.frame.position = pos
        self.frame.wxyz = quat
        hits: list[GraspContact] = contacts[k]
        touching = {c.geom for c in hits}
        for g, (handle, rgb) in self.meshes.items():
            if not hits:
                handle.color = rgb
            else:
                handle.color = TOUCHING_RGB if g in touching else COLLISION_RGB
        if hits:
            lines = "\n".join(f"- `{c.label}`: {c.penetration * 1e3:.1f} mm" for c in hits)
            self.status.content = f"**Collision** at sample {k}:\n{lines}"
        else:
            self.status.content = f"Sample {k}: no collision"

    def jump_to_next_collision(self) -> None:
        """Move the slider to the next sample of this template that collides (wrapping)."""
        _, contacts = self.grasps[self.template.value]
        n = len(contacts)
        start = int(self.sample.value)
        for step in range(1, n + 1):
            k = (start + step) % n
            if contacts[k]:
                self.sample.value = k
                return
        self.status.content = "No sample of this template collides."


def sweep(scene: BareGripperScene, samples: int, seed: int) -> dict:
    """label -> (poses, contacts per sample) for every template of the object, as validated."""
    hand = scene.setup.hand()
    templates, _ = grasp_templates_for(hand, scene.object_type)
    grasps = {}
    for index, item in enumerate(templates):
        poses = sample_template_poses(item.template, scene.object_type.name, index, samples, seed)
        contacts = []
        for T in poses:
            scene.place_site(T)
            contacts.append(scene.object_contacts())
        grasps[item.label] = (poses, contacts)
    return grasps


def serves_http(port: int, timeout: float = 10.0) -> bool:
    """True when the viewer page answers HTTP 200 on 127.0.0.1:``port`` within ``timeout``."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2.0) as reply:
                return reply.status == 200 and len(reply.read()) > 0
        except OSError:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.2)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options (argparse exits with code 2 on malformed ones)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gripper", required=True, help=f"one of: {', '.join(gripper_setups())}")
    parser.add_argument("--object", required=True, help="catalog object type, e.g. can")
    parser.add_argument("--samples", type=int, default=20, help="samples per template")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample generators")
    parser.add_argument("--port", type=int, default=8080, help="preferred port")
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on")
    parser.add_argument("--visual", action="store_true", help="draw visual meshes, not collision")
    parser.add_argument("--move-site", type=float, default=0.0, metavar="M")
    parser.add_argument("--finger-length", type=float, metavar="M")
    parser.add_argument("--check", action="store_true", help="serve, fetch the page, exit")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Start the viewer (or, with --check, verify that it serves); returns the exit code."""
    args = parse_args(argv)
    if args.gripper not in gripper_setups():
        print(
            f"error: unknown gripper {args.gripper!r}; known grippers: "
            f"{', '.join(gripper_setups())}",
            file=sys.stderr,
        )
        return EXIT_USAGE
    if args.object not in object_types():
        print(
            f"error: unknown object {args.object!r}; known objects: {', '.join(object_types())}",
            file=sys.stderr,
        )
        return EXIT_USAGE
    if args.samples < 1 or args.seed < 0:
        print("error: --samples must be >= 1 and --seed >= 0", file=sys.stderr)
        return EXIT_USAGE
    try:
        import viser
    except ImportError:
        print("error: viser is not installed (uv pip install viser)", file=sys.stderr)
        return EXIT_FAIL

    setup = get_gripper_setup(args.gripper)
    if args.move_site:
        setup = setup.with_site_moved(args.move_site)
    if args.finger_length is not None:
        setup = setup.with_hand_overrides(finger_length=args.finger_length)
    try:
        scene = BareGripperScene(setup, get_object_type(args.object))
        grasps = sweep(scene, args.samples, args.seed)
    except MenagerieNotFoundError as exc:
        print(f"error: model unavailable: {exc}", file=sys.stderr)
        return EXIT_FAIL
    if not grasps:
        print(f"error: {args.gripper} has no grasp template for {args.object}", file=sys.stderr)
        return EXIT_FAIL

    server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
    try:
        GraspViewer(scene, grasps, server, show_visual=args.visual)
        port = server.get_port()  # may differ from --port when that one was busy
        shown = "127.0.0.1" if args.host in ("0.0.0.0", "") else args.host
        print(f"Grasp viewer: http://{shown}:{port}", flush=True)
        if args.check:
            if serves_http(port):
                print(f"OK: the viewer serves HTTP on port {port}")
                return EXIT_OK
            print(f"FAIL: no HTTP answer on 127.0.0.1:{port}")
            return EXIT_FAIL
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            return EXIT_OK
    finally:
        server.stop()


if __name__ == "__main__":
    sys.exit(main())
