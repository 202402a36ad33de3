"""The flight modes the mission needs or must recognise, named neutrally (not after one autopilot).

`FlightMode` is a `StrEnum` whose values are its names, so a mode compares equal to its name
(``FlightMode.HOLD == "HOLD"``) and prints as it (``f"{FlightMode.EXTERNAL}" == "EXTERNAL"``).
"""

from __future__ import annotations

import enum

__all__ = ["FlightMode"]


class FlightMode(enum.StrEnum):
    """What the autopilot is doing, as far as the mission is concerned."""

    EXTERNAL = "EXTERNAL"  # the GCS flies via setpoints: PX4 OFFBOARD, ArduPilot GUIDED
    HOLD = "HOLD"  # hover in place (PX4 AUTO.LOITER, ArduPilot LOITER/BRAKE)
    LAND = "LAND"  # autopilot's own landing (PX4 AUTO.LAND)
    TAKEOFF = "TAKEOFF"
    RETURN = "RETURN"  # return to launch (PX4 AUTO.RTL, ArduPilot RTL)
    MISSION = "MISSION"  # the autopilot's own waypoint mission (PX4 AUTO.MISSION, ArduPilot AUTO)
    MANUAL = "MANUAL"  # pilot modes: a switch to one of these is an RC takeover
    ALTITUDE = "ALTITUDE"
    POSITION = "POSITION"
    OTHER = "OTHER"  # a mode the autopilot has but the mission has no name for (acro, stabilized, ...)
    UNKNOWN = "UNKNOWN"  # no heartbeat yet, no custom mode, or a custom mode the profile cannot decode

    @property
    def pilot(self) -> bool:
        """A mode a pilot selects on the RC (the GCS must yield to it)."""
        return self in (FlightMode.MANUAL, FlightMode.ALTITUDE, FlightMode.POSITION)

    @classmethod
    def parse(cls, text: str | FlightMode) -> FlightMode:
        """``"hold"``, ``"EXTERNAL"`` -> mode. Raises ValueError naming the known modes."""
        if isinstance(text, FlightMode):
            return text
        try:
            return cls[text.strip().upper()]
        except KeyError:
            msg = f"unknown flight mode {text!r}; known: {', '.join(m.value for m in cls)}"
            raise ValueError(msg) from None
