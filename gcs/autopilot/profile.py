"""The autopilot seam: what the GCS must know about one autopilot family, behind neutral names.

A profile answers five questions, so that the mission core, the vehicle state, the vehicle
proxy and preflight never spell an autopilot's literals:
  modes      decode HEARTBEAT (base_mode, custom_mode) into a `FlightMode` and a display name;
             encode MAV_CMD_DO_SET_MODE params for a mode the mission commands.
  params     the parameters preflight reads, as neutral `ParamKey` -> the autopilot's name.
  failsafes  what a failsafe parameter's value means (`FailsafeAction`), and the value of an action.
  setpoints  `SetpointRules`: how fast the setpoint stream must run to keep external control, and
             how long it must run before external control is requested.
  identity   a name for logs and messages.
A new autopilot (ArduPilot) is one class satisfying `AutopilotProfile` (see `px4.py`), registered by
name in `gcs.autopilot.registry`; `tests/fake_autopilot.py` is a second one, with other modes and names.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from gcs.autopilot.failsafe import FailsafeAction
from gcs.autopilot.modes import FlightMode

__all__ = ["AutopilotProfile", "DecodedMode", "ParamKey", "SetpointRules"]


class ParamKey(enum.StrEnum):
    """Autopilot parameters the GCS reads, by meaning."""

    OFFBOARD_LOSS_TIMEOUT = "offboard_loss_timeout"  # [s] setpoint silence before the autopilot acts
    OFFBOARD_LOSS_ACTION = "offboard_loss_action"  # what it does then
    DATALINK_LOSS_ACTION = "datalink_loss_action"  # what it does when the GCS link is lost
    RC_LOSS_ACTION = "rc_loss_action"  # what it does when the RC link is lost
    HOVER_THRUST = "hover_thrust"  # normalised collective thrust that hovers the empty vehicle, (0, 1)
    THRUST_MODEL_FACTOR = "thrust_model_factor"  # the mixer's thrust curve f: thrust ~ (1-f) u + f u^2, [0, 1]
    THRUST_MAX = "thrust_max"  # highest normalised collective thrust the autopilot gives, (0, 1]


@dataclass(frozen=True, slots=True)
class DecodedMode:
    """A HEARTBEAT's mode: the neutral mode and the autopilot's own name for it (for logs)."""

    mode: FlightMode
    name: str


@dataclass(frozen=True, slots=True)
class SetpointRules:
    """Setpoint rules of external control (attitude setpoints carry thrust normalised to [0, 1],
    mapped from newtons through `ParamKey.HOVER_THRUST`, as every autopilot MAVLink knows does).

    Attributes:
        min_rate_hz: the stream must run faster than this or external control is refused / lost
            (`gcs.vehicle.proxy.Vehicle` refuses a slower stream).
        stream_before_external_s: stream this long before requesting `FlightMode.EXTERNAL`
            (`aerograsp identify` waits it out).
    """

    min_rate_hz: float
    stream_before_external_s: float


@runtime_checkable
class AutopilotProfile(Protocol):
    """One autopilot family (`PX4` here, a fake one in the tests). Implementations are immutable values."""

    @property
    def name(self) -> str: ...

    @property
    def params(self) -> Mapping[ParamKey, str]:
        """Neutral key -> the autopilot's parameter name (every key the profile supports)."""
        ...

    @property
    def preflight_params(self) -> tuple[ParamKey, ...]:
        """The parameters the mission's preflight reads (the IO layer fetches these)."""
        ...

    @property
    def setpoints(self) -> SetpointRules: ...

    def decode_mode(self, base_mode: int, custom_mode: int) -> DecodedMode:
        """HEARTBEAT base_mode/custom_mode -> mode (UNKNOWN without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)."""
        ...

    def encode_mode(self, mode: FlightMode, *, armed: bool) -> tuple[float, float, float]:
        """MAV_CMD_DO_SET_MODE param1..3 for `mode`. Raises ValueError for a mode it cannot command."""
        ...

    def parse_mode(self, text: str | FlightMode) -> FlightMode:
        """A neutral name (``"HOLD"``) or the autopilot's own (``"AUTO.LOITER"``) -> mode; ValueError if neither."""
        ...

    def mode_name(self, mode: FlightMode) -> str:
        """The autopilot's display name for `mode` (``EXTERNAL`` -> ``"OFFBOARD"`` on PX4)."""
        ...

    def param_name(self, key: ParamKey) -> str:
        """The autopilot's name for `key`. Raises KeyError when it has none."""
        ...

    def failsafe_action(self, key: ParamKey, value: float) -> FailsafeAction:
        """What failsafe parameter `key` set to `value` does (UNKNOWN for a code it does not know).

        Raises:
            KeyError: `key` is not a failsafe action parameter of this autopilot.
        """
        ...

    def failsafe_value(self, key: ParamKey, action: FailsafeAction) -> float | None:
        """The value of failsafe parameter `key` that selects `action` (None: it cannot)."""
        ...
