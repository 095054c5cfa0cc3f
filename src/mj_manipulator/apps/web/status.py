"""Safety and status: the E-stop buttons and the status panel's text.

The status text is built by plain functions of the context, robot and teleop state so it
can be tested without a browser: E-stop state, teleop state and its limiting factor, who
owns each arm (``ctx.ownership``), what each gripper holds (``ctx.verifiers`` and the grasp
manager), and the last primitive's result with its failure reason (``robot.last_result``).
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from mj_manipulator.control.teleop import SafetyMode, TeleopState

logger = logging.getLogger(__name__)

#: A joint closer than this (rad) to a limit is reported as the limiting factor.
JOINT_LIMIT_MARGIN = 0.02


def owner_text(ctx: Any, name: str) -> str:
    """``TELEOP (TeleopController)``-style text for the owner of ``name``, or ``idle``."""
    owner = ctx.ownership.owner(name)
    if owner is None:
        return "idle"
    token = owner.token
    label = getattr(token, "name", None)
    what = label if isinstance(label, str) and label != name else type(token).__name__
    return f"{owner.level.name} ({what})"


def holding_text(ctx: Any, name: str) -> str:
    """What the gripper of arm ``name`` holds, from its grasp verifier and grasp manager."""
    parts = []
    verifier = getattr(ctx, "verifiers", {}).get(name)
    if verifier is not None:
        state = verifier.state.name
        obj = getattr(verifier, "object_name", None)
        parts.append(f"{state} {obj}" if obj else state)
        if state == "LOST" and getattr(verifier, "lost_reason", ""):
            parts.append(verifier.lost_reason)
    manager = getattr(ctx, "grasp_manager", None)
    if manager is not None and hasattr(manager, "get_grasped_by"):
        held = list(manager.get_grasped_by(name))
        if held and not any(h in " ".join(parts) for h in held):
            parts.append("attached: " + ", ".join(held))
    return "; ".join(parts) if parts else "nothing"


def joint_limit_factor(arm: Any, q: np.ndarray) -> str | None:
    """``joint limit: joint4`` when a joint of ``arm`` is within the margin of a limit."""
    try:
        lower, upper = arm.get_joint_limits()
    except (AttributeError, TypeError, ValueError):
        return None
    q = np.asarray(q, dtype=float)
    near = (q - lower < JOINT_LIMIT_MARGIN) | (upper - q < JOINT_LIMIT_MARGIN)
    if not np.any(near):
        return None
    index = int(np.flatnonzero(near)[0])
    names = list(getattr(getattr(arm, "config", None), "joint_names", []) or [])
    label = names[index] if index < len(names) else f"joint {index}"
    return f"joint limit: {label}"


def limiting_factor(
    state: TeleopState, input_kind: str | None, mode: SafetyMode, joint: str | None
) -> str:
    """What limits teleop now, from its state, the last input kind and joint limits."""
    if state is TeleopState.IDLE:
        return "none (no live input)"
    if state is TeleopState.TRACKING_COLLISION:
        if mode is SafetyMode.REJECT:
            return "collision ahead: held before contact (REJECT)"
        return "in collision (ALLOW: moving anyway)"
    if state is TeleopState.UNREACHABLE:
        if input_kind == "pose":
            return "target out of reach (no IK solution)"
        return joint or "workspace boundary or singularity"
    return joint or "none (speed caps only)"


def teleop_lines(driver: Any | None, q: np.ndarray | None) -> list[str]:
    """Status lines of browser teleop (``driver`` is a TeleopDriver or None; ``q`` the
    arm's joint positions, for the joint-limit check)."""
    if driver is None:
        return ["**teleop** unavailable"]
    state = driver.state
    joint = joint_limit_factor(driver.arm, q) if q is not None and driver.active else None
    factor = limiting_factor(state, driver.input_kind, driver.safety_mode, joint)
    on = "on" if driver.active else "off"
    lines = [
        f"**teleop** {on} — {state.name} ({driver.safety_mode.name})",
        f"limiting factor: {factor}",
    ]
    if driver.last_error:
        lines.append(f"teleop error: {driver.last_error}")
    return lines


def result_line(robot: Any | None) -> str:
    """The last primitive's result: ``pickup can_0: OK`` or ``place: FAILED (reason)``."""
    result = getattr(robot, "last_result", None) if robot is not None else None
    if result is None:
        return "**last primitive** none yet"
    what = " ".join(str(p) for p in (result.primitive, result.object_name) if p)
    if result.destination:
        what += f" -> {result.destination}"
    if result.success:
        return f"**last primitive** {what}: OK"
    reason = result.reason or "no reason given"
    return f"**last primitive** {what}: FAILED ({reason})"


def status_markdown(
    ctx: Any,
    *,
    robot: Any | None = None,
    driver: Any | None = None,
    arm_q: np.ndarray | None = None,
    estop_reason: str = "",
) -> str:
    """The whole status panel as markdown (one paragraph per line).

    ``arm_q`` is the teleop arm's joint positions (from a pose snapshot); ``estop_reason``
    is shown while the E-stop is engaged.
    """
    if ctx.is_estopped:
        lines = [f"**E-STOP ENGAGED** ({estop_reason or 'engaged'})"]
    else:
        lines = ["E-stop: clear"]
    lines += teleop_lines(driver, arm_q)
    for name in ctx.arms:
        lines.append(f"**{name}** owner: {owner_text(ctx, name)}; holds: {holding_text(ctx, name)}")
    lines.append(result_line(robot))
    return "\n\n".join(lines)


class SafetyPanel:
    """E-STOP and clear buttons (first in the panel) and the status text under them."""

    def __init__(self, gui: Any, ctx: Any, *, on_estop: Any | None = None) -> None:
        self.gui = gui
        self.ctx = ctx
        self._on_estop = on_estop
        self.estop_button = gui.add_button(
            "E-STOP", color="red", icon="hand-stop", hint="stop every motion now"
        )
        self.clear_button = gui.add_button(
            "Clear E-stop", color="gray", hint="accept new motions again"
        )
        self.status = gui.add_markdown("")
        self.estop_button.on_click(lambda _event: self.estop("browser E-STOP"))
        self.clear_button.on_click(lambda _event: self.clear())
        self.estop_times: list[float] = []
        self.reason = ""

    def estop(self, reason: str) -> None:
        """Engage the E-stop (what the button does; any thread)."""
        self.estop_times.append(time.perf_counter())
        self.reason = reason
        self.ctx.estop(reason)
        if self._on_estop is not None:
            self._on_estop()

    def clear(self) -> None:
        """Release the E-stop (what the clear button does)."""
        self.ctx.clear_estop()

    def show(self, text: str) -> None:
        """Replace the status text if it changed."""
        if self.status.content != text:
            self.status.content = text
