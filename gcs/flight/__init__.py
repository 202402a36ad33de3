"""One run's IO: the asyncio app, the flight loop, its clock (lockstep or paced), a tick's inputs and
observers, the camera, the executor, preflight (its checks and its queries), the summary, the run's
options and the embedded simulator's protocols."""
