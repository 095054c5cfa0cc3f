"""Helpers shared by several test modules (imported as ``from helpers import ...``)."""

from __future__ import annotations

import functools
import signal
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.world.menagerie import menagerie_available
from mj_manipulator.world.model_source import model_spec
from mj_manipulator.world.models import builtin_model_names


@functools.cache
def menagerie_has(*names: str) -> bool:
    """Whether every named Menagerie model is available (checked once per process)."""
    return all(menagerie_available(name) for name in names)


#: Sources every robot test runs on here: built-in always, the Menagerie when it is available.
MODEL_SOURCES = ("builtin", "menagerie") if menagerie_has(*builtin_model_names()) else ("builtin",)


@dataclass(frozen=True)
class RobotModel:
    """One robot model (a Menagerie folder name) from one source, as the tests load it."""

    name: str
    source: str  # "builtin" or "menagerie"

    @property
    def is_builtin(self) -> bool:
        """True for the built-in model."""
        return self.source == "builtin"

    def spec(self, entry: str | None = None) -> mujoco.MjSpec:
        """A fresh spec of an entry point: the scene by default, or e.g. ``"panda"``."""
        return model_spec(self.name, self.source, entry=entry)

    def model(self, entry: str | None = None) -> mujoco.MjModel:
        """The compiled entry point, shared by every caller: read it, never change it."""
        return _compiled(self.name, self.source, entry)

    def env(self, entry: str | None = None):
        """A fresh Environment of the entry point (the scene by default)."""
        from mj_manipulator.world.environment import Environment

        return Environment(self.spec(entry))


@functools.cache
def _compiled(name: str, source: str, entry: str | None) -> mujoco.MjModel:
    return model_spec(name, source, entry=entry).compile()


def reach(env, site_pos, q0=None) -> np.ndarray:
    """Panda configuration putting ``grasp_site`` at ``site_pos``, hand pointing down (DLS IK)."""
    model = env.model
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = env.data.qpos
    site = model.site("grasp_site").id
    R_goal = np.diag([1.0, -1.0, -1.0])
    q = env.data.qpos[:7].copy() if q0 is None else np.array(q0, dtype=float)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(200):
        scratch.qpos[:7] = q
        mujoco.mj_kinematics(model, scratch)
        mujoco.mj_comPos(model, scratch)
        R_err = R_goal @ scratch.site_xmat[site].reshape(3, 3).T
        rot_err = 0.5 * np.array(
            [R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]]
        )
        err = np.concatenate([np.asarray(site_pos) - scratch.site_xpos[site], rot_err])
        if np.linalg.norm(err) < 1e-10:
            break
        mujoco.mj_jacSite(model, scratch, jacp, jacr, site)
        J = np.vstack([jacp[:, :7], jacr[:, :7]])
        q = q + J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(6), err)
        q = np.clip(q, model.jnt_range[:7, 0], model.jnt_range[:7, 1])
    assert np.linalg.norm(err) < 1e-8, "test IK did not converge"
    return q


def default_sigint() -> None:
    """Give a child process the default Ctrl-C handling (pass as ``preexec_fn``).

    A shell starts background jobs with SIGINT ignored; a child would inherit that, and
    Python would then install no KeyboardInterrupt handler, so a test's SIGINT would vanish.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
