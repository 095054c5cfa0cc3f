"""World: the simulated scene a robot acts in.

``Environment`` owns the MjModel and MjData, pools of catalog objects that are activated and
hidden without recompiling, snapshots and forks. The object catalog (cans, boxes, totes)
builds every object from primitive geoms, and the model sources say where robot models
come from (the MuJoCo Menagerie).
"""
