"""What an autopilot does on a failsafe (link, RC or setpoint loss), named neutrally.

A profile maps its failsafe parameters' codes to a `FailsafeAction` (`profile.failsafe_action(key,
value)`) and back (`profile.failsafe_value(key, action)`), so preflight judges the settings by meaning
and only prints the autopilot's own codes. The value of an action is its name in messages.
"""

from __future__ import annotations

import enum

__all__ = ["FailsafeAction"]


class FailsafeAction(enum.StrEnum):
    """The reaction a failsafe parameter selects."""

    DISABLED = "disabled"  # nothing happens: the vehicle goes on with its last command
    HOLD = "hold"
    RETURN = "return"
    LAND = "land"
    POSITION = "position"  # a pilot mode: the pilot flies, which needs an RC link
    ALTITUDE = "altitude"
    MANUAL = "manual"
    TERMINATE = "terminate"  # motors off, parachute if any
    DISARM = "disarm"
    UNKNOWN = "unknown"  # a code the profile does not know

    @property
    def drops_vehicle(self) -> bool:
        """The vehicle falls out of the sky (motors stop in flight)."""
        return self in (FailsafeAction.TERMINATE, FailsafeAction.DISARM)

    @property
    def needs_rc(self) -> bool:
        """Hands the vehicle to a pilot: without an RC link the autopilot falls back to its RC-loss action."""
        return self in (FailsafeAction.POSITION, FailsafeAction.ALTITUDE, FailsafeAction.MANUAL)
