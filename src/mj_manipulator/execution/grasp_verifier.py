"""GraspVerifier: is the object we think we hold still in the hand?

Three load signals, each optional:

- finger contact: both finger groups still touch the object (the most direct signal in
  simulation and for grippers with tactile/current feedback);
- gripper position: the fingers closed further than at grasp time (the object slipped out
  and the fingers moved into the space it occupied);
- wrist force: the static load measured by the F/T sensor dropped by a large part of the
  load seen just after the grasp (the weight is gone).

A signal has to fire for ``lost_ticks`` consecutive ticks before the state flips to LOST,
which rejects single-tick contact flicker during fast motions.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

logger = logging.getLogger(__name__)


class GraspState(enum.Enum):
    """What the verifier believes about the hand."""

    IDLE = "idle"
    HOLDING = "holding"
    LOST = "lost"


@dataclass
class GraspVerifierConfig:
    """Thresholds of the load signals."""

    lost_ticks: int = 6
    position_slip: float = 0.15
    use_contacts: bool = True
    use_position: bool = True
    use_wrist_force: bool = True
    force_drop_fraction: float = 0.6
    min_force_signal: float = 1.0

    def __post_init__(self) -> None:
        if self.lost_ticks < 1:
            raise ValueError(f"lost_ticks must be >= 1, got {self.lost_ticks}")
        if not 0 < self.force_drop_fraction <= 1:
            raise ValueError(
                f"force_drop_fraction must be in (0, 1], got {self.force_drop_fraction}"
            )


class GraspVerifier:
    """Tracks IDLE / HOLDING / LOST for one gripper from its load signals."""

    def __init__(
        self,
        gripper: Any,
        *,
        arm: Any | None = None,
        config: GraspVerifierConfig | None = None,
    ) -> None:
        self.gripper = gripper
        self.arm = arm
        self.config = config or GraspVerifierConfig()
        self.state = GraspState.IDLE
        self.object_name: str | None = None
        self.lost_reason = ""
        self._object_body = -1
        self._baseline_position = 0.0
        self._baseline_force: np.ndarray | None = None
        self._bad_ticks = 0
        self._listeners: list[Callable[[GraspVerifier], None]] = []
        self.ft_available = True

    def on_lost(self, callback: Callable[[GraspVerifier], None]) -> None:
        """Call ``callback(verifier)`` when the state flips to LOST."""
        self._listeners.append(callback)

    def mark_grasped(self, object_name: str) -> None:
        """Start verifying a grasp of ``object_name``: record the signal baselines now."""
        model = self.gripper.model
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, object_name)
        if bid < 0:
            raise ValueError(f"object_name: no body named {object_name!r}")
        self.object_name = object_name
        self._object_body = int(bid)
        self._baseline_position = self.gripper.get_position()
        self._baseline_force = self._read_force()
        self._bad_ticks = 0
        self.lost_reason = ""
        self.state = GraspState.HOLDING

    def mark_released(self) -> None:
        """Stop verifying: back to IDLE."""
        self.state = GraspState.IDLE
        self.object_name = None
        self._object_body = -1
        self._bad_ticks = 0

    def _read_force(self) -> np.ndarray | None:
        arm = self.arm
        if not (self.config.use_wrist_force and self.ft_available and arm is not None):
            return None
        if not getattr(arm, "has_ft_sensor", False):
            return None
        try:
            return np.asarray(arm.get_ft_wrench()[:3], dtype=float).copy()
        except RuntimeError:
            return None

    def signals(self) -> dict[str, bool]:
        """Which loss signals fire right now (True = looks lost)."""
        cfg = self.config
        out: dict[str, bool] = {}
        if cfg.use_contacts:
            contacts = self.gripper.finger_contacts()
            out["contact"] = self._object_body not in contacts.both()
        if cfg.use_position:
            out["position"] = (
                self.gripper.get_position() > self._baseline_position + cfg.position_slip
            )
        base = self._baseline_force
        if base is not None and np.linalg.norm(base) >= cfg.min_force_signal:
            now = self._read_force()
            if now is not None:
                out["wrist_force"] = float(np.linalg.norm(now)) < (
                    1.0 - cfg.force_drop_fraction
                ) * float(np.linalg.norm(base))
        return out

    def tick(self) -> GraspState:
        """Evaluate the signals once (call every control cycle)."""
        if self.state is not GraspState.HOLDING:
            return self.state
        fired = [name for name, bad in self.signals().items() if bad]
        if fired:
            self._bad_ticks += 1
            if self._bad_ticks >= self.config.lost_ticks:
                self.state = GraspState.LOST
                self.lost_reason = f"{self.object_name} lost ({', '.join(fired)})"
                logger.warning("grasp verifier: %s", self.lost_reason)
                for cb in list(self._listeners):
                    cb(self)
        else:
            self._bad_ticks = 0
        return self.state

    @property
    def is_holding(self) -> bool:
        """True while the verifier believes the object is held."""
        return self.state is GraspState.HOLDING


def verifier_for_arm(arm: Any, *, ft_available: bool) -> GraspVerifier | None:
    """A verifier for ``arm``'s gripper, or None when it has none that reports finger contacts."""
    gripper = getattr(arm, "gripper", None)
    if gripper is None or not hasattr(gripper, "finger_contacts"):
        return None
    verifier = GraspVerifier(gripper, arm=arm)
    verifier.ft_available = ft_available
    return verifier
