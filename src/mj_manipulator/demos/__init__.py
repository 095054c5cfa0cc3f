"""Demos: the bundled robot setups (``<robot>_setup.py``) and the built-in scenarios.

Every module here that defines a module-level ``scene`` dict is a built-in scenario
(see :mod:`mj_manipulator.scenarios`). Keep this file free of imports so listing the
scenarios stays cheap.
"""
