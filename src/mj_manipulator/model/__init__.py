"""Model: the one generic ``Arm`` over MuJoCo names and indices.

An Arm resolves its joints, actuators and end-effector site by name and offers forward
kinematics, Jacobians, IK through an injected solver, joint limits and the wrist F/T
reading. Its planning and retiming methods are thin delegations to the planning layer.
Robot-specific factories live in ``mj_manipulator.arms``.
"""
