"""The thread that steps a TeleopController while browser teleop is on.

``TeleopController.step()`` must be called once per control period by one thread, never
from a tick hook. :class:`TeleopDriver` owns that thread: it starts with :meth:`start`
(which activates the controller and takes the arm at ``OwnerLevel.TELEOP``), renews jog
twists while a jog lasts, and ends with :meth:`stop`, an E-stop, or a preemption that
deactivates the controller. Browser callbacks only call the thread-safe input methods.
Teleop needs the context's background loop (the console starts one): ``step()`` then only
hands the next target to the loop, which ticks on its own.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mj_manipulator.control.teleop import (
    SafetyMode,
    TeleopConfig,
    TeleopController,
    TeleopState,
    save_recording,
)

logger = logging.getLogger(__name__)

ControllerFactory = Callable[[Any, Any], Any]


def _default_factory(config: TeleopConfig) -> ControllerFactory:
    return lambda arm, ctx: TeleopController(arm, ctx, config=config)


class TeleopDriver:
    """Steps one arm's TeleopController on a dedicated thread while teleop is active."""

    def __init__(
        self,
        ctx: Any,
        arm: Any,
        *,
        config: TeleopConfig | None = None,
        factory: ControllerFactory | None = None,
    ) -> None:
        self.ctx = ctx
        self.arm = arm
        self.config = config or TeleopConfig()
        self._factory = factory or _default_factory(self.config)
        self._controller: Any | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._jog: tuple[np.ndarray, float] | None = None
        self.input_kind: str | None = None  # "pose" or "twist": the last input given
        self.steps = 0
        self.last_error = ""

    # ------------------------------------------------------------------ state
    @property
    def controller(self) -> Any:
        """The TeleopController (built on first use: it builds a collision checker)."""
        if self._controller is None:
            self._controller = self._factory(self.arm, self.ctx)
        return self._controller

    @property
    def active(self) -> bool:
        """True while the stepping thread runs and the controller is active."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def state(self) -> TeleopState:
        """The controller's latest state (IDLE when teleop is off)."""
        if self._controller is None or not self.active:
            return TeleopState.IDLE
        return self._controller.state

    @property
    def safety_mode(self) -> SafetyMode:
        """The controller's safety mode (the configured one before it exists)."""
        if self._controller is None:
            return self.config.safety_mode
        return self._controller.safety_mode

    @safety_mode.setter
    def safety_mode(self, mode: SafetyMode) -> None:
        self.config.safety_mode = mode
        if self._controller is not None:
            self._controller.safety_mode = mode

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> str | None:
        """Activate teleop and start stepping; returns why it cannot (None on success)."""
        if self.active:
            return None
        if self.ctx.is_estopped:
            return "the E-stop is engaged; clear it first"
        if not getattr(self.ctx, "background_running", False):
            return "teleop needs the simulation loop running (ctx.start_background())"
        try:
            controller = self.controller
            controller.safety_mode = self.config.safety_mode
            controller.activate()
        except RuntimeError as exc:
            return str(exc)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="mj-web-teleop", daemon=True)
        self._thread.start()
        return None

    def stop(self) -> None:
        """Stop stepping, hold the arm where it is and release it."""
        thread = self._thread
        self._stop.set()
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=5.0)
        self._thread = None
        with self._lock:
            self._jog = None
        if self._controller is not None and self._controller.is_active:
            self._controller.deactivate()

    def _run(self) -> None:
        controller = self.controller
        period = float(self.ctx.control_dt)
        try:
            while not self._stop.is_set():
                start = time.perf_counter()
                self._renew_jog(controller)
                controller.step()
                self.steps += 1
                if not controller.is_active:  # E-stop or deactivated elsewhere
                    logger.info("web teleop on %s ended: controller inactive", controller.name)
                    break
                delay = period - (time.perf_counter() - start)
                if delay > 0:
                    time.sleep(delay)
        except Exception as exc:  # never leave the arm owned by a dead thread
            self.last_error = f"{type(exc).__name__}: {exc}"
            logger.exception("web teleop step failed")
            if controller.is_active:
                controller.deactivate()

    # ------------------------------------------------------------------ inputs
    def set_pose(self, pose: np.ndarray) -> None:
        """Track an EE pose (4x4, world); ends any jog."""
        with self._lock:
            self._jog = None
        self.input_kind = "pose"
        self.controller.set_target_pose(pose)

    def jog(self, twist: np.ndarray, seconds: float) -> None:
        """Move with ``twist`` (world axes) for ``seconds``, renewed by the stepping thread."""
        twist = np.asarray(twist, dtype=float).reshape(6)
        with self._lock:
            self._jog = (twist, time.monotonic() + float(seconds))
        self.input_kind = "twist"
        self.controller.set_target_twist(twist)

    def _renew_jog(self, controller: Any) -> None:
        with self._lock:
            jog = self._jog
            if jog is not None and time.monotonic() > jog[1]:
                self._jog = jog = None
                controller.clear_target()
        if jog is not None:
            controller.set_target_twist(jog[0])

    def clear_target(self) -> None:
        """Forget the current input: the arm holds its commanded pose."""
        with self._lock:
            self._jog = None
        if self._controller is not None:
            self._controller.clear_target()

    def set_gripper(self, closed: bool) -> None:
        """Ask the stepping thread to close (grasp) or open (release) the gripper."""
        self.controller.set_gripper(bool(closed))

    # ------------------------------------------------------------------ recording
    @property
    def recording(self) -> bool:
        """True while teleop steps are being recorded."""
        return self._controller is not None and self._controller.is_recording

    def start_recording(self) -> None:
        """Start recording one frame per teleop step."""
        self.controller.start_recording()

    def stop_recording(self, path: str | Path) -> tuple[Path, int]:
        """Stop recording and save the frames to ``path``; returns (path, frame count)."""
        controller = self.controller
        frames = controller.stop_recording()
        saved = save_recording(frames, path, metadata=controller.recording_metadata())
        return saved, len(frames)
