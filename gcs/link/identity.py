"""Who the GCS is on a MAVLink network: system id, component id and the MAV_TYPE of its heartbeat.

QGroundControl is system 255, component 190 (MAV_COMP_ID_MISSIONPLANNER) by default; two ground
stations with the same ids on one vehicle steal each other's COMMAND_ACKs and parameter replies and
make the vehicle's "who commanded me" meaningless. The default here is MAVSDK's ground-station identity
(245/190), so aerograsp beside QGroundControl is a separate station. On the companion computer the
GCS speaks as part of the vehicle: the vehicle's own system id, component 191
(MAV_COMP_ID_ONBOARD_COMPUTER) and MAV_TYPE_ONBOARD_CONTROLLER, as MAVSDK's companion mode and
MAVROS do. `--system-id` / `--component-id` override either.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TypedDict

from mavlink_dialect.codec import dialect

__all__ = ["GROUND_STATION", "ONBOARD", "QGROUNDCONTROL", "Identity", "IdentityError", "IdentityOptions",
           "identity_from_args"]


class IdentityError(ValueError):
    """A system or component id out of range, or one that collides with the vehicle's autopilot."""


class IdentityOptions(TypedDict):
    """The identity keyword arguments of `MavConnection(...)` / `MavConnection.open(...)`."""

    system_id: int
    component_id: int
    mav_type: int


@dataclass(frozen=True, slots=True)
class Identity:
    system_id: int
    component_id: int
    mav_type: int
    name: str

    def link_options(self) -> IdentityOptions:
        return {"system_id": self.system_id, "component_id": self.component_id, "mav_type": self.mav_type}

    def __str__(self) -> str:
        return f"{self.name} (system {self.system_id}, component {self.component_id})"


GROUND_STATION = Identity(245, dialect.MAV_COMP_ID_MISSIONPLANNER, dialect.MAV_TYPE_GCS, "ground station")
ONBOARD = Identity(1, dialect.MAV_COMP_ID_ONBOARD_COMPUTER, dialect.MAV_TYPE_ONBOARD_CONTROLLER, "onboard controller")
QGROUNDCONTROL = Identity(255, dialect.MAV_COMP_ID_MISSIONPLANNER, dialect.MAV_TYPE_GCS, "QGroundControl")


def identity_from_args(system_id: int | None = None, component_id: int | None = None, *, onboard: bool = False,
                       vehicle_system_id: int = 1) -> Identity:
    """The identity for `--system-id` / `--component-id` (None: the default) and `--onboard`.

    Raises:
        IdentityError: an id out of range, or our ids equal to the autopilot's (vehicle system, component 1).
    """
    base = replace(ONBOARD, system_id=vehicle_system_id) if onboard else GROUND_STATION
    ident = replace(base, system_id=base.system_id if system_id is None else system_id,
                    component_id=base.component_id if component_id is None else component_id)
    if not 1 <= ident.system_id <= 255:
        msg = f"--system-id must be 1..255 (got {ident.system_id})"
        raise IdentityError(msg)
    if not 1 <= ident.component_id <= 255:
        msg = f"--component-id must be 1..255 (got {ident.component_id})"
        raise IdentityError(msg)
    if ident.system_id == vehicle_system_id and ident.component_id == dialect.MAV_COMP_ID_AUTOPILOT1:
        msg = (f"--system-id {ident.system_id} --component-id {ident.component_id} is the autopilot's own identity; "
               f"pick another component (onboard: {dialect.MAV_COMP_ID_ONBOARD_COMPUTER})")
        raise IdentityError(msg)
    return ident
