"""Trajectory: time-parameterised joint motions.

``Trajectory`` holds control-rate positions, velocities and accelerations for one arm or
entity; ``retiming`` turns a collision-checked polyline into one with TOPP-RA under velocity
and acceleration limits, verifying the limits and the deviation bound at every sample.
"""
