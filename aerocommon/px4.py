"""PX4 conventions on the wire: custom flight modes and enum names for messages.

PX4 packs its mode into HEARTBEAT.custom_mode as ``main_mode << 16 | sub_mode << 24``
(``px4_custom_mode.h``) and sets it with MAV_CMD_DO_SET_MODE(param1 = base mode with
CUSTOM_MODE_ENABLED, param2 = main mode, param3 = sub mode).
"""

from __future__ import annotations

import enum

from mavlink_dialect.codec import dialect

__all__ = ["Px4Mode", "decode_px4_mode", "mav_result_name", "mav_cmd_name", "landed_state_name"]


class Px4Mode(enum.Enum):
    """PX4 flight modes as (main mode, sub mode)."""

    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    ACRO = (5, 0)
    OFFBOARD = (6, 0)
    STABILIZED = (7, 0)
    AUTO_READY = (4, 1)
    AUTO_TAKEOFF = (4, 2)
    AUTO_LOITER = (4, 3)  # "Hold"
    AUTO_MISSION = (4, 4)
    AUTO_RTL = (4, 5)
    AUTO_LAND = (4, 6)
    AUTO_PRECLAND = (4, 9)

    @property
    def main_mode(self) -> int:
        return self.value[0]

    @property
    def sub_mode(self) -> int:
        return self.value[1]

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode value (e.g. OFFBOARD = 393216)."""
        return (self.main_mode << 16) | (self.sub_mode << 24)

    @property
    def px4_name(self) -> str:
        """PX4's display name, e.g. ``AUTO.LOITER``."""
        return self.name.replace("AUTO_", "AUTO.")

    @classmethod
    def parse(cls, text: str | Px4Mode) -> Px4Mode:
        """``"OFFBOARD"``, ``"AUTO.LOITER"``, ``"auto_land"``, or ``"HOLD"`` -> mode.

        Raises:
            ValueError: unknown mode name.
        """
        if isinstance(text, Px4Mode):
            return text
        key = text.strip().upper().replace(".", "_")
        key = {"HOLD": "AUTO_LOITER", "LAND": "AUTO_LAND", "TAKEOFF": "AUTO_TAKEOFF", "RTL": "AUTO_RTL",
               "POSITION": "POSCTL", "ALTITUDE": "ALTCTL", "MISSION": "AUTO_MISSION"}.get(key, key)
        try:
            return cls[key]
        except KeyError:
            names = ", ".join(m.px4_name for m in cls)
            msg = f"unknown PX4 mode {text!r}; known: {names} (and HOLD, LAND, TAKEOFF, RTL)"
            raise ValueError(msg) from None


    @classmethod
    def from_main_sub(cls, main: int, sub: int) -> Px4Mode | None:
        """The mode of MAV_CMD_DO_SET_MODE's (main, sub); non-AUTO main modes ignore sub."""
        for m in cls:
            if m.value == (main, sub) or (main != 4 and m.value[0] == main):
                return m
        return None


_BY_CUSTOM = {m.custom_mode: m for m in Px4Mode}


def decode_px4_mode(custom_mode: int) -> Px4Mode | None:
    """The mode in a PX4 HEARTBEAT.custom_mode, or None if it is not one we know."""
    mode = _BY_CUSTOM.get(custom_mode & 0xFFFF0000)
    if mode is None and (custom_mode >> 16) & 0xFF != 4:
        mode = _BY_CUSTOM.get(custom_mode & 0x00FF0000)  # non-AUTO main modes ignore sub
    return mode


def _enum_name(enum_name: str, value: int) -> str:
    entries = dialect.enums.get(enum_name)
    entry = entries.get(value) if entries is not None else None
    return entry.name if entry is not None else f"{enum_name}_{value}"


def mav_result_name(result: int) -> str:
    """``0 -> "MAV_RESULT_ACCEPTED"``; unknown values get a generic name."""
    return _enum_name("MAV_RESULT", result)


def mav_cmd_name(command: int) -> str:
    """``400 -> "MAV_CMD_COMPONENT_ARM_DISARM"``."""
    return _enum_name("MAV_CMD", command)


def landed_state_name(state: int) -> str:
    """``2 -> "MAV_LANDED_STATE_IN_AIR"``."""
    return _enum_name("MAV_LANDED_STATE", state)
