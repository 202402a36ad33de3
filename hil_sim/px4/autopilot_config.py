"""The autopilot emulation's settings: identity, geodetic origin, parameter overrides, stream rates, battery.

Given to :class:`~hil_sim.px4.autopilot.Autopilot` (and :class:`~hil_sim.server.server.SimServer`'s
``autopilot=``) by code; a mission's ``sim:`` section does not carry them (``sim.realism.params`` is the
vehicle's parameter file).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from hil_sim.px4.params import PARAM_SPECS

__all__ = ["AutopilotConfig"]


class AutopilotConfig(BaseModel):
    """The autopilot emulation's settings (identity, geodetic origin, parameter overrides)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    system_id: int = Field(1, ge=1, le=250, description="MAVLink system id (MAV_SYS_ID); default 1")
    origin_lat_deg: float = Field(49.6266, ge=-90.0, le=90.0, description="latitude of the ENU origin [deg]; default Luxembourg")
    origin_lon_deg: float = Field(6.1590, ge=-180.0, le=180.0, description="longitude of the ENU origin [deg]; default Luxembourg")
    origin_alt_m: float = Field(300.0, description="altitude AMSL of the ENU origin [m]; default 300")
    params: dict[str, float] = Field(default_factory=dict, description="PX4 parameter overrides; default none")
    stream_rates_hz: dict[str, float] = Field(
        default_factory=dict, description="per-message rate overrides, e.g. {'ATTITUDE': 50}; default PX4 onboard"
    )
    battery_capacity_s: float = Field(1200.0, gt=0.0, description="armed time from 100 % to 0 % battery [s]; default 1200")
    gripper: Literal["component", "autopilot", "none"] = Field(
        "component", description="who serves the gripper dialect: 'component' (its own MAVLink component 158, as a "
        "real vehicle), 'autopilot' (the old topology: UG_GRIPPER_* from component 1), 'none' (stock PX4: no "
        "dialect, no gripper component); default component")

    @model_validator(mode="after")
    def _check_params(self) -> AutopilotConfig:
        known = {s.name for s in PARAM_SPECS}
        unknown = sorted(set(self.params) - known)
        if unknown:
            msg = f"autopilot.params: unknown parameter(s) {unknown} (honoured: {sorted(known)})"
            raise ValueError(msg)
        return self
