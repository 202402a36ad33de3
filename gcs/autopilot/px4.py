"""PX4 as an `AutopilotProfile`, built on the one PX4 mode table (`aerocommon.px4.Px4Mode`).

The failsafe codes are PX4's (v1.14 parameter reference): NAV_DLL_ACT (data-link loss) and NAV_RCL_ACT
(RC loss) 0 disabled (data link only), 1 hold, 2 return, 3 land, 5 terminate, 6 disarm; COM_OBL_RC_ACT
(offboard loss) 0 position, 1 altitude, 2 manual (0-2 need RC, else PX4 falls back to its RC-loss
action), 3 return, 4 land, 5 hold, 6 terminate, 7 disarm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from aerocommon.px4 import Px4Mode, decode_px4_mode
from gcs.autopilot.failsafe import FailsafeAction
from gcs.autopilot.modes import FlightMode
from gcs.autopilot.profile import DecodedMode, ParamKey, SetpointRules
from mavlink_dialect.codec import dialect

__all__ = ["PX4", "Px4Profile"]

M = FlightMode
_TO_PX4: dict[FlightMode, Px4Mode] = {
    M.EXTERNAL: Px4Mode.OFFBOARD, M.HOLD: Px4Mode.AUTO_LOITER, M.LAND: Px4Mode.AUTO_LAND,
    M.TAKEOFF: Px4Mode.AUTO_TAKEOFF, M.RETURN: Px4Mode.AUTO_RTL, M.MISSION: Px4Mode.AUTO_MISSION,
    M.MANUAL: Px4Mode.MANUAL, M.ALTITUDE: Px4Mode.ALTCTL, M.POSITION: Px4Mode.POSCTL,
}
_FROM_PX4: dict[Px4Mode, FlightMode] = {p: f for f, p in _TO_PX4.items()}  # the rest (ACRO, ...) is OTHER

_PARAMS: Mapping[ParamKey, str] = MappingProxyType({
    ParamKey.OFFBOARD_LOSS_TIMEOUT: "COM_OF_LOSS_T",
    ParamKey.OFFBOARD_LOSS_ACTION: "COM_OBL_RC_ACT",
    ParamKey.DATALINK_LOSS_ACTION: "NAV_DLL_ACT",
    ParamKey.RC_LOSS_ACTION: "NAV_RCL_ACT",
    ParamKey.HOVER_THRUST: "MPC_THR_HOVER",
    ParamKey.THRUST_MODEL_FACTOR: "THR_MDL_FAC",
    ParamKey.THRUST_MAX: "MPC_THR_MAX",
})

A = FailsafeAction
_LOSS_ACTIONS = {1: A.HOLD, 2: A.RETURN, 3: A.LAND, 5: A.TERMINATE, 6: A.DISARM}
_FAILSAFES: Mapping[ParamKey, Mapping[int, FailsafeAction]] = MappingProxyType({
    ParamKey.DATALINK_LOSS_ACTION: {0: A.DISABLED, **_LOSS_ACTIONS},
    ParamKey.RC_LOSS_ACTION: _LOSS_ACTIONS,
    ParamKey.OFFBOARD_LOSS_ACTION: {0: A.POSITION, 1: A.ALTITUDE, 2: A.MANUAL, 3: A.RETURN, 4: A.LAND, 5: A.HOLD,
                                    6: A.TERMINATE, 7: A.DISARM},
})


@dataclass(frozen=True, slots=True)
class Px4Profile:
    """PX4 (v1.14+): custom modes ``main << 16 | sub << 24``, OFFBOARD kept alive by the setpoint stream."""

    name: str = "PX4"
    params: Mapping[ParamKey, str] = field(default_factory=lambda: _PARAMS)
    preflight_params: tuple[ParamKey, ...] = (ParamKey.OFFBOARD_LOSS_TIMEOUT, ParamKey.HOVER_THRUST,
                                              ParamKey.THRUST_MODEL_FACTOR, ParamKey.THRUST_MAX)
    # PX4 docs: stream at > 2 Hz before switching; the admission test is "a setpoint within COM_OF_LOSS_T"
    setpoints: SetpointRules = SetpointRules(min_rate_hz=2.0, stream_before_external_s=1.0)

    def decode_mode(self, base_mode: int, custom_mode: int) -> DecodedMode:
        if not base_mode & dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return DecodedMode(FlightMode.UNKNOWN, "")
        px4 = decode_px4_mode(custom_mode)
        if px4 is None:
            return DecodedMode(FlightMode.UNKNOWN, f"custom_mode {custom_mode:#x}")
        return DecodedMode(_FROM_PX4.get(px4, FlightMode.OTHER), px4.px4_name)

    def encode_mode(self, mode: FlightMode, *, armed: bool) -> tuple[float, float, float]:
        px4 = _TO_PX4.get(mode)
        if px4 is None:
            msg = f"PX4 has no mode to command for {mode}; commandable: {', '.join(m.value for m in _TO_PX4)}"
            raise ValueError(msg)
        base = dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if armed:
            base |= dialect.MAV_MODE_FLAG_SAFETY_ARMED
        return float(base), float(px4.main_mode), float(px4.sub_mode)

    def parse_mode(self, text: str | FlightMode | Px4Mode) -> FlightMode:
        if isinstance(text, FlightMode):
            return text
        if isinstance(text, Px4Mode):  # PX4's own enum is accepted as its own name would be
            return _FROM_PX4.get(text, FlightMode.OTHER)
        try:
            return FlightMode.parse(text)
        except ValueError:
            pass
        try:
            px4 = Px4Mode.parse(text)
        except ValueError:
            msg = (f"unknown mode {text!r}: neither a flight mode ({', '.join(m.value for m in FlightMode)}) "
                   f"nor a PX4 mode ({', '.join(m.px4_name for m in Px4Mode)})")
            raise ValueError(msg) from None
        return _FROM_PX4.get(px4, FlightMode.OTHER)

    def mode_name(self, mode: FlightMode) -> str:
        px4 = _TO_PX4.get(mode)
        return px4.px4_name if px4 is not None else mode.value

    def param_name(self, key: ParamKey) -> str:
        return self.params[key]

    def failsafe_action(self, key: ParamKey, value: float) -> FailsafeAction:
        codes = _FAILSAFES[key]
        return codes.get(int(value), FailsafeAction.UNKNOWN) if math.isfinite(value) else FailsafeAction.UNKNOWN

    def failsafe_value(self, key: ParamKey, action: FailsafeAction) -> float | None:
        return next((float(code) for code, a in _FAILSAFES.get(key, {}).items() if a is action), None)


PX4 = Px4Profile()
