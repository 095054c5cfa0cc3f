"""The status panel's text: E-stop, teleop state and limiting factor, owners, holdings,
the last primitive's result."""

import numpy as np

from mj_manipulator.apps.web.status import (
    holding_text,
    joint_limit_factor,
    limiting_factor,
    owner_text,
    result_line,
    status_markdown,
)
from mj_manipulator.control.teleop import SafetyMode, TeleopState
from mj_manipulator.execution.ownership import OwnerLevel, OwnershipRegistry
from mj_manipulator.skills.primitive_types import PrimitiveResult


class Named:
    def __init__(self, name):
        self.name = name


class Verifier:
    def __init__(self, state, object_name=None):
        import enum

        self.state = enum.Enum("S", [state])[state]
        self.object_name = object_name
        self.lost_reason = ""


class Manager:
    def __init__(self, held):
        self.held = held

    def get_grasped_by(self, name):
        return self.held


class Ctx:
    def __init__(self):
        self.arms = {"left": None}
        self.ownership = OwnershipRegistry(["left"])
        self.verifiers = {"left": Verifier("HOLDING", "can_0")}
        self.grasp_manager = Manager(["can_0"])
        self.is_estopped = False


class Robot:
    last_result = None


class Arm:
    config = type("C", (), {"joint_names": ["j1", "j2"]})()

    def get_joint_limits(self):
        return np.array([-1.0, -1.0]), np.array([1.0, 1.0])


def test_owner_and_holding():
    ctx = Ctx()
    assert owner_text(ctx, "left") == "idle"
    ctx.ownership.acquire("left", OwnerLevel.TRAJECTORY, Named("trajectory:left"))
    assert owner_text(ctx, "left") == "TRAJECTORY (trajectory:left)"
    ctx.ownership.acquire("left", OwnerLevel.TELEOP, Named("left"))
    assert owner_text(ctx, "left") == "TELEOP (Named)"
    assert holding_text(ctx, "left") == "HOLDING can_0"
    ctx.grasp_manager = Manager(["box_1"])
    assert holding_text(ctx, "left") == "HOLDING can_0; attached: box_1"


def test_limiting_factor_names_the_limit():
    assert "no IK" in limiting_factor(TeleopState.UNREACHABLE, "pose", SafetyMode.ALLOW, None)
    assert limiting_factor(TeleopState.UNREACHABLE, "twist", SafetyMode.ALLOW, "joint limit: j2")
    assert "REJECT" in limiting_factor(
        TeleopState.TRACKING_COLLISION, "pose", SafetyMode.REJECT, None
    )
    assert "ALLOW" in limiting_factor(
        TeleopState.TRACKING_COLLISION, "pose", SafetyMode.ALLOW, None
    )
    assert joint_limit_factor(Arm(), np.array([0.0, 0.99])) == "joint limit: j2"
    assert joint_limit_factor(Arm(), np.array([0.0, 0.5])) is None


def test_result_line_and_whole_text():
    robot = Robot()
    assert "none yet" in result_line(robot)
    robot.last_result = PrimitiveResult(True, "pickup", object_name="can_0")
    assert result_line(robot) == "**last primitive** pickup can_0: OK"
    robot.last_result = PrimitiveResult(
        False, "place", object_name="can_0", destination="tote", reason="no placement"
    )
    assert result_line(robot) == "**last primitive** place can_0 -> tote: FAILED (no placement)"
    ctx = Ctx()
    text = status_markdown(ctx, robot=robot)
    assert "E-stop: clear" in text and "**left** owner: idle" in text
    ctx.is_estopped = True
    assert "**E-STOP ENGAGED** (browser)" in status_markdown(ctx, estop_reason="browser")
