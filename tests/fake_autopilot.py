"""A second autopilot family for the tests: other mode numbers, parameter names and failsafe codes than PX4.

"Fakepilot" numbers its modes plainly (HEARTBEAT.custom_mode is the mode number, as ArduPilot does, but
with numbers of its own), sets them with MAV_CMD_DO_SET_MODE(param1 = CUSTOM_MODE_ENABLED [| ARMED],
param2 = the number, param3 = 0), names its parameters FK_*, and codes its failsafe actions with
numbers PX4 does not use for them. It exists to show that the GCS's seam holds: whatever goes through
an `AutopilotProfile` must work with it and never spell a PX4 name.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from gcs.autopilot import DecodedMode, FailsafeAction, FlightMode, ParamKey, SetpointRules
from mavlink_dialect.codec import dialect

__all__ = ["FAKE", "FAKE_MODES", "FAKE_PARAMS", "FakeProfile"]

M = FlightMode
FAKE_MODES: Mapping[str, int] = MappingProxyType({
    "GUIDED": 40, "LOITER": 41, "DESCEND": 42, "CLIMB": 43, "GO_HOME": 44, "ROUTE": 45,
    "STICKS": 50, "ALT_STICKS": 51, "POS_STICKS": 52, "FLIP": 60,
})
_NEUTRAL = {"GUIDED": M.EXTERNAL, "LOITER": M.HOLD, "DESCEND": M.LAND, "CLIMB": M.TAKEOFF, "GO_HOME": M.RETURN,
            "ROUTE": M.MISSION, "STICKS": M.MANUAL, "ALT_STICKS": M.ALTITUDE, "POS_STICKS": M.POSITION}
_BY_NUMBER = {number: name for name, number in FAKE_MODES.items()}
_BY_MODE = {mode: name for name, mode in _NEUTRAL.items()}

FAKE_PARAMS: Mapping[ParamKey, str] = MappingProxyType({
    ParamKey.OFFBOARD_LOSS_TIMEOUT: "FK_GUIDED_TMO",
    ParamKey.OFFBOARD_LOSS_ACTION: "FK_GUIDED_ACT",
    ParamKey.DATALINK_LOSS_ACTION: "FK_GCS_ACT",
    ParamKey.RC_LOSS_ACTION: "FK_RADIO_ACT",
    ParamKey.HOVER_THRUST: "FK_HOVER",
    ParamKey.THRUST_MODEL_FACTOR: "FK_THR_CURVE",
    ParamKey.THRUST_MAX: "FK_THR_MAX",
})
A = FailsafeAction
_ACTIONS = {10: A.DISABLED, 11: A.HOLD, 12: A.LAND, 13: A.RETURN, 14: A.DISARM,
            15: A.POSITION}
_FAILSAFES: Mapping[ParamKey, Mapping[int, FailsafeAction]] = MappingProxyType({
    ParamKey.OFFBOARD_LOSS_ACTION: {k: v for k, v in _ACTIONS.items() if v is not A.DISABLED},
    ParamKey.DATALINK_LOSS_ACTION: _ACTIONS,
    ParamKey.RC_LOSS_ACTION: {k: v for k, v in _ACTIONS.items() if v is not A.POSITION},
})


@dataclass(frozen=True, slots=True)
class FakeProfile:
    """The fake family as an `AutopilotProfile`."""

    name: str = "Fakepilot"
    params: Mapping[ParamKey, str] = field(default_factory=lambda: FAKE_PARAMS)
    preflight_params: tuple[ParamKey, ...] = (ParamKey.OFFBOARD_LOSS_TIMEOUT, ParamKey.HOVER_THRUST)
    setpoints: SetpointRules = SetpointRules(min_rate_hz=5.0, stream_before_external_s=0.4)

    def decode_mode(self, base_mode: int, custom_mode: int) -> DecodedMode:
        if not base_mode & dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return DecodedMode(FlightMode.UNKNOWN, "")
        name = _BY_NUMBER.get(custom_mode)
        if name is None:
            return DecodedMode(FlightMode.UNKNOWN, f"mode {custom_mode}")
        return DecodedMode(_NEUTRAL.get(name, FlightMode.OTHER), name)

    def encode_mode(self, mode: FlightMode, *, armed: bool) -> tuple[float, float, float]:
        name = _BY_MODE.get(mode)
        if name is None:
            msg = f"Fakepilot has no mode to command for {mode}"
            raise ValueError(msg)
        base = dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (dialect.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        return float(base), float(FAKE_MODES[name]), 0.0

    def parse_mode(self, text: str | FlightMode) -> FlightMode:
        if isinstance(text, FlightMode):
            return text
        name = text.strip().upper()
        if name in _NEUTRAL:
            return _NEUTRAL[name]
        if name in FAKE_MODES:
            return FlightMode.OTHER
        return FlightMode.parse(text)  # ValueError naming the neutral modes

    def mode_name(self, mode: FlightMode) -> str:
        return _BY_MODE.get(mode, mode.value)

    def param_name(self, key: ParamKey) -> str:
        return self.params[key]

    def failsafe_action(self, key: ParamKey, value: float) -> FailsafeAction:
        return _FAILSAFES[key].get(int(value), FailsafeAction.UNKNOWN)

    def failsafe_value(self, key: ParamKey, action: FailsafeAction) -> float | None:
        return next((float(code) for code, a in _FAILSAFES.get(key, {}).items() if a is action), None)


FAKE = FakeProfile()
