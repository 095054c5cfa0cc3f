"""Collision: grasp-aware checking of arm configurations.

``CollisionChecker`` classifies every MuJoCo contact (arm, gripper, held object,
environment) so a grasped object counts as part of the robot; ``GraspManager`` records
which object each arm holds and where it is attached; pair bounds and the python-fcl
continuous check serve clearance queries and path certificates.
"""
