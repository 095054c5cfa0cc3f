"""Record a run or a teleop session as an :class:`Episode`, from a SimContext tick hook.

``recorder.attach(ctx)`` samples every ``every``-th control tick (and once at attach):
observations are joint positions and velocities, EE poses, gripper positions and the
poses of the scene's graspable objects; actions are the commanded joint positions and
gripper commands, plus — with ``teleop=`` a TeleopController — the operator's EE target
(pose or twist) from the controller's recorded frames. ``recorder.finish()`` detaches it
and returns the episode.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np

from mj_manipulator.core import validation
from mj_manipulator.core.transforms import pose_to_pos_quat
from mj_manipulator.datasets.episode import Episode, pose_components
from mj_manipulator.datasets.video import rendering_available
from mj_manipulator.execution.world_state import get_state

logger = logging.getLogger(__name__)


def _pos_quat(T: np.ndarray) -> np.ndarray:
    pos, quat = pose_to_pos_quat(T)
    return np.concatenate([pos, quat])


class EpisodeRecorder:
    """Samples a robot's state every k-th control tick of a SimContext."""

    def __init__(
        self,
        robot: Any,
        *,
        every: int = 1,
        teleop: Any = None,
        cameras: Sequence[str] = (),
        image_size: tuple[int, int] = (240, 320),
    ) -> None:
        self.robot = robot
        self.every = validation.integer(every, "every", minimum=1)
        self.teleop = teleop
        self.cameras = list(cameras)
        self.image_size = image_size
        self.arm_names = sorted(robot.arms)
        self._ctx: Any = None
        self._objects: list[str] = []
        self._rows: dict[str, list[np.ndarray]] = {}
        self._times: list[float] = []
        self._states: list[np.ndarray] = []
        self._images: dict[str, list[np.ndarray]] = {}
        self._renderer: Any = None
        self._t0 = 0.0
        self._frame_dt = 0.0

    # ------------------------------------------------------------------ attach / detach
    def attach(self, ctx: Any) -> None:
        """Start sampling ``ctx``'s ticks (call once the session is open)."""
        env = self.robot.env
        self._ctx = ctx
        self._objects = [n for n in env.active_objects() if env.object_type(n).is_graspable]
        self._t0 = float(ctx.time)
        self._frame_dt = float(getattr(ctx, "control_dt", 0.0)) * self.every
        if self.cameras:
            self._open_renderer()
        if self.teleop is not None and not self.teleop.is_recording:
            self.teleop.start_recording()
        self.sample(ctx)
        ctx.add_tick_hook(self._on_tick)

    def _open_renderer(self) -> None:
        if not rendering_available():
            logger.warning("offscreen rendering is not available; recording without video")
            self.cameras = []
            return
        import mujoco

        height, width = self.image_size
        self._renderer = mujoco.Renderer(self.robot.env.model, height, width)

    def _on_tick(self, ctx: Any) -> None:
        if ctx.tick_count % self.every == 0:
            self.sample(ctx)

    # ------------------------------------------------------------------ sampling
    def sample(self, ctx: Any) -> None:
        """Append one frame of the current state."""
        env, arms = self.robot.env, self.robot.arms
        row: dict[str, np.ndarray] = {
            "obs/joint_pos": np.concatenate(
                [arms[a].get_joint_positions() for a in self.arm_names]
            ),
            "obs/joint_vel": np.concatenate(
                [arms[a].get_joint_velocities() for a in self.arm_names]
            ),
            "obs/ee_pose": np.concatenate(
                [_pos_quat(arms[a].get_ee_pose()) for a in self.arm_names]
            ),
            "obs/gripper": np.array([_gripper(arms[a].gripper)[0] for a in self.arm_names]),
            "obs/object_poses": np.concatenate(
                [_pos_quat(env.get_object_pose(n)) for n in self._objects] or [np.zeros(0)]
            ),
            "action/joint_pos": np.concatenate(
                [ctx.get_target(a)[0] for a in self.arm_names]
                + [np.array([_gripper(arms[a].gripper)[1] for a in self.arm_names])]
            ),
        }
        for key, value in row.items():
            self._rows.setdefault(key, []).append(np.asarray(value, dtype=float))
        self._times.append(float(ctx.time) - self._t0)
        self._states.append(get_state(env.model, env.data))
        if self._renderer is not None:
            for camera in self.cameras:
                self._renderer.update_scene(env.data, camera=camera)
                self._images.setdefault(camera, []).append(self._renderer.render().copy())

    # ------------------------------------------------------------------ result
    def _names(self) -> dict[str, list[str]]:
        joints = [f"{a}.{j}" for a in self.arm_names for j in self.robot.arms[a].config.joint_names]
        grippers = [f"{a}.gripper" for a in self.arm_names]
        ee = [c for a in self.arm_names for c in pose_components(f"{a}.ee")]
        return {
            "obs/joint_pos": joints,
            "obs/joint_vel": joints,
            "obs/ee_pose": ee,
            "obs/gripper": grippers,
            "obs/object_poses": [c for n in self._objects for c in pose_components(n)],
            "action/joint_pos": joints + grippers,
            "action/ee_target_pose": ee,
            "action/ee_target_twist": [
                f"{a}.{c}" for a in self.arm_names for c in ("vx", "vy", "vz", "wx", "wy", "wz")
            ],
        }

    def finish(self, *, task: str = "", success: bool = False, seed: int | None = None) -> Episode:
        """Stop sampling and return the episode recorded so far."""
        if self._ctx is not None:
            self._ctx.remove_tick_hook(self._on_tick)
            self._ctx = None
        n = len(self._times)
        obs = {k.split("/", 1)[1]: np.array(v) for k, v in self._rows.items() if k[:4] == "obs/"}
        actions = {"joint_pos": np.array(self._rows.get("action/joint_pos", [])).reshape(n, -1)}
        if self.teleop is not None:
            actions.update(self._teleop_targets(np.array(self._times) + self._t0))
        episode = Episode(
            timestamps=np.array(self._times),
            observations=obs,
            actions=actions,
            names=self._names(),
            states=np.array(self._states) if self._states else None,
            task=task,
            success=bool(success),
            seed=seed,
            model_xml=_model_xml(self.robot.env),
            images={c: np.array(frames, dtype=np.uint8) for c, frames in self._images.items()},
            metadata={
                "arms": self.arm_names,
                "objects": list(self._objects),
                "every": self.every,
                "frame_dt": self._frame_dt,
            },
        )
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        return episode

    def _teleop_targets(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """The operator's EE target at each sampled time, from the controller's frames."""
        frames = self.teleop.stop_recording() if self.teleop.is_recording else []
        pose = np.full((len(times), 7), np.nan)
        twist = np.full((len(times), 6), np.nan)
        if frames:
            frame_times = np.array([f.time for f in frames])
            for i, t in enumerate(times):
                j = int(np.searchsorted(frame_times, t + 1e-9, side="right")) - 1
                if j < 0:
                    continue
                if frames[j].target_pose is not None:
                    pose[i] = _pos_quat(frames[j].target_pose)
                if frames[j].target_twist is not None:
                    twist[i] = frames[j].target_twist
        return {"ee_target_pose": pose, "ee_target_twist": twist}


def _gripper(gripper: Any) -> tuple[float, float]:
    """(measured position, commanded fraction) of a gripper; zeros without one."""
    if gripper is None:
        return 0.0, 0.0
    measured = float(gripper.get_position())
    commanded = getattr(gripper, "commanded_fraction", None)
    return measured, float(commanded()) if commanded is not None else measured


def _model_xml(env: Any) -> str | None:
    """MJCF text of the spec the model was compiled from, when the environment kept it."""
    spec = getattr(env, "spec", None)
    if spec is None:
        return None
    try:
        return spec.to_xml()
    except Exception as exc:  # a spec that cannot be written back is recorded without it
        logger.warning("could not write the model as MJCF: %s", exc)
        return None
