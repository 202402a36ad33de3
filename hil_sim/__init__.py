"""aerograsp's bundled simulator: a pybullet vehicle with a jamming gripper that looks like PX4 on the wire.

Four layers, each importing only those before it (and aerocommon / mavlink_dialect; tests/test_sim_layers.py):
``config`` (the ``sim:`` section's models) <- ``physics`` (the world, stepping an injected controller) <-
``px4`` (the autopilot, sans-IO) <- ``server`` (asyncio, links, clock, camera stream, CLI).
"""
