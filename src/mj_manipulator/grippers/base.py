"""ParallelGripper: the generic two-finger gripper behind FrankaGripper and RobotiqGripper.

A gripper is one actuator (open ... closed control range), a set of mechanism joints whose
positions follow the closing fraction, and two finger body groups whose contacts decide
whether something is held. Physics mode drives the actuator; kinematic mode writes the
mechanism joints from a table of (fraction -> joint positions), recorded from physics for
linkages such as the Robotiq 2F-85.
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.core.free_joints import free_joint_of
from mj_manipulator.core.mujoco_model import name_to_id, spec_body, subtree_mask
from mj_manipulator.core.validation import in_range

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class GripperContacts:
    """Which bodies touch the left and right finger groups right now."""

    left: frozenset[int]
    right: frozenset[int]

    def both(self) -> frozenset[int]:
        """Bodies touching both fingers."""
        return self.left & self.right


def _ids(
    model: mujoco.MjModel, obj: mujoco.mjtObj, names: Sequence[str], what: str, argument: str
) -> np.ndarray:
    """Ids of the named objects of one kind (a ValueError naming ``argument`` if one is missing)."""
    return np.array([name_to_id(model, obj, n, what, argument=argument) for n in names], dtype=int)


def _body_ids(model: mujoco.MjModel, names: Sequence[str], argument: str) -> np.ndarray:
    return _ids(model, mujoco.mjtObj.mjOBJ_BODY, names, "body", argument)


class ParallelGripper:
    """Generic parallel-jaw gripper over MuJoCo names (see module docstring)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        hand_type: str,
        actuator: str,
        ctrl_open: float,
        ctrl_closed: float,
        mechanism_joints: Sequence[str],
        left_finger_bodies: Sequence[str],
        right_finger_bodies: Sequence[str],
        kinematic_table: np.ndarray,
        attach_body: str,
        position_joint: str | None = None,
        arm_name: str | None = None,
    ) -> None:
        self.model = model
        self.data = data
        self._hand_type = hand_type
        self.arm_name = arm_name
        self._actuator_id = name_to_id(
            model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator, "actuator", argument="actuator"
        )
        self._ctrl_open = float(ctrl_open)
        self._ctrl_closed = float(ctrl_closed)
        jids = _ids(model, mujoco.mjtObj.mjOBJ_JOINT, mechanism_joints, "joint", "mechanism_joints")
        self.mechanism_joint_ids = jids
        self.mechanism_qpos = model.jnt_qposadr[self.mechanism_joint_ids].astype(int)
        self.mechanism_qvel = model.jnt_dofadr[self.mechanism_joint_ids].astype(int)
        table = np.asarray(kinematic_table, dtype=float)
        if table.ndim != 2 or table.shape[1] != len(jids) + 1:
            raise ValueError(
                f"kinematic_table must be (K, 1 + {len(jids)}) rows of [fraction, joints...], "
                f"got shape {table.shape}"
            )
        if np.any(np.diff(table[:, 0]) <= 0) or table[0, 0] != 0.0 or table[-1, 0] != 1.0:
            raise ValueError("kinematic_table fractions must increase strictly from 0 to 1")
        self.kinematic_table = table
        pj = position_joint or mechanism_joints[0]
        self._position_col = list(mechanism_joints).index(pj)
        self._left_mask = subtree_mask(model, _body_ids(model, left_finger_bodies, "left_finger"))
        self._right_mask = subtree_mask(
            model, _body_ids(model, right_finger_bodies, "right_finger")
        )
        self.left_bodies = np.flatnonzero(self._left_mask)
        self.right_bodies = np.flatnonzero(self._right_mask)
        self.attach_body_id = int(_body_ids(model, [attach_body], "attach_body")[0])
        self.attach_body = attach_body
        self._kinematic_fraction = self.get_position()

    # ------------------------------------------------------------------ protocol
    @property
    def hand_type(self) -> str:
        """Registry key of this gripper's TSR hand template."""
        return self._hand_type

    @property
    def actuator_id(self) -> int:
        """MuJoCo id of the gripper actuator."""
        return self._actuator_id

    @property
    def ctrl_open(self) -> float:
        """Control value for fully open."""
        return self._ctrl_open

    @property
    def ctrl_closed(self) -> float:
        """Control value for fully closed."""
        return self._ctrl_closed

    @property
    def finger_body_ids(self) -> np.ndarray:
        """Body ids of both fingers (for collision filtering)."""
        return np.union1d(self.left_bodies, self.right_bodies)

    # ------------------------------------------------------------------ state
    def get_position(self) -> float:
        """Closing fraction from the mechanism's joint position: 0 open, 1 closed."""
        q = float(self.data.qpos[self.mechanism_qpos[self._position_col]])
        col = self.kinematic_table[:, 1 + self._position_col]
        frac = self.kinematic_table[:, 0]
        if col[-1] < col[0]:
            col, frac = col[::-1], frac[::-1]
        return float(np.clip(np.interp(q, col, frac), 0.0, 1.0))

    def get_speed(self) -> float:
        """Absolute velocity of the position joint (rad/s or m/s)."""
        return float(abs(self.data.qvel[self.mechanism_qvel[self._position_col]]))

    def command(self, fraction: float) -> None:
        """Set the actuator to a closing fraction in [0, 1] (physics mode)."""
        fraction = in_range(fraction, "fraction", 0.0, 1.0)
        self.data.ctrl[self._actuator_id] = self._ctrl_open + fraction * (
            self._ctrl_closed - self._ctrl_open
        )

    def commanded_fraction(self) -> float:
        """Closing fraction the actuator is currently commanded to."""
        span = self._ctrl_closed - self._ctrl_open
        return float((self.data.ctrl[self._actuator_id] - self._ctrl_open) / span)

    def kinematic_joint_positions(self, fraction: float) -> np.ndarray:
        """Mechanism joint positions at a closing fraction, interpolated from the table."""
        f = float(np.clip(fraction, 0.0, 1.0))
        t = self.kinematic_table
        return np.array([np.interp(f, t[:, 0], t[:, 1 + i]) for i in range(t.shape[1] - 1)])

    def set_kinematic_position(self, fraction: float) -> None:
        """Write the mechanism joints for ``fraction`` (kinematic mode), zero their velocity."""
        self.data.qpos[self.mechanism_qpos] = self.kinematic_joint_positions(fraction)
        self.data.qvel[self.mechanism_qvel] = 0.0
        self.command(float(np.clip(fraction, 0.0, 1.0)))
        self._kinematic_fraction = float(fraction)

    # ------------------------------------------------------------------ contacts
    def finger_contacts(self, data: mujoco.MjData | None = None) -> GripperContacts:
        """Bodies (outside the gripper) in contact with each finger, from ``data.contact``."""
        d = self.data if data is None else data
        model = self.model
        left: set[int] = set()
        right: set[int] = set()
        n = d.ncon
        if n:
            g1 = d.contact.geom1[:n]
            g2 = d.contact.geom2[:n]
            dist = d.contact.dist[:n]
            b1 = model.geom_bodyid[g1]
            b2 = model.geom_bodyid[g2]
            for i in range(n):
                if dist[i] > 1e-3:
                    continue
                a, b = int(b1[i]), int(b2[i])
                if self._left_mask[a] and not self._left_mask[b]:
                    left.add(b)
                elif self._left_mask[b] and not self._left_mask[a]:
                    left.add(a)
                if self._right_mask[a] and not self._right_mask[b]:
                    right.add(b)
                elif self._right_mask[b] and not self._right_mask[a]:
                    right.add(a)
        return GripperContacts(frozenset(left), frozenset(right))

    def held_body_ids(self, data: mujoco.MjData | None = None) -> list[int]:
        """Free-floating bodies touching both fingers (candidates for a held object)."""
        both = self.finger_contacts(data).both()
        return sorted(b for b in both if free_joint_of(self.model, b) is not None)

    def is_holding(self, object_name: str | None = None) -> bool:
        """True when both fingers touch ``object_name`` (any free body when None)."""
        held = self.held_body_ids()
        if object_name is None:
            return bool(held)
        bid = name_to_id(
            self.model, mujoco.mjtObj.mjOBJ_BODY, object_name, "body", argument="object_name"
        )
        return bid in held

    def rebind(self, model: mujoco.MjModel, data: mujoco.MjData) -> ParallelGripper:
        """A copy of this gripper acting on another (identically built) model and data."""
        if model.nbody != self.model.nbody or model.nu != self.model.nu:
            raise ValueError("model must be built identically to the gripper's own model")
        clone = copy.copy(self)
        clone.model = model
        clone.data = data
        return clone

    def __repr__(self) -> str:
        return f"{type(self).__name__}(hand_type={self._hand_type!r}, arm={self.arm_name!r})"


def stiffen_finger_contacts(
    spec: mujoco.MjSpec,
    finger_bodies: Sequence[str],
    *,
    solref: tuple[float, float] = (0.004, 1.0),
    solimp: tuple[float, float, float] = (0.95, 0.99, 0.001),
    priority: int = 1,
) -> int:
    """Make the colliding geoms of the finger bodies stiff contacts that win parameter mixing.

    MuJoCo's default contacts (solref 0.02) let a 70 N squeeze sink the pads ~6 mm into a
    can; a cylinder squeezed that deep between flat pads is pushed out sideways like wet soap
    as soon as the arm accelerates. A 4 ms time constant keeps the sink below a millimetre.
    ``priority`` makes these parameters override the object's in each contact. Returns the
    number of geoms changed.
    """
    count = 0
    for name in finger_bodies:
        for geom in spec_body(spec, name, argument="finger_bodies").geoms:
            if geom.contype or geom.conaffinity:
                geom.solref = list(solref)
                geom.solimp = [*solimp, 0.5, 2.0]
                geom.priority = priority
                count += 1
    return count
