"""The bundled Franka's wrist servo: a full-speed wrist move settles without saturating it."""

from __future__ import annotations

import numpy as np
import pytest

from mj_manipulator.arms.franka import FRANKA_WRIST_SERVO_KD
from mj_manipulator.demos.franka_setup import FRANKA_TIMESTEP, build_franka_robot


def _wrist_move(robot, wrist_kd: float | None) -> tuple[int, int, float]:
    """Turn joint 7 by 2 rad at full speed, then hold 1 s.

    Returns the ticks its 12 N m actuator spent at the force limit during and after the
    move, and the final error (deg).
    """
    model, data = robot.env.model, robot.env.data
    arm = robot.arms["franka"]
    if wrist_kd is not None:
        model.actuator_biasprm[arm.actuator_ids[4:], 2] = -wrist_kd
    actuator = arm.actuator_ids[6]
    limit = model.actuator_forcerange[actuator, 1]
    with robot.session() as ctx:
        forces: list[float] = []
        ctx.add_tick_hook(lambda _: forces.append(float(data.actuator_force[actuator])))
        q0 = arm.get_joint_positions()
        q1 = q0.copy()
        q1[6] += 2.0
        assert ctx.execute(arm.retime(np.array([q0, q1]), control_dt=ctx.control_dt))
        moving = len(forces)
        for _ in range(round(1.0 / ctx.control_dt)):
            ctx.tick()
    at_limit = np.abs(np.array(forces)) >= limit - 1e-6
    error = float(np.degrees(abs(arm.get_joint_positions()[6] - q1[6])))
    return int(at_limit[:moving].sum()), int(at_limit[moving:].sum()), error


@pytest.fixture
def franka(panda):
    return build_franka_robot(model=panda.source)


def test_the_bundled_wrist_servo_never_saturates_and_settles(franka):
    assert franka.env.model.opt.timestep == FRANKA_TIMESTEP == 0.002
    kd = -franka.env.model.actuator_biasprm[franka.arms["franka"].actuator_ids[6], 2]
    assert kd == FRANKA_WRIST_SERVO_KD
    during, after, error = _wrist_move(franka, None)
    assert (during, after) == (0, 0)
    assert error < 1e-6


def test_the_menagerie_wrist_damping_locks_into_a_limit_cycle_at_2_ms(franka):
    """Why the setup halves it: with kd 200 the clamped damping turns explicit and unstable."""
    during, after, error = _wrist_move(franka, 200.0)
    assert during > 20 and after > 100  # flips between the force limits while holding
    assert error > 0.05
