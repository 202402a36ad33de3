"""The simulated vehicle's physics: pybullet world, airframe, membrane, UG model (1)-(3), load cell, camera."""
