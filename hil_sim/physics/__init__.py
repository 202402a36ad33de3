"""The simulated vehicle's physics: pybullet world, airframe, membrane, UG model (1)-(3), load cell, wind, camera.

The simulation steps an injected controller (:class:`~hil_sim.physics.simulation.Controller`); it imports no autopilot.
"""
