"""Execution: running trajectories and gripper actions on a simulated or real robot.

``SimContext`` is an event loop that owns MuJoCo (kinematic or physics mode), with an
ownership registry arbitrating the arms, E-stop, grasp verification and a background loop
for interactive use. ``HardwareContext`` runs the same task code against a ``RobotDriver``.
Task code depends only on the ``ExecutionContext`` protocol in ``mj_manipulator.core``.
"""
