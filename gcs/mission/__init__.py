"""Missions: the typed YAML format, the planner FSM and the sans-IO mission runner."""

from gcs.mission.errors import MissionAbort, MissionError, MissionFileError, MissionStateError
from gcs.mission.schema import Mission, load_mission, parse_mission

__all__ = [
    "Mission", "MissionAbort", "MissionError", "MissionFileError", "MissionStateError",
    "load_mission", "parse_mission",
]
