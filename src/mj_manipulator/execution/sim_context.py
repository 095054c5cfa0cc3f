"""SimContext: one event loop that owns MuJoCo and runs trajectories, grippers and teleop.

Everything that mutates the simulation happens inside :meth:`SimContext.tick`, on the thread
that runs the loop. Work is expressed as *tasks*: generators that set joint targets and
``yield`` once per control period. Headless scripts drive the loop inline (``execute`` ticks
until its task finishes); the interactive console starts a background loop thread so the
simulation keeps running between commands, and calls from other threads are submitted to it.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import os
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core.free_joints import free_qpos_adr
from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.execution.executor import KinematicExecutor, PhysicsExecutor
from mj_manipulator.execution.grasp_verifier import GraspState, GraspVerifier
from mj_manipulator.execution.ownership import OwnerLevel, OwnershipRegistry
from mj_manipulator.execution.tasks import TaskGenerator, TaskHandle

logger = logging.getLogger(__name__)


@dataclass
class _Task:
    handle: TaskHandle
    names: tuple[str, ...]
    level: OwnerLevel
    generator: TaskGenerator
    ticks: int = 0


@dataclass
class _Commanded:
    """One arm or entity the loop commands every tick."""

    name: str
    qpos_indices: np.ndarray
    qvel_indices: np.ndarray
    actuator_ids: np.ndarray
    executor: KinematicExecutor | PhysicsExecutor
    target_q: np.ndarray
    target_qd: np.ndarray
    source: Any = None


@dataclass
class SimContextConfig:
    """Tunable parameters of the simulation loop."""

    control_dt: float = 0.008
    realtime: bool = False
    velocity_feedforward: bool = True
    #: Extra velocity lead of the physics servo targets (s). ``control_dt / 2`` aims each held
    #: command at the middle of its period and halves the tracking RMS (0.10 -> 0.04 deg on
    #: the Franka), but makes a ramped Cartesian speed overshoot by ~5 % instead of ~3 %.
    servo_lookahead: float = 0.0

    def __post_init__(self) -> None:
        if not self.control_dt > 0:
            raise ValueError(f"control_dt must be > 0, got {self.control_dt}")


@dataclass
class _TickStats:
    durations: list[float] = field(default_factory=list)
    max_samples: int = 20000

    def add(self, seconds: float) -> None:
        if len(self.durations) >= self.max_samples:
            del self.durations[: self.max_samples // 2]
        self.durations.append(seconds)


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
        self._viewer = None
        self.arms: dict[str, Any] = self._as_named(arms, "arms")
        self.entities: dict[str, Any] = self._as_named(entities or {}, "entities")
        clash = set(self.arms) & set(self.entities)
        if clash:
            raise ValueError(f"arms and entities share names: {sorted(clash)}")
        self.grasp_manager = grasp_manager or self._find_grasp_manager()
        self.ownership = OwnershipRegistry([*self.arms, *self.entities])
        self._commanded: dict[str, _Commanded] = {}
        for name, item in itertools.chain(self.arms.items(), self.entities.items()):
            self._commanded[name] = self._make_commanded(name, item)
        steps = self.config.control_dt / model.opt.timestep
        self._substeps = max(1, round(steps))
        if abs(steps - self._substeps) > 1e-6:
            logger.warning(
                "control_dt %.4f is not a multiple of timestep %.4f; using %d substeps",
                self.config.control_dt,
                model.opt.timestep,
                self._substeps,
            )
        self._tasks: list[_Task] = []
        self._submissions: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self._tick_hooks: list[Callable[[SimContext], None]] = []
        self._estop = threading.Event()
        self._estop_reason = ""
        self._loop_thread: threading.Thread | None = None
        self._loop_stop = threading.Event()
        self._pause_request = threading.Event()
        self._pause_granted = threading.Event()
        self._pause_lock = threading.Lock()
        self._tick_lock = threading.RLock()
        self._loop_owner: int | None = None
        self._initial_state: np.ndarray | None = None
        self._arm_handles: dict[str, Any] = {}
        self.tick_stats = _TickStats()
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
        gripper = getattr(arm, "gripper", None)
        if gripper is None or not hasattr(gripper, "finger_contacts"):
            return
        verifier = GraspVerifier(gripper, arm=arm)
        verifier.ft_available = self.physics
        verifier.on_lost(lambda v, n=name: self._on_grasp_lost(n, v))
        self.verifiers[name] = verifier

    def _on_grasp_lost(self, name: str, verifier: GraspVerifier) -> None:
        self.events.append(
            {"time": self.time, "arm": name, "event": "grasp_lost", "message": verifier.lost_reason}
        )
        self.abort(name, f"grasp lost: {verifier.lost_reason}")

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _as_named(items: Mapping[str, Any] | Iterable[Any], what: str) -> dict[str, Any]:
        if isinstance(items, Mapping):
            return dict(items)
        out: dict[str, Any] = {}
        for item in items:
            name = getattr(item, "name", None)
            if not isinstance(name, str):
                raise TypeError(f"{what} given as a list must have a .name; got {item!r}")
            out[name] = item
        return out

    def _find_grasp_manager(self) -> Any | None:
        for item in itertools.chain(self.arms.values(), self.entities.values()):
            gm = getattr(item, "grasp_manager", None)
            if gm is not None:
                return gm
        return None

    def _make_commanded(self, name: str, item: Any) -> _Commanded:
        try:
            qpos = np.asarray(item.joint_qpos_indices, dtype=int)
            qvel = np.asarray(item.joint_qvel_indices, dtype=int)
            acts = np.asarray(getattr(item, "actuator_ids", ()), dtype=int)
        except AttributeError as exc:
            raise TypeError(
                f"{name!r} must expose joint_qpos_indices, joint_qvel_indices and actuator_ids"
            ) from exc
        if self.physics:
            executor: KinematicExecutor | PhysicsExecutor = PhysicsExecutor(
                self.model,
                self.data,
                qpos,
                qvel,
                acts,
                velocity_feedforward=self.config.velocity_feedforward,
                lookahead=self.config.servo_lookahead,
            )
        else:
            executor = KinematicExecutor(self.model, self.data, qpos, qvel, acts)
        q = self.data.qpos[qpos].copy()
        return _Commanded(name, qpos, qvel, acts, executor, q, np.zeros_like(q), item)

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> SimContext:
        mujoco.mj_forward(self.model, self.data)
        self._initial_state = self._get_state()
        self.hold()
        if self._viewer_kind == "mujoco":
            self._open_viewer()
        self._entered = True
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_background()
        for task in list(self._tasks):
            task.handle._finish(ExecutionResult(ExecutionStatus.ABORTED, "context closed"))
        self._tasks.clear()
        if self._viewer is not None:
            try:
                self._viewer.close()
            except Exception:  # pragma: no cover - viewer teardown is best effort
                logger.debug("viewer close failed", exc_info=True)
            self._viewer = None
        self._entered = False

    def _open_viewer(self) -> None:
        if sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            # GLFW aborts the whole process without a display; stay headless instead.
            logger.warning("viewer='mujoco' needs a display (DISPLAY is unset); running headless")
            return
        try:
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.model, self.data)
        except Exception as exc:
            logger.warning("could not open the MuJoCo viewer (%s); continuing headless", exc)
            self._viewer = None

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
        """True while the E-stop is engaged."""
        return self._estop.is_set()

    # ------------------------------------------------------------------ state
    def _state_spec(self) -> int:
        return int(mujoco.mjtState.mjSTATE_INTEGRATION)

    def _get_state(self) -> np.ndarray:
        spec = self._state_spec()
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        return state

    def reset_state(self) -> None:
        """Restore the state captured when the context was entered."""
        if self._initial_state is None:
            raise RuntimeError("reset_state() needs the context to be entered first")
        state = self._initial_state

        def _reset() -> None:
            mujoco.mj_setState(self.model, self.data, state, self._state_spec())
            mujoco.mj_forward(self.model, self.data)
            self._hold_now()

        self._call_on_loop(_reset)

    def reset_to_keyframe(self, name: str) -> None:
        """Reset the whole simulation to a named keyframe and hold there."""
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, name)
        if key < 0:
            names = [self.model.key(i).name for i in range(self.model.nkey)]
            raise ValueError(f"no keyframe named {name!r}; keyframes: {names}")

        def _reset() -> None:
            mujoco.mj_resetDataKeyframe(self.model, self.data, key)
            mujoco.mj_forward(self.model, self.data)
            self._hold_now()

        self._call_on_loop(_reset)

    # ------------------------------------------------------------------ commands
    def _hold_now(self, names: Iterable[str] | None = None) -> None:
        for name in names if names is not None else self._commanded:
            cmd = self._commanded[name]
            cmd.target_q = self.data.qpos[cmd.qpos_indices].copy()
            cmd.target_qd = np.zeros_like(cmd.target_q)

    def hold(self) -> None:
        """Hold every arm and entity where it is now; gripper commands are left unchanged."""
        self._call_on_loop(self._hold_now)

    def set_target(self, name: str, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set the joint target of one arm/entity (loop thread or inside a task)."""
        cmd = self._commanded_for(name)
        cmd.target_q = np.asarray(q, dtype=float).copy()
        cmd.target_qd = np.zeros_like(cmd.target_q) if qd is None else np.asarray(qd, float).copy()

    def get_target(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Current (position, velocity) target of one arm/entity."""
        cmd = self._commanded_for(name)
        return cmd.target_q.copy(), cmd.target_qd.copy()

    def _commanded_for(self, name: str) -> _Commanded:
        try:
            return self._commanded[name]
        except KeyError:
            known = sorted(self._commanded)
            raise ValueError(f"unknown arm or entity {name!r}; known: {known}") from None

    def add_tick_hook(self, hook: Callable[[SimContext], None]) -> None:
        """Run ``hook(ctx)`` at the end of every tick (verifiers, recorders)."""
        self._tick_hooks.append(hook)

    def remove_tick_hook(self, hook: Callable[[SimContext], None]) -> None:
        """Stop calling a hook registered with :meth:`add_tick_hook`."""
        if hook in self._tick_hooks:
            self._tick_hooks.remove(hook)

    # ------------------------------------------------------------------ the loop
    def tick(self) -> None:
        """Advance one control period: run tasks, command every joint, step the world."""
        with self._tick_lock:
            start = time.perf_counter()
            self._drain_submissions()
            if self._estop.is_set():
                self._cancel_all(ExecutionStatus.ESTOPPED, self._estop_reason or "E-stop")
            self._advance_tasks()
            self._apply_commands()
            self._advance_world()
            for verifier in self.verifiers.values():
                if verifier.state is GraspState.HOLDING:
                    verifier.tick()
            for hook in list(self._tick_hooks):
                try:
                    hook(self)
                except Exception:
                    logger.exception("tick hook %r failed; removing it", hook)
                    self._tick_hooks.remove(hook)
            if self._viewer is not None:
                self._viewer.sync()
            self.tick_count += 1
            self.tick_stats.add(time.perf_counter() - start)

    def _apply_commands(self) -> None:
        """Send every arm's and entity's current target to its executor."""
        for cmd in self._commanded.values():
            cmd.executor.apply(cmd.target_q, cmd.target_qd)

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

    def _drain_submissions(self) -> None:
        while True:
            try:
                fn = self._submissions.get_nowait()
            except queue.Empty:
                return
            fn()

    def _advance_tasks(self) -> None:
        for task in list(self._tasks):
            reason = task.handle._cancel_reason
            if reason is not None:
                self._finish_task(task, ExecutionResult(reason[0], reason[1], task.ticks))
                continue
            try:
                next(task.generator)
                task.ticks += 1
            except StopIteration as stop:
                task.ticks += 1
                value = stop.value
                result = (
                    value
                    if isinstance(value, ExecutionResult)
                    else ExecutionResult(ExecutionStatus.SUCCEEDED, "", task.ticks, value)
                )
                result.ticks = task.ticks
                self._finish_task(task, result)
            except Exception as exc:
                logger.exception("task %s failed", task.handle.name)
                self._finish_task(
                    task, ExecutionResult(ExecutionStatus.FAILED, f"{type(exc).__name__}: {exc}")
                )

    def _finish_task(self, task: _Task, result: ExecutionResult) -> None:
        if task in self._tasks:
            self._tasks.remove(task)
        task.generator.close()
        for name in task.names:
            self.ownership.release(name, task.handle)
        if result.status is not ExecutionStatus.SUCCEEDED:
            self._hold_now(task.names)
        task.handle._finish(result)

    def _cancel_all(self, status: ExecutionStatus, message: str) -> None:
        for task in list(self._tasks):
            self._finish_task(task, ExecutionResult(status, message, task.ticks))

    # ------------------------------------------------------------------ threads
    def _on_loop_thread(self) -> bool:
        return self._loop_owner == threading.get_ident()

    @property
    def background_running(self) -> bool:
        """True while a background loop thread is ticking the simulation."""
        return self._loop_thread is not None and self._loop_thread.is_alive()

    def _call_on_loop(self, fn: Callable[[], Any]) -> Any:
        """Run ``fn`` on the loop thread (now, when we are it or no loop runs)."""
        if not self.background_running or self._on_loop_thread():
            with self._tick_lock:
                return fn()
        box: dict[str, Any] = {}
        done = threading.Event()

        def _run() -> None:
            try:
                box["value"] = fn()
            except BaseException as exc:
                box["error"] = exc
            finally:
                done.set()

        self._submissions.put(_run)
        done.wait()
        if "error" in box:
            raise box["error"]
        return box.get("value")

    def start_background(self, realtime: bool = True) -> None:
        """Start a thread that ticks the loop continuously (paced to wall time if ``realtime``)."""
        if self.background_running:
            return
        self._loop_stop.clear()

        def _run() -> None:
            self._loop_owner = threading.get_ident()
            next_time = time.perf_counter()
            while not self._loop_stop.is_set():
                if self._pause_request.is_set():
                    self._pause_granted.set()
                    while self._pause_request.is_set() and not self._loop_stop.is_set():
                        time.sleep(0.0005)
                    next_time = time.perf_counter()
                    continue
                self.tick()
                if realtime:
                    next_time += self.config.control_dt
                    delay = next_time - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                    else:
                        next_time = time.perf_counter()
            self._loop_owner = None

        self._loop_thread = threading.Thread(target=_run, name="mj-sim-loop", daemon=True)
        self._loop_thread.start()

    @contextlib.contextmanager
    def paused(self) -> Iterator[None]:
        """Run a block on the calling thread as if it owned the loop (background loop paused).

        Long operations issued from another thread (a console command that plans, reads the
        state and executes) use this so they never read a state the loop is writing; the loop
        resumes afterwards. E-stop still works from any thread.
        """
        if not self.background_running or self._on_loop_thread():
            yield
            return
        with self._pause_lock:
            self._pause_request.set()
            self._pause_granted.wait()
            owner = self._loop_owner
            self._loop_owner = threading.get_ident()
            try:
                yield
            finally:
                self._loop_owner = owner
                self._pause_granted.clear()
                self._pause_request.clear()

    def stop_background(self) -> None:
        """Stop the background loop thread, if any."""
        if self._loop_thread is not None:
            self._loop_stop.set()
            self._loop_thread.join(timeout=5.0)
            self._loop_thread = None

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
        for n in names:
            self._commanded_for(n)
        handle = TaskHandle(label)

        def _start() -> None:
            if self._estop.is_set():
                generator.close()
                handle._finish(
                    ExecutionResult(ExecutionStatus.REFUSED, "E-stop engaged; call clear_estop()")
                )
                return
            acquired = []
            for n in names:
                ok = self.ownership.acquire(
                    n,
                    level,
                    handle,
                    on_preempt=lambda n=n: self._preempt(n),
                )
                if not ok:
                    for m in acquired:
                        self.ownership.release(m, handle)
                    generator.close()
                    owner = self.ownership.owner(n)
                    handle._finish(
                        ExecutionResult(
                            ExecutionStatus.REFUSED,
                            f"{n!r} is owned at level {owner.level.name if owner else '?'}",
                        )
                    )
                    return
                acquired.append(n)
            self._tasks.append(_Task(handle, names, level, generator))

        if self.background_running and not self._on_loop_thread():
            self._submissions.put(_start)
        else:
            with self._tick_lock:
                _start()
        return handle

    def _preempt(self, name: str) -> None:
        for task in list(self._tasks):
            if name in task.names:
                task.handle.cancel(ExecutionStatus.PREEMPTED, f"{name!r} taken by a higher owner")

    def run(self, handle: TaskHandle, timeout: float | None = None) -> ExecutionResult:
        """Wait for a task: tick inline when no background loop runs, else block on it."""
        if self.background_running and not self._on_loop_thread():
            return handle.wait(timeout)
        deadline = None if timeout is None else time.perf_counter() + timeout
        next_time = time.perf_counter()
        while not handle.done:
            self.tick()
            if self.config.realtime:
                next_time += self.config.control_dt
                delay = next_time - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            if deadline is not None and time.perf_counter() > deadline:
                handle.cancel(ExecutionStatus.ABORTED, "timed out waiting for the task")
        return handle.wait(0)

    def abort(self, name: str, message: str = "aborted") -> None:
        """Abort every task commanding ``name`` (thread-safe)."""
        for task in list(self._tasks):
            if name in task.names:
                task.handle.cancel(ExecutionStatus.ABORTED, message)

    # ------------------------------------------------------------------ E-stop
    def estop(self, reason: str = "E-stop") -> None:
        """Stop everything now: abort all tasks and hold position (thread-safe)."""
        self._estop_reason = reason
        self._estop.set()
        for task in list(self._tasks):
            task.handle.cancel(ExecutionStatus.ESTOPPED, reason)
        logger.warning("E-stop engaged: %s", reason)

    def clear_estop(self) -> None:
        """Release the E-stop so new tasks are accepted again."""
        self._estop.clear()
        self._estop_reason = ""

    # ------------------------------------------------------------------ public API
    def execute(self, item: Any, *, timeout: float | None = None) -> ExecutionResult:
        """Run a Trajectory, a list of them, or a plan result (base trajectories first)."""
        trajectories = self._trajectories_of(item)
        if not trajectories:
            return ExecutionResult(ExecutionStatus.FAILED, "nothing to execute")
        last = ExecutionResult(ExecutionStatus.SUCCEEDED)
        for traj in trajectories:
            name = self._trajectory_target(traj)
            handle = self.submit(
                self._trajectory_task(name, traj), [name], label=f"trajectory:{name}"
            )
            last = self.run(handle, timeout)
            if not last.success:
                return last
        return last

    def _trajectories_of(self, item: Any) -> list[Any]:
        if item is None:
            return []
        if hasattr(item, "positions") and hasattr(item, "timestamps"):
            return [item]
        if isinstance(item, (list, tuple)):
            out = []
            for sub in item:
                out.extend(self._trajectories_of(sub))
            return out
        base = getattr(item, "base_trajectory", None)
        arm = getattr(item, "trajectory", None)
        many = getattr(item, "trajectories", None)
        out = self._trajectories_of(base) + self._trajectories_of(arm)
        if many is not None:
            out += self._trajectories_of(list(many))
        if not out and getattr(item, "success", True) is False:
            return []
        if not out:
            raise TypeError(f"cannot execute a {type(item).__name__}; expected a Trajectory")
        return out

    def _trajectory_target(self, traj: Any) -> str:
        name = getattr(traj, "entity", None)
        if name in self._commanded:
            return name
        if name is None and len(self.arms) == 1:
            return next(iter(self.arms))
        dof = np.asarray(traj.positions).shape[1]
        matches = [n for n, c in self._commanded.items() if len(c.qpos_indices) == dof]
        if name is None and len(matches) == 1:
            return matches[0]
        raise ValueError(
            f"trajectory entity {name!r} is not one of {sorted(self._commanded)}; "
            "set Trajectory.entity to the arm's name"
        )

    def _trajectory_task(self, name: str, traj: Any) -> TaskGenerator:
        positions = np.asarray(traj.positions, dtype=float)
        velocities = getattr(traj, "velocities", None)
        velocities = None if velocities is None else np.asarray(velocities, dtype=float)
        cmd = self._commanded[name]
        if positions.shape[1] != len(cmd.qpos_indices):
            raise ValueError(
                f"trajectory has {positions.shape[1]} joints, {name!r} has {len(cmd.qpos_indices)}"
            )
        for k in range(positions.shape[0]):
            if k > 0:
                yield
            last = k == positions.shape[0] - 1
            qd = None if (velocities is None or last) else velocities[k]
            self.set_target(name, positions[k], qd)
        return ExecutionResult(ExecutionStatus.SUCCEEDED, f"{len(positions)} samples")

    def step(self, targets: Mapping[str, np.ndarray] | None = None) -> None:
        """Advance one control period, holding or commanding joint-position targets."""

        def _apply() -> None:
            for name, q in (targets or {}).items():
                self.set_target(name, q)

        self._call_on_loop(_apply)
        if not self.background_running:
            self.tick()

    def step_cartesian(self, arm_name: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Advance one control period commanding position ``q`` and velocity ``qd`` for one arm."""
        self._commanded_for(arm_name)
        self._call_on_loop(lambda: self.set_target(arm_name, q, qd))
        if not self.background_running:
            self.tick()

    def sync(self) -> None:
        """Recompute derived quantities and attached-object poses from the current state."""

        def _sync() -> None:
            mujoco.mj_forward(self.model, self.data)
            if self.grasp_manager is not None and not self.physics:
                self.grasp_manager.update_attached_poses(self.data)
                mujoco.mj_forward(self.model, self.data)

        self._call_on_loop(_sync)

    def advance(self, seconds: float) -> None:
        """Let the simulation run for ``seconds`` while holding the current targets."""
        if seconds < 0:
            raise ValueError(f"seconds must be >= 0, got {seconds}")
        n = round(seconds / self.config.control_dt)
        if self.background_running and not self._on_loop_thread():
            time.sleep(seconds)
            return
        for _ in range(n):
            self.tick()

    def settle_objects(self, seconds: float) -> None:
        """Let free objects fall and settle under physics while every other joint stays pinned.

        Kinematic mode uses this after a release, so a dropped object lands where physics
        puts it (inside the tote, on the table) instead of hanging in the air.
        """
        if seconds < 0:
            raise ValueError(f"seconds must be >= 0, got {seconds}")

        def _settle() -> None:
            model, data = self.model, self.data
            qpos_pin, qvel_pin = self._pinned_indices()
            pinned_q = data.qpos[qpos_pin].copy()
            held = set()
            if self.grasp_manager is not None:
                held = set(getattr(self.grasp_manager, "grasped_objects", ()) or ())
            held_q = {}
            for obj in held:
                adr = self._free_qpos_adr(obj)
                if adr is not None:
                    held_q[adr] = data.qpos[adr : adr + 7].copy()
            n = max(1, round(seconds / model.opt.timestep))
            for _ in range(n):
                mujoco.mj_step(model, data)
                data.qpos[qpos_pin] = pinned_q
                data.qvel[qvel_pin] = 0.0
                for adr, q in held_q.items():
                    data.qpos[adr : adr + 7] = q
            mujoco.mj_forward(model, data)

        self._call_on_loop(_settle)

    def _pinned_indices(self) -> tuple[np.ndarray, np.ndarray]:
        model = self.model
        qpos, qvel = [], []
        for j in range(model.njnt):
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                continue
            qpos.append(int(model.jnt_qposadr[j]))
            qvel.append(int(model.jnt_dofadr[j]))
        return np.asarray(qpos, dtype=int), np.asarray(qvel, dtype=int)

    def _free_qpos_adr(self, body_name: str) -> int | None:
        return free_qpos_adr(self.model, body_name)

    def arm(self, name: str) -> Any:
        """Per-arm controller (grasp/release) for ``name``."""
        if name not in self.arms:
            raise ValueError(f"unknown arm {name!r}; arms: {sorted(self.arms)}")
        handle = self._arm_handles.get(name)
        if handle is None:
            from mj_manipulator.execution.arm_controller import SimArmController

            handle = SimArmController(self, name)
            self._arm_handles[name] = handle
        return handle

    def tick_cost_percentiles(self) -> dict[str, float]:
        """Median and p95 wall time of one tick, in seconds."""
        if not self.tick_stats.durations:
            return {"p50": 0.0, "p95": 0.0}
        arr = np.asarray(self.tick_stats.durations)
        return {"p50": float(np.median(arr)), "p95": float(np.percentile(arr, 95))}
