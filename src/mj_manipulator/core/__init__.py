"""Core: the shared vocabulary every other layer builds on.

Pose and rotation helpers (4x4 homogeneous transforms, MuJoCo quaternion order), the
configuration dataclasses (``ArmConfig``, ``KinematicLimits``, ``PlanningDefaults``), the
typing protocols that decouple layers (``IKSolver``, ``Gripper``, ``ExecutionContext``, ...),
argument validation and small MuJoCo model helpers. Nothing here imports another layer.
"""
