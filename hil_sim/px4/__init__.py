"""The simulated PX4 autopilot, sans-IO: commander, flight stack, failsafes, params, streams, realism models."""
