"""The sans-IO mission planner: the runner and the contexts its phase handlers get, the FSM, events and
commands, a tick's inputs and outputs, observations, guidance, the safety supervisor, the low-level
controller and the run's statistics. `runner.py`'s docstring says where each part is."""
