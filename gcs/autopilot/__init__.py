"""The autopilot seam: neutral flight modes and parameters, one profile per autopilot family.

Stable API::

    from gcs.autopilot import PX4, AutopilotProfile, FlightMode, ParamKey

    PX4.decode_mode(hb.base_mode, hb.custom_mode)      # DecodedMode(FlightMode.EXTERNAL, "OFFBOARD")
    PX4.encode_mode(FlightMode.HOLD, armed=True)       # MAV_CMD_DO_SET_MODE param1..3
    PX4.param_name(ParamKey.HOVER_THRUST)               # "MPC_THR_HOVER"
    [PX4.param_name(k) for k in PX4.preflight_params]  # what preflight reads
    PX4.setpoints.min_rate_hz                           # 2.0: the stream must run faster
    PX4.mode_name(FlightMode.EXTERNAL)                  # "OFFBOARD", for messages

How the rest of the GCS uses it: `VehicleState.mode` is a `FlightMode` (plus `mode_name`, the
autopilot's display name); `Vehicle(conn, profile=PX4).set_mode(FlightMode.EXTERNAL)`; the mission
runner emits `SetMode(FlightMode.EXTERNAL)` and reads `PreflightReport.params` (keyed by the
autopilot's parameter names, as read) through `profile.param_name(ParamKey...)`.
"""

from gcs.autopilot.modes import FlightMode
from gcs.autopilot.profile import AutopilotProfile, DecodedMode, ParamKey, SetpointRules
from gcs.autopilot.px4 import PX4, Px4Profile

__all__ = ["PX4", "AutopilotProfile", "DecodedMode", "FlightMode", "ParamKey", "Px4Profile", "SetpointRules"]
