"""Control: closed-loop Cartesian motion on top of an execution context.

``CartesianController`` solves a small QP per control period (twist tracking under exact
joint position and velocity limits); the servo primitives (``servo_to_pose``,
``ft_guarded_move``, ``safe_retract``) and ``TeleopController`` (pose and twist input,
safety modes, recording) are built on it.
"""
