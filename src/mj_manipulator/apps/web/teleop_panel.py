"""The teleop panel: an SE(3) gizmo at the end effector, jog buttons, gripper, safety mode.

Dragging the gizmo feeds ``TeleopController.set_target_pose`` (teleop starts on the first
drag); the jog buttons move along or about one world axis for ``jog_seconds`` at the speed
slider's share of the teleop speed caps. While teleop is off, while jogging, and after a
drag that ended on an unreachable target, the gizmo follows the real end-effector pose.
The gizmo callback runs on viser's event loop and only stores the pose or hands it to the
controller's thread-safe inputs; starting teleop happens on a short-lived thread.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

import numpy as np

from mj_manipulator.apps.web.tasks import TaskRunner
from mj_manipulator.apps.web.teleop_driver import TeleopDriver
from mj_manipulator.apps.web.trace import ViewerKinematics
from mj_manipulator.control.teleop import SafetyMode, TeleopState
from mj_manipulator.core.transforms import pose_from_pos_quat, pose_to_pos_quat

logger = logging.getLogger(__name__)

GIZMO_NAME = "/teleop_target"
MOVE_OPTIONS = ("-x", "+x", "-y", "+y", "-z", "+z")
TURN_OPTIONS = ("-rx", "+rx", "-ry", "+ry", "-rz", "+rz")
#: The gizmo is moved to the end effector when it is this far (m) away from it.
FOLLOW_TOLERANCE = 5e-4


def jog_twist(option: str, linear: float, angular: float) -> np.ndarray:
    """The world twist of a jog button, e.g. ``"+z"`` -> [0, 0, linear, 0, 0, 0]."""
    sign = -1.0 if option.startswith("-") else 1.0
    axis = "xyz".index(option[-1])
    twist = np.zeros(6)
    if option[1:].startswith("r"):
        twist[3 + axis] = sign * angular
    else:
        twist[axis] = sign * linear
    return twist


class TeleopPanel:
    """Teleop controls for the arms of a context; one :class:`TeleopDriver` per arm."""

    def __init__(
        self,
        gui: Any,
        scene: Any,
        drivers: dict[str, TeleopDriver],
        kinematics: ViewerKinematics,
        runner: TaskRunner,
        *,
        initial_qpos: np.ndarray,
        jog_seconds: float = 0.5,
    ) -> None:
        if not drivers:
            raise ValueError("drivers must name at least one arm")
        self.gui = gui
        self.drivers = drivers
        self.kinematics = kinematics
        self.runner = runner
        self.jog_seconds = float(jog_seconds)
        self.arm_name = next(iter(drivers))
        self._dragging = False
        self._snap = False
        self._latest_pose: np.ndarray | None = None
        self.messages: list[str] = []
        with gui.add_folder("Teleop"):
            self.arm_choice = gui.add_dropdown("arm", tuple(drivers), initial_value=self.arm_name)
            self.toggle = gui.add_button("Start teleop", icon="player-play")
            self.mode = gui.add_dropdown(
                "safety", ("ALLOW", "REJECT"), initial_value=self.driver.safety_mode.name
            )
            self.speed = gui.add_slider("speed %", 5, 100, 5, 50)
            self.move = gui.add_button_group("move", MOVE_OPTIONS)
            self.turn = gui.add_button_group("turn", TURN_OPTIONS)
            self.gripper = gui.add_button_group("gripper", ("open", "close"))
        self.arm_choice.on_update(lambda _e: self._choose_arm(str(self.arm_choice.value)))
        self.toggle.on_click(lambda e: self._toggle(getattr(e, "client", None)))
        self.mode.on_update(lambda _e: self._set_mode(str(self.mode.value)))
        self.move.on_click(lambda e: self.jog(str(self.move.value), getattr(e, "client", None)))
        self.turn.on_click(lambda e: self.jog(str(self.turn.value), getattr(e, "client", None)))
        self.gripper.on_click(
            lambda e: self.set_gripper(self.gripper.value == "close", getattr(e, "client", None))
        )
        ee = kinematics.ee_pose(self.driver.arm, initial_qpos)
        pos, quat = pose_to_pos_quat(ee)
        self.gizmo = scene.add_transform_controls(
            GIZMO_NAME, scale=0.18, depth_test=False, position=pos, wxyz=quat
        )
        self.gizmo.on_update(self._on_gizmo)

    # ------------------------------------------------------------------ helpers
    @property
    def driver(self) -> TeleopDriver:
        """The driver of the selected arm."""
        return self.drivers[self.arm_name]

    def _tell(self, client: Any | None, title: str, body: str) -> None:
        self.messages.append(f"{title}: {body}")
        logger.info("%s: %s", title, body)
        if client is not None:
            client.add_notification(title, body, color="yellow", auto_close_seconds=5.0)

    def _choose_arm(self, name: str) -> None:
        if name == self.arm_name or name not in self.drivers:
            return
        self.driver.stop()
        self.arm_name = name
        self._snap = True

    def _set_mode(self, value: str) -> None:
        self.driver.safety_mode = SafetyMode[value]

    # ------------------------------------------------------------------ actions
    def start(self, client: Any | None = None) -> bool:
        """Start teleop on the selected arm; False (with a message) when refused."""
        if self.runner.busy:
            self._tell(client, "teleop refused", "a task is running; wait for it or E-STOP")
            return False
        error = self.driver.start()
        if error is not None:
            self._tell(client, "teleop refused", error)
            self._snap = True
            return False
        self.toggle.label = "Stop teleop"
        return True

    def stop(self) -> None:
        """Stop teleop: the arm holds where it is and the gizmo snaps back to it."""
        self.driver.stop()
        self.toggle.label = "Start teleop"
        self._snap = True

    def _toggle(self, client: Any | None) -> None:
        if self.driver.active:
            self.stop()
        else:
            self.start(client)

    def jog(self, option: str, client: Any | None = None) -> None:
        """Jog along/about one world axis (``"+x"``, ``"-rz"``, ...) for ``jog_seconds``."""
        if not self.driver.active and not self.start(client):
            return
        share = float(self.speed.value) / 100.0
        config = self.driver.config
        twist = jog_twist(option, share * config.linear_speed, share * config.angular_speed)
        self.driver.jog(twist, self.jog_seconds)

    def set_gripper(self, closed: bool, client: Any | None = None) -> None:
        """Close (grasp) or open (release) the gripper of the selected arm."""
        if self.driver.arm.gripper is None:
            self._tell(client, "no gripper", f"arm {self.arm_name!r} has no gripper")
            return
        if self.driver.active:
            self.driver.set_gripper(closed)
            return
        handle = self.driver.ctx.arm(self.arm_name)
        action = handle.grasp if closed else handle.release
        refusal = self.runner.run("grasp" if closed else "release", action)
        if refusal is not None:
            self._tell(client, "gripper refused", refusal)

    # ------------------------------------------------------------------ gizmo
    def set_gizmo_target(self, pose: np.ndarray, phase: str = "update") -> None:
        """What a gizmo drag does with its pose (``phase`` start/update/end)."""
        self._latest_pose = np.asarray(pose, dtype=float)
        if phase == "end":
            self._dragging = False
        else:
            self._dragging = True
        if self.driver.active:
            self.driver.set_pose(self._latest_pose)
        elif phase == "start":
            threading.Thread(target=self._start_for_drag, name="mj-web-teleop-start").start()

    async def _on_gizmo(self, event: Any) -> None:
        target = event.target
        pose = pose_from_pos_quat(np.asarray(target.position), np.asarray(target.wxyz))
        self.set_gizmo_target(pose, str(event.phase))

    def _start_for_drag(self) -> None:
        if self.start() and self._latest_pose is not None:
            self.driver.set_pose(self._latest_pose)

    def refresh(self, qpos: np.ndarray) -> None:
        """Move the gizmo to the end effector when it should follow it (viewer thread)."""
        driver = self.driver
        if self.toggle.label != ("Stop teleop" if driver.active else "Start teleop"):
            self.toggle.label = "Stop teleop" if driver.active else "Start teleop"
        if self._dragging:
            return
        follow = self._snap or not driver.active or driver.input_kind == "twist"
        if (
            driver.active
            and driver.input_kind == "pose"
            and driver.state in (TeleopState.UNREACHABLE,)
        ):
            driver.clear_target()
            follow = True
        if not follow:
            return
        self._snap = False
        ee = self.kinematics.ee_pose(driver.arm, qpos)
        pos, quat = pose_to_pos_quat(ee)
        far = np.linalg.norm(np.asarray(self.gizmo.position) - pos) > FOLLOW_TOLERANCE
        turned = 1.0 - abs(float(np.dot(np.asarray(self.gizmo.wxyz), quat))) > 1e-7
        if far or turned:
            self.gizmo.position = pos
            self.gizmo.wxyz = quat
