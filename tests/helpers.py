"""Helpers shared by several test modules (imported as ``from helpers import ...``)."""

from __future__ import annotations

import signal

import mujoco
import numpy as np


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
