"""World: the simulated scene a robot acts in.

``Environment`` owns the MjModel and MjData, pools of catalog objects that are activated and
hidden without recompiling, snapshots and forks. The object catalog (cans, boxes, totes)
builds every object from primitive geoms. Robot models come from two sources:
:mod:`.models` builds the bundled robots (Panda, iiwa 14, UR5e, a 2F-85-class gripper) in
code, needing no files or network, and :mod:`.menagerie` finds the MuJoCo Menagerie ones
(``MENAGERIE_ROOT``, the ``mujoco-menagerie`` cache, a bounded download);
:mod:`.model_source` chooses between them (``model="auto" | "menagerie" | "builtin"``).
"""
