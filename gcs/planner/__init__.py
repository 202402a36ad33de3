"""The sans-IO mission planner: the runner and its context, the FSM, events, observations, guidance,
the supervisor and the low-level controller."""
