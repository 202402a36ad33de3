"""The simulated PX4 autopilot, sans-IO: commander and navigator, flight stack, failsafes, params, streams, realism models.

``vehicle.px4_simulation`` injects PX4's flight stack into the physics; ``autopilot.Autopilot`` is the MAVLink face.
"""
