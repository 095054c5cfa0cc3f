"""Teleoperation: pose and twist inputs from devices, safety modes, gripper toggle, recording.

:class:`TeleopController` turns operator inputs (a target pose from a browser gizmo or
VR controller, a twist from a joystick or SpaceMouse) into one joint command per control
period through an execution context. See ``docs/teleop.md``.

- :mod:`.config`: :class:`TeleopConfig`, :class:`SafetyMode`, :class:`TeleopState`;
- :mod:`.inputs`: the thread-safe request side (inputs, gripper requests, recording);
- :mod:`.shaping`: twist rate limits, drift correction, Cartesian speed caps;
- :mod:`.controller`: :class:`TeleopController`, the control loop;
- :mod:`.recording`: :class:`TeleopFrame` and the ``.npz`` recording files.
"""

from mj_manipulator.control.teleop.config import SafetyMode, TeleopConfig, TeleopState
from mj_manipulator.control.teleop.controller import TeleopController
from mj_manipulator.control.teleop.inputs import TeleopInputs
from mj_manipulator.control.teleop.recording import (
    RECORDING_FORMAT,
    RECORDING_VERSION,
    TeleopFrame,
    TeleopRecording,
    frames_to_arrays,
    load_recording,
    save_recording,
)

__all__ = [
    "RECORDING_FORMAT",
    "RECORDING_VERSION",
    "SafetyMode",
    "TeleopConfig",
    "TeleopController",
    "TeleopFrame",
    "TeleopInputs",
    "TeleopRecording",
    "TeleopState",
    "frames_to_arrays",
    "load_recording",
    "save_recording",
]
