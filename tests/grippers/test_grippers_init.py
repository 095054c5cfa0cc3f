"""The grippers package exports its gripper classes under the documented names."""

from __future__ import annotations


def test_gripper_classes_import_from_the_package():
    from mj_manipulator.grippers import FrankaGripper, ParallelGripper, RobotiqGripper
    from mj_manipulator.grippers.franka import FrankaGripper as FrankaFromModule
    from mj_manipulator.grippers.robotiq import RobotiqGripper as RobotiqFromModule

    assert RobotiqGripper is RobotiqFromModule and FrankaGripper is FrankaFromModule
    assert issubclass(RobotiqGripper, ParallelGripper)
    assert issubclass(FrankaGripper, ParallelGripper)
