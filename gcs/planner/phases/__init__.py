"""The phase handlers of the planner (free flight and grasp), each taking a narrow context."""
