"""The autopilot seam: neutral flight modes, parameters and failsafe actions, one profile per autopilot family.

Stable API::

    from gcs.autopilot import PX4, PROFILES, AutopilotProfile, FailsafeAction, FlightMode, ParamKey, profile_named

    profile = profile_named("px4")                      # the mission's `vehicle.autopilot`, or `run --autopilot`
    PX4.decode_mode(hb.base_mode, hb.custom_mode)      # DecodedMode(FlightMode.EXTERNAL, "OFFBOARD")
    PX4.encode_mode(FlightMode.HOLD, armed=True)       # MAV_CMD_DO_SET_MODE param1..3
    PX4.param_name(ParamKey.HOVER_THRUST)               # "MPC_THR_HOVER"
    [PX4.param_name(k) for k in PX4.preflight_params]  # what the mission runner's preflight reads
    PX4.failsafe_action(ParamKey.DATALINK_LOSS_ACTION, 2)  # FailsafeAction.RETURN
    PX4.setpoints.min_rate_hz                           # 2.0: the stream must run faster
    PX4.mode_name(FlightMode.EXTERNAL)                  # "OFFBOARD", for messages

How the rest of the GCS uses it: `VehicleState.mode` is a `FlightMode` (plus `mode_name`, the
autopilot's display name); `Vehicle(conn, profile=PX4).set_mode(FlightMode.EXTERNAL)`; the mission
runner emits `SetMode(FlightMode.EXTERNAL)` and reads `PreflightReport.params` (keyed by the
autopilot's parameter names, as read) through `profile.param_name(ParamKey...)`; the vehicle
preflight (`gcs.flight.preflight.check_vehicle`) judges the failsafe parameters through
`profile.failsafe_action`.
"""

from gcs.autopilot.failsafe import FailsafeAction
from gcs.autopilot.modes import FlightMode
from gcs.autopilot.profile import AutopilotProfile, DecodedMode, ParamKey, SetpointRules
from gcs.autopilot.px4 import PX4, Px4Profile
from gcs.autopilot.registry import PROFILES, profile_named, register_profile

__all__ = ["PROFILES", "PX4", "AutopilotProfile", "DecodedMode", "FailsafeAction", "FlightMode", "ParamKey",
           "Px4Profile", "SetpointRules", "profile_named", "register_profile"]
