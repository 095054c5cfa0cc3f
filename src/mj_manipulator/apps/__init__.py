"""Apps: the programs built from the library.

The command line (``python -m mj_manipulator``), the interactive console, and tools such as
the gripper validation sweep. Nothing in the library imports this layer.
"""
