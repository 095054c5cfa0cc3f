"""Teleoperation (re-exported from :mod:`mj_manipulator.control.teleop`)."""

from mj_manipulator.control.teleop import (
    SafetyMode,
    TeleopConfig,
    TeleopController,
    TeleopFrame,
    TeleopRecording,
    TeleopState,
    load_recording,
    save_recording,
)

__all__ = [
    "SafetyMode",
    "TeleopConfig",
    "TeleopController",
    "TeleopFrame",
    "TeleopRecording",
    "TeleopState",
    "load_recording",
    "save_recording",
]
