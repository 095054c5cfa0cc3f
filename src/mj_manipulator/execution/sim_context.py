"""SimContext: one event loop that owns MuJoCo and runs trajectories, grippers and teleop.

Everything that mutates the simulation happens inside :meth:`SimContext.tick`, on the thread
that runs the loop. Work is expressed as *tasks*: generators that set joint targets and
``yield`` once per control period. Headless scripts drive the loop inline (``execute`` ticks
until its task finishes); the interactive console starts a background loop thread so the
simulation keeps running between commands, and calls from other threads are submitted to it.
``SimContext`` composes the collaborators of the neighbouring modules: ``commanded``,
``scheduler``, ``loop_thread``, ``estop``, ``viewer``, ``world_state``, ``trajectory_execution``.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.execution import world_state
from mj_manipulator.execution.arm_controller import SimArmController
from mj_manipulator.execution.commanded import (
    Commanded,
    JointCommands,
    by_name,
    commanded_joints,
    first_grasp_manager,
)
from mj_manipulator.execution.direct_commands import DirectCommands
from mj_manipulator.execution.estop import EStop, Fault
from mj_manipulator.execution.grasp_verifier import GraspState, GraspVerifier, verifier_for_arm
from mj_manipulator.execution.loop_thread import LoopThread
from mj_manipulator.execution.ownership import OwnerLevel, OwnershipRegistry
from mj_manipulator.execution.safe_stop import SafeStop, hold_joints
from mj_manipulator.execution.scheduler import TaskScheduler
from mj_manipulator.execution.sim_config import SimContextConfig
from mj_manipulator.execution.task_wait import wait_for_task
from mj_manipulator.execution.tasks import TaskGenerator, TaskHandle
from mj_manipulator.execution.tick_hooks import TickHooks
from mj_manipulator.execution.tick_stats import TickStats
from mj_manipulator.execution.trajectory_execution import TrajectoryExecution
from mj_manipulator.execution.viewer import close_viewer, open_passive_viewer

__all__ = [
    "ExecutionResult",
    "ExecutionStatus",
    "Fault",
    "SimContext",
    "SimContextConfig",
    "TaskGenerator",
    "TaskHandle",
]

logger = logging.getLogger(__name__)

#: Longest stretch ``advance`` and ``settle_objects`` simulate in one call (s).
MAX_ADVANCE_SECONDS = 3600.0


class SimContext:
    """Execution context over a simulated robot, in kinematic or physics mode.

    Use as a context manager::

        with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
            ctx.execute(arm.retime(path))
            ctx.arm("franka").grasp("can_0")
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        arms: Mapping[str, Any] | Iterable[Any],
        *,
        physics: bool = True,
        viewer: str | None = None,
        entities: Mapping[str, Any] | None = None,
        control_dt: float = 0.008,
        realtime: bool = False,
        grasp_manager: Any | None = None,
        config: SimContextConfig | None = None,
    ) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise TypeError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
        if not isinstance(data, mujoco.MjData):
            raise TypeError(f"data must be a mujoco.MjData, got {type(data).__name__}")
        if viewer not in (None, "none", "mujoco"):
            raise ValueError(f"viewer must be None, 'none' or 'mujoco', got {viewer!r}")
        self.model = model
        self.data = data
        self.config = config or SimContextConfig(control_dt=control_dt, realtime=realtime)
        self.physics = bool(physics)
        self._viewer_kind = None if viewer in (None, "none") else viewer
        self._viewer: Any | None = None
        self.arms: dict[str, Any] = by_name(arms, "arms")
        self.entities: dict[str, Any] = by_name(entities or {}, "entities")
        clash = set(self.arms) & set(self.entities)
        if clash:
            raise ValueError(f"arms and entities share names: {sorted(clash)}")
        self.grasp_manager = grasp_manager or first_grasp_manager(
            itertools.chain(self.arms.values(), self.entities.values())
        )
        self.ownership = OwnershipRegistry([*self.arms, *self.entities])
        self._commanded = JointCommands(data)
        for name, item in itertools.chain(self.arms.items(), self.entities.items()):
            self._commanded.add(self._make_commanded(name, item))
        self._substeps = world_state.substeps_per_tick(model, self.config.control_dt)
        self._estop = EStop()
        self._loop = LoopThread()
        self._scheduler = TaskScheduler(
            self.ownership,
            self._estop,
            lambda names: hold_joints(self._commanded, self._estop, names),
        )
        self._safe_stop = SafeStop(
            self._estop,
            self._scheduler,
            self._commanded,
            self.ownership,
            self._loop,
            self._commanded.apply,
        )
        self._loop.on_error = lambda exc: self.latch_fault(
            Fault("tick", f"{type(exc).__name__}: {exc}", self.time)
        )
        self._trajectories = TrajectoryExecution(self, self._commanded)
        self._direct = DirectCommands(
            self._commanded, self._estop, self._loop, lambda: self.config.joint_limit_tolerance
        )
        self._tick_hooks = TickHooks()
        self._world = world_state.WorldResets(model, data, self._loop.call, self._commanded.hold)
        self._arm_handles: dict[str, Any] = {}
        self.tick_stats = TickStats()
        self.tick_count = 0
        self._entered = False
        self.events: list[dict[str, Any]] = []
        self.verifiers: dict[str, GraspVerifier] = {}
        for name, arm in self.arms.items():
            self._setup_arm(name, arm)

    def _setup_arm(self, name: str, arm: Any) -> None:
        if hasattr(arm, "set_ft_unavailable"):
            arm.set_ft_unavailable(
                None
                if self.physics
                else "F/T readings are unavailable in kinematic mode "
                "(no forces are simulated); use physics=True"
            )
        verifier = verifier_for_arm(arm, ft_available=self.physics)
        if verifier is not None:
            verifier.on_lost(lambda v, n=name: self._on_grasp_lost(n, v))
            self.verifiers[name] = verifier

    def _on_grasp_lost(self, name: str, verifier: GraspVerifier) -> None:
        self.events.append(
            {"time": self.time, "arm": name, "event": "grasp_lost", "message": verifier.lost_reason}
        )
        self.abort(name, f"grasp lost: {verifier.lost_reason}")

    # ------------------------------------------------------------------ setup
    def _make_commanded(self, name: str, item: Any) -> Commanded:
        """The commanded joints of one arm or entity (a hardware context swaps the executor)."""
        return commanded_joints(
            self.model,
            self.data,
            name,
            item,
            physics=self.physics,
            velocity_feedforward=self.config.velocity_feedforward,
            lookahead=self.config.servo_lookahead,
        )

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> SimContext:
        mujoco.mj_forward(self.model, self.data)
        self._world.capture()
        self.hold()
        if self._viewer_kind == "mujoco":
            self._viewer = open_passive_viewer(self.model, self.data)
        self._entered = True
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_background()
        self._scheduler.abandon_all(ExecutionResult(ExecutionStatus.ABORTED, "context closed"))
        if self._viewer is not None:
            close_viewer(self._viewer)
            self._viewer = None
        self._entered = False

    @property
    def control_dt(self) -> float:
        """Control period in seconds (125 Hz by default)."""
        return self.config.control_dt

    @property
    def time(self) -> float:
        """Simulated time in seconds."""
        return float(self.data.time)

    @property
    def can_settle_objects(self) -> bool:
        """True when released objects can be settled by simulated physics."""
        return True

    @property
    def is_estopped(self) -> bool:
        """True while the E-stop is engaged (a latched fault engages it too)."""
        return self._estop.engaged

    @property
    def fault(self) -> Fault | None:
        """The latched fault (hardware or loop), or None; cleared by :meth:`clear_fault`."""
        return self._estop.fault

    # ------------------------------------------------------------------ state
    def reset_state(self) -> None:
        """Restore the state captured when the context was entered."""
        self._world.reset()

    def reset_to_keyframe(self, name: str) -> None:
        """Reset the whole simulation to a named keyframe and hold there."""
        self._world.reset_to_keyframe(name)

    def settle_objects(self, seconds: float) -> None:
        """Let free objects fall and settle under physics while every other joint stays pinned.

        Kinematic mode uses this after a release, so a dropped object lands where physics
        puts it (inside the tote, on the table) instead of hanging in the air.
        """
        self._world.settle(seconds, self._held_objects)

    def _held_objects(self) -> Iterable[str]:
        if self.grasp_manager is None:
            return ()
        return getattr(self.grasp_manager, "grasped_objects", ()) or ()

    # ------------------------------------------------------------------ commands
    def hold(self) -> None:
        """Hold every arm and entity where it is now; gripper commands are left unchanged.

        While a fault says the readings are stale, they hold at their last command instead.
        """
        self._loop.call(lambda: hold_joints(self._commanded, self._estop))

    def set_target(self, name: str, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set the joint target of one arm/entity (any thread; tasks call it every tick).

        ``q`` must be a finite vector inside the joint limits, ``qd`` (default: at rest) a
        finite vector; raises ValueError/TypeError naming the argument, and
        ``CommandRefusedError`` while the E-stop is engaged or a fault is latched.
        """
        self._direct.set(name, q, qd, f"set_target({name!r})")

    def get_target(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Current (position, velocity) target of one arm/entity."""
        cmd = self._commanded[name]
        return cmd.target_q.copy(), cmd.target_qd.copy()

    def add_tick_hook(self, hook: Callable[[SimContext], None]) -> None:
        """Run ``hook(ctx)`` at the end of every tick (verifiers, recorders)."""
        self._tick_hooks.add(hook)

    def remove_tick_hook(self, hook: Callable[[SimContext], None]) -> None:
        """Stop calling a hook registered with :meth:`add_tick_hook`."""
        self._tick_hooks.remove(hook)

    def add_trajectory_listener(self, listener: Callable[[str, Any], None]) -> None:
        """Call ``listener(name, trajectory)`` as each trajectory ``execute`` runs is about
        to start on arm/entity ``name`` (in the thread that called ``execute``); for viewers
        that preview the path. A listener that raises is logged and ignored."""
        self._trajectories.add_listener(listener)

    def remove_trajectory_listener(self, listener: Callable[[str, Any], None]) -> None:
        """Stop calling a listener registered with :meth:`add_trajectory_listener`."""
        self._trajectories.remove_listener(listener)

    # ------------------------------------------------------------------ the loop
    def tick(self) -> None:
        """Advance one control period: run tasks, command every joint, step the world.

        While the E-stop is engaged, tasks end and every joint holds (see ``SafeStop``).
        """
        with self._loop.tick_lock:
            start = time.perf_counter()
            self._loop.ticking = True
            try:
                self._loop.drain()
                self._safe_stop.enforce()
                self._scheduler.advance()
                self._safe_stop.enforce()  # engaged meanwhile: the hold wins over new targets
                self._commanded.apply()
                self._advance_world()
                for verifier in self.verifiers.values():
                    if verifier.state is GraspState.HOLDING:
                        verifier.tick()
                self._tick_hooks.run(self)
                if self._viewer is not None:
                    self._viewer.sync()
            finally:
                self._loop.ticking = False
            self.tick_count += 1
            self.tick_stats.add(time.perf_counter() - start)

    def _advance_world(self) -> None:
        """Move the world forward one control period (physics steps or kinematic update)."""
        if self.physics:
            for _ in range(self._substeps):
                mujoco.mj_step(self.model, self.data)
        else:
            self._kinematic_update()
            self.data.time += self.config.control_dt

    def _kinematic_update(self) -> None:
        if self.grasp_manager is not None:
            mujoco.mj_kinematics(self.model, self.data)
            self.grasp_manager.update_attached_poses(self.data)
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ threads
    @property
    def background_running(self) -> bool:
        """True while a background loop thread is ticking the simulation."""
        return self._loop.running

    def start_background(self, realtime: bool = True) -> None:
        """Start a thread that ticks the loop continuously (paced to wall time if ``realtime``)."""
        self._loop.start(self.tick, lambda: self.config.control_dt, realtime)

    def paused(self) -> contextlib.AbstractContextManager[None]:
        """Run a block on the calling thread as if it owned the loop (background loop paused).

        Long operations issued from another thread (a console command that plans, reads the
        state and executes) use this so they never read a state the loop is writing; the loop
        resumes afterwards. E-stop still works from any thread.
        """
        return self._loop.paused()

    def stop_background(self) -> None:
        """Stop the background loop thread, if any."""
        self._loop.stop()

    # ------------------------------------------------------------------ tasks
    def submit(
        self,
        generator: TaskGenerator,
        names: Iterable[str],
        *,
        level: OwnerLevel = OwnerLevel.TRAJECTORY,
        label: str = "task",
    ) -> TaskHandle:
        """Queue a task generator that commands ``names``; returns its handle immediately."""
        names = tuple(names)
        self._commanded.check(names)
        handle = TaskHandle(label)
        self._loop.post(lambda: self._scheduler.start(handle, generator, names, level))
        return handle

    def run(self, handle: TaskHandle, timeout: float | None = None) -> ExecutionResult:
        """Wait for a task: tick inline when no background loop runs, else wait on it.

        After ``timeout`` seconds the task ends ``ABORTED``. If the caller is interrupted
        (Ctrl-C, an exception in a tick hook), the task is cancelled and its arms released
        before the exception propagates.
        """
        return wait_for_task(
            handle,
            loop=self._loop,
            scheduler=self._scheduler,
            tick=self.tick,
            config=self.config,
            timeout=timeout,
        )

    def abort(self, name: str, message: str = "aborted") -> None:
        """Abort every task commanding ``name`` (thread-safe)."""
        self._scheduler.cancel_commanding(name, ExecutionStatus.ABORTED, message)

    # ------------------------------------------------------------------ E-stop
    def estop(self, reason: str = "E-stop") -> None:
        """Stop everything now (any thread): end all tasks, hold every joint, refuse commands.

        Every arm and entity holds at its measured position with zero velocity and its
        ownership is released. Direct commands raise ``CommandRefusedError`` and tasks are
        ``REFUSED`` until :meth:`clear_estop`.
        """
        self._safe_stop.engage(str(reason))

    def latch_fault(self, fault: Fault) -> None:
        """Latch a fault: E-stop for it and keep refusing motion until :meth:`clear_fault`."""
        self._safe_stop.latch(fault)

    def clear_estop(self) -> None:
        """Release the E-stop so commands are accepted again (refused while a fault is latched)."""
        self._estop.clear()

    def clear_fault(self) -> None:
        """Forget the latched fault and release the E-stop it engaged.

        A hardware context first checks that the driver reads well again and raises
        RuntimeError (the fault stays latched) while it does not.
        """
        self._loop.call(self._clear_fault)

    def _clear_fault(self) -> None:
        self._estop.clear_fault()

    # ------------------------------------------------------------------ public API
    def execute(
        self, item: Any, *, arm: str | None = None, timeout: float | None = None
    ) -> ExecutionResult:
        """Run a Trajectory, a list of them, or a plan result (base trajectories first).

        A successful planning result (``success`` and an (N, dof) ``path``, e.g. a
        ``PlanningResult``) is retimed with its arm's limits and collision checker first:
        the only arm, the only one with the path's dof, or ``arm``. A failed one returns
        ``FAILED`` with the planner's message and moves nothing.
        """
        return self._trajectories.execute(item, arm=arm, timeout=timeout)

    def step(self, targets: Mapping[str, np.ndarray] | None = None) -> None:
        """Advance one control period, holding or commanding joint-position targets.

        Every target is validated (see :meth:`set_target`) before any is applied; with
        targets, ``CommandRefusedError`` is raised while the E-stop is engaged.
        """
        if targets is not None and not isinstance(targets, Mapping):
            raise TypeError(f"targets must map arm names to joint positions, got {targets!r}")
        self._direct.set_many({n: (q, None) for n, q in (targets or {}).items()}, "step(targets)")
        if not self.background_running:
            self.tick()

    def step_cartesian(self, arm_name: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Advance one control period commanding position ``q`` and velocity ``qd`` for one arm.

        Validated like :meth:`set_target`; ``CommandRefusedError`` while E-stopped.
        """
        self._direct.set(arm_name, q, qd, "step_cartesian")
        if not self.background_running:
            self.tick()

    def sync(self) -> None:
        """Recompute derived quantities and attached-object poses from the current state."""

        def _sync() -> None:
            mujoco.mj_forward(self.model, self.data)
            if self.grasp_manager is not None and not self.physics:
                self.grasp_manager.update_attached_poses(self.data)
                mujoco.mj_forward(self.model, self.data)

        self._loop.call(_sync)

    def advance(self, seconds: float) -> None:
        """Let the simulation run for ``seconds`` (at most an hour) holding the current targets."""
        seconds = check.non_negative(seconds, "seconds")
        if seconds > MAX_ADVANCE_SECONDS:
            raise ValueError(f"seconds must be <= {MAX_ADVANCE_SECONDS}, got {seconds}")
        n = round(seconds / self.config.control_dt)
        if self._loop.is_remote():
            time.sleep(seconds)
            return
        for _ in range(n):
            self.tick()

    def arm(self, name: str) -> Any:
        """Per-arm controller (grasp/release) for ``name``."""
        if not isinstance(name, str) or name not in self.arms:
            raise ValueError(f"unknown arm {name!r}; arms: {sorted(self.arms)}")
        handle = self._arm_handles.get(name)
        if handle is None:
            handle = SimArmController(self, name)
            self._arm_handles[name] = handle
        return handle

    def tick_cost_percentiles(self) -> dict[str, float]:
        """Median and p95 wall time of one tick, in seconds."""
        return self.tick_stats.percentiles()
