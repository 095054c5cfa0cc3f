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
from mj_manipulator.apps.web.geometry import (  # noqa: F401  (the meshes, as before)
    box_mesh,
    capsule_mesh,
    cylinder_mesh,
    geom_mesh,
    sphere_mesh,
)
from mj_manipulator.apps.web.pose_buffer import PoseBuffer
from mj_manipulator.apps.web.scene import SceneMirror, body_node_name
from mj_manipulator.core.transforms import pose_to_pos_quat
from mj_manipulator.world.menagerie import MenagerieNotFoundError
from mj_manipulator.world.objects import get_object_type, object_types

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
HOUSING_RGB = (150, 150, 160)
FINGER_RGB = (200, 200, 210)
COLLISION_RGB = (230, 40, 40)
TOUCHING_RGB = (140, 0, 0)
OBJECT_RGB = (110, 150, 220)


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
    """The viser scene (the shared scene mirroring) and panel of one gripper and one object."""

    def __init__(self, scene: BareGripperScene, grasps, server, *, show_visual: bool) -> None:
        self.scene = scene
        self.grasps = grasps  # label -> (poses (n, 4, 4), contacts per sample)
        self.server = server
        model = scene.model
        scene.place_site(np.eye(4))

        pad_geoms = set(scene.left_pad_geoms) | set(scene.right_pad_geoms)
        housing = set(int(g) for g in scene.housing_geoms)
        if show_visual:
            bodies = {int(model.geom_bodyid[g]) for g in scene.gripper_geoms}
            drawn = visual_geoms(model, bodies)
        else:
            drawn = [int(g) for g in scene.gripper_geoms]
        object_geoms = [int(g) for g in scene.object_geoms]
        self.buffer = PoseBuffer(model)
        self.buffer.capture(scene.data)
        self.mirror = SceneMirror(
            server.scene, model, self.buffer.snapshot(), geoms=drawn + object_geoms, grid=False
        )
        # Neutral and see-through object, so red always means the gripper.
        self.mirror.set_colour(object_geoms, OBJECT_RGB)
        for g in object_geoms:
            if g in self.mirror.geoms:
                self.mirror.geoms[g].opacity = 0.6
        self.colours = {}
        for g in drawn:
            rgb = HOUSING_RGB if g in housing or show_visual else FINGER_RGB
            self.colours[g] = (90, 90, 100) if g in pad_geoms else rgb
            self.mirror.set_colour([g], self.colours[g])
        server.scene.add_frame("/object_frame", axes_length=0.05, axes_radius=0.001)
        pos, quat = pose_to_pos_quat(scene.T_mount_site)
        server.scene.add_frame(
            f"{body_node_name(self.mirror.root, scene.mount_id)}/grasp_site",
            axes_length=0.04,
            axes_radius=0.0015,
            position=pos,
            wxyz=quat,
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

    def show(self) -> None:
        """Teleport the gripper to the selected sample and colour it by its contacts."""
        poses, contacts = self.grasps[self.template.value]
        k = int(self.sample.value)
        self.scene.place_site(poses[k])
        self.buffer.capture(self.scene.data)
        self.mirror.update(self.buffer.snapshot())
        hits: list[GraspContact] = contacts[k]
        touching = {c.geom for c in hits}
        for g, rgb in self.colours.items():
            if hits:
                rgb = TOUCHING_RGB if g in touching else COLLISION_RGB
            self.mirror.set_colour([g], rgb)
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
