"""Base class of the manipulation leaf nodes: namespaced keys, synchronous update, no raising.

Every node does its whole job inside one ``update()`` call (plan, retime, run a trajectory
to the end, close the gripper) and returns SUCCESS or FAILURE; it never returns RUNNING.
Ticking a node again simply does the job again from the current state of the world.
An exception raised while doing the job (planner, IK, retimer, a missing blackboard key)
becomes FAILURE with the exception in ``feedback_message``, so one bad tick cannot kill
the loop that ticks the tree.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import py_trees

from mj_manipulator.bt.blackboard import KEYS, validate_namespace

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.core.protocols import ExecutionContext
    from mj_manipulator.model.arm import Arm
    from mj_manipulator.skills.primitive_types import ManipulationRobot

logger = logging.getLogger(__name__)

Status = py_trees.common.Status


class NodeError(Exception):
    """Raised inside :meth:`ManipulationNode.run` to fail the node with a message."""


class ManipulationNode(py_trees.behaviour.Behaviour):
    """A synchronous leaf bound to the keys of one namespace (see the module docstring)."""

    #: Keys the node reads (``robot``, ``context`` and ``arm`` are always readable).
    reads: ClassVar[tuple[str, ...]] = ()
    #: Keys the node writes (and may also read).
    writes: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        ns: str,
        name: str | None = None,
        *,
        extra_reads: tuple[str, ...] = (),
        extra_writes: tuple[str, ...] = (),
    ) -> None:
        super().__init__(name or type(self).__name__)
        self.ns = validate_namespace(ns)
        self.blackboard = self.attach_blackboard_client(name=self.name, namespace=self.ns)
        reads = ("robot", "context", "arm", *self.reads, *extra_reads)
        writes = (*self.writes, *extra_writes)
        for k in (*reads, *writes):
            if k not in KEYS:
                raise ValueError(f"{type(self).__name__}: unknown blackboard key {k!r}")
        for k in dict.fromkeys(writes):
            self.blackboard.register_key(key=k, access=py_trees.common.Access.WRITE)
        for k in dict.fromkeys(reads):
            if k not in writes:
                self.blackboard.register_key(key=k, access=py_trees.common.Access.READ)

    # ------------------------------------------------------------------ helpers for run()
    def read(self, name: str, default: Any = ...) -> Any:
        """Value of key ``name`` of this namespace; ``default`` when unset (else NodeError)."""
        if self.blackboard.exists(name):
            return self.blackboard.get(name)
        if default is ...:
            raise NodeError(f"blackboard key {self.ns}/{name} is not set")
        return default

    def require(self, name: str) -> Any:
        """Value of key ``name``; NodeError when it is unset or None."""
        value = self.read(name, None)
        if value is None:
            raise NodeError(f"blackboard key {self.ns}/{name} is empty")
        return value

    def write(self, name: str, value: Any) -> None:
        """Set key ``name`` of this namespace."""
        self.blackboard.set(name, value, overwrite=True)

    @property
    def robot(self) -> ManipulationRobot:
        """The RobotBase of this namespace."""
        return self.require("robot")

    @property
    def ctx(self) -> ExecutionContext:
        """The execution context of this namespace."""
        return self.require("context")

    @property
    def arm_name(self) -> str:
        """Name of the arm this namespace drives."""
        return self.require("arm")

    @property
    def arm(self) -> Arm:
        """The Arm this namespace drives."""
        robot, name = self.robot, self.arm_name
        if name not in robot.arms:
            raise NodeError(f"arm {name!r} is not one of {sorted(robot.arms)}")
        return robot.arms[name]

    def config_value(self, value: float | str, what: str) -> float:
        """``value`` itself, or the robot's PrimitiveConfig field it names (read at tick time)."""
        if isinstance(value, str):
            config = self.robot.config
            if not hasattr(config, value):
                raise NodeError(f"{what}: robot config has no field {value!r}")
            value = getattr(config, value)
        return float(value)

    def configuration(self, configuration: Any) -> np.ndarray:
        """Joint goal: an array, ``"home"``, or None for the ``goal_config`` key."""
        if configuration is None:
            configuration = self.require("goal_config")
        if isinstance(configuration, str):
            if configuration != "home":
                raise NodeError(f"configuration must be an array or 'home', got {configuration!r}")
            return self.robot.home_configuration(self.arm_name)
        return self.arm.validate_configuration(configuration, "configuration")

    # ------------------------------------------------------------------ py_trees hooks
    def run(self) -> str:
        """Do the node's whole job; return a success message or raise NodeError."""
        raise NotImplementedError

    def update(self) -> py_trees.common.Status:
        """Run the job once; SUCCESS, or FAILURE with the reason in ``feedback_message``."""
        try:
            message = self.run()
        except NodeError as fail:
            self.feedback_message = str(fail)
            logger.info("%s%s failed: %s", self.ns, f"/{self.name}", fail)
            return Status.FAILURE
        except Exception as exc:
            self.feedback_message = f"{type(exc).__name__}: {exc}"
            logger.warning("%s/%s raised; reporting FAILURE", self.ns, self.name, exc_info=True)
            return Status.FAILURE
        self.feedback_message = message or ""
        return Status.SUCCESS


__all__ = ["ManipulationNode", "NodeError", "Status"]
