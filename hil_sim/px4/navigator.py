"""The autopilot's own flight modes as setpoints: PX4's position hold and navigator (takeoff, land, return).

Sans-IO, driven by the :class:`~hil_sim.px4.commander.Commander` once per control tick with the mode,
the vehicle state and the parameters. Hold, Position and (with centred sticks) Altitude/Stabilized
hold where the mode was entered; Takeoff climbs at MPC_TKO_SPEED to the takeoff altitude, then holds
there (Loiter); Land descends at MPC_LAND_SPEED; Return climbs to RTL_RETURN_ALT above home (or stays
higher), flies home and lands; Offboard flies the client's latest setpoint. All world ENU.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from aerocommon.px4 import Px4Mode
from aerocommon.types import Vec3
from hil_sim.px4.setpoints import IdleSetpoint, Setpoint, TrajectorySetpoint

__all__ = ["HOLD_ON_ENTRY", "Hold", "ModeInput", "Navigator"]

_NAN = float("nan")
_TAKEOFF_REACHED_M = 0.15
_RTL_REACHED_M = 0.3

# Modes whose setpoint starts from where the vehicle is when they are entered.
HOLD_ON_ENTRY = frozenset({Px4Mode.AUTO_LOITER, Px4Mode.POSCTL, Px4Mode.AUTO_LAND, Px4Mode.ALTCTL,
                           Px4Mode.STABILIZED, Px4Mode.AUTO_RTL, Px4Mode.AUTO_TAKEOFF})


@dataclass(slots=True)
class Hold:
    """Where a mode holds: position [m] and yaw [rad], world ENU."""

    position_m: Vec3
    yaw_rad: float


class ModeInput(Protocol):
    """The vehicle state a mode's setpoint needs (world ENU); the commander's input is one."""

    @property
    def position_m(self) -> Vec3: ...

    @property
    def yaw_rad(self) -> float: ...


class Navigator:
    """The hold point, the takeoff altitude and the return phase of the present mode."""

    def __init__(self) -> None:
        self.hold: Hold | None = None
        self.takeoff_alt_m = 0.0
        self.rtl_phase = "climb"

    def hold_at(self, st: ModeInput) -> None:
        """Latch the hold point at the vehicle's present position and yaw."""
        self.hold = Hold(st.position_m, st.yaw_rad)

    def setpoint(self, mode: Px4Mode, st: ModeInput, home_m: Vec3, params: Mapping[str, float],
                 offboard: Setpoint | None) -> tuple[Setpoint, Px4Mode]:
        """The setpoint of ``mode`` and the mode after this tick (takeoff reached: Loiter; home reached: Land)."""
        # The flight stack keeps a landed vehicle at minimum thrust until a setpoint climbs, so
        # hold/land/offboard need no special ground handling here.
        hold = self.hold
        assert hold is not None  # latched at the commander's first update
        x, y, z = hold.position_m
        if mode is Px4Mode.OFFBOARD:
            return (offboard if offboard is not None else IdleSetpoint()), mode
        if mode is Px4Mode.AUTO_TAKEOFF:
            alt = self.takeoff_alt_m
            err = alt - st.position_m[2]
            if err <= _TAKEOFF_REACHED_M:
                self.hold = Hold((x, y, alt), hold.yaw_rad)
                return TrajectorySetpoint.position((x, y, alt), hold.yaw_rad), Px4Mode.AUTO_LOITER
            vz = min(params["MPC_TKO_SPEED"], max(0.3, err))  # climb at MPC_TKO_SPEED, slow at the end
            return TrajectorySetpoint((x, y, _NAN), (_NAN, _NAN, vz), hold.yaw_rad), mode
        if mode is Px4Mode.AUTO_LAND:
            return TrajectorySetpoint((x, y, _NAN), (_NAN, _NAN, -params["MPC_LAND_SPEED"]), hold.yaw_rad), mode
        if mode is Px4Mode.AUTO_RTL:
            return self._rtl(hold, st, home_m, params)
        # AUTO_LOITER, POSCTL, AUTO_READY (and, with centred sticks, ALTCTL/STABILIZED): hold where entered.
        return TrajectorySetpoint.position((x, y, z), hold.yaw_rad), mode

    def _rtl(self, hold: Hold, st: ModeInput, home_m: Vec3, params: Mapping[str, float]) -> tuple[Setpoint, Px4Mode]:
        hx, hy, hz = home_m
        px, py, pz = st.position_m
        alt = max(hz + params["RTL_RETURN_ALT"], hold.position_m[2])
        if self.rtl_phase == "climb":
            if pz >= alt - _RTL_REACHED_M:
                self.rtl_phase = "return"
                self.hold = Hold((hx, hy, alt), hold.yaw_rad)
            return TrajectorySetpoint.position((hold.position_m[0], hold.position_m[1], alt), hold.yaw_rad), \
                Px4Mode.AUTO_RTL
        target = hold.position_m
        if float(np.hypot(px - hx, py - hy)) <= _RTL_REACHED_M:
            target = (hx, hy, pz)
            self.hold = Hold(target, hold.yaw_rad)
            return TrajectorySetpoint.position(target, hold.yaw_rad), Px4Mode.AUTO_LAND
        return TrajectorySetpoint.position(target, hold.yaw_rad), Px4Mode.AUTO_RTL
