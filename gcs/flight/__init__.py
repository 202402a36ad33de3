"""One run's IO: the asyncio app, the flight loop, the lockstep clock, the camera feed, the executor,
preflight, the summary and the embedded simulator's protocols."""
