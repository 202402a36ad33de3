"""The mission file: its typed YAML format (`schema.py`, with the other units' config models it composes,
`components.py`, and the `link:` section, `link_config.py`), its errors, its hostile-input limits and the
obstacle geometry its checks use. The planner that flies it is `gcs.planner`."""

from gcs.mission.errors import MissionAbort, MissionError, MissionFileError, MissionStateError
from gcs.mission.schema import Mission, load_mission, parse_mission

__all__ = [
    "Mission", "MissionAbort", "MissionError", "MissionFileError", "MissionStateError",
    "load_mission", "parse_mission",
]
