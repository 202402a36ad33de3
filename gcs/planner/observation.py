"""What the mission runner is fed: one `Observation` per tick and a `PreflightReport` once.

Both are plain values built by the IO layer from telemetry (the vehicle proxy's state,
`gcs.flight.inputs`) and the preflight queries (`gcs.flight.startup`); the runner never sees MAVLink. World ENU, body FLU, vehicle time.
`PreflightReport.offboard_loss_problem` is the rule on the offboard-loss timeout that every flight under
external control keeps (the runner's preflight and `aerograsp identify`'s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gcs.autopilot import AutopilotProfile, FlightMode, ParamKey

__all__ = ["GRIPPER_CLOSED", "GRIPPER_OPEN", "GRIPPER_TRANSITION", "Observation", "PreflightReport"]

GRIPPER_OPEN, GRIPPER_TRANSITION, GRIPPER_CLOSED = 0, 1, 2  # UG_GRIPPER_STATE
_NAN = math.nan


@dataclass(frozen=True, slots=True)
class Observation:
    """The vehicle as the GCS knows it at vehicle time `t_s`.

    Attributes:
        t_s: vehicle time [s] (telemetry time_boot_ms / time_usec).
        position_m, velocity_m_s: body origin, world ENU [m], [m/s].
        q_wxyz: attitude, body FLU -> world ENU.
        yaw_rad, yaw_rate_rad_s: heading ENU (from +x CCW) and its rate.
        armed, mode: autopilot state; mode is the neutral `FlightMode` (EXTERNAL, HOLD, LAND, ...).
        landed: the autopilot's land detector (None when unknown).
        force_n, force_t_s: latest load-cell sample [N] (compression positive) and its vehicle time.
        beta, gripper_state, payload_attached, payload_mass_kg: UG_GRIPPER_STATUS.
        thrust_setpoint: the autopilot's commanded collective thrust (ATTITUDE_TARGET.thrust, [0, 1]);
            NaN when the vehicle does not stream it.
    """

    t_s: float
    position_m: tuple[float, float, float]
    velocity_m_s: tuple[float, float, float]
    q_wxyz: tuple[float, float, float, float]
    yaw_rad: float
    yaw_rate_rad_s: float = 0.0
    armed: bool = False
    mode: FlightMode = FlightMode.UNKNOWN
    landed: bool | None = None
    force_n: float = _NAN
    force_t_s: float = _NAN
    beta: float = _NAN
    gripper_state: int = -1
    payload_attached: bool = False
    payload_mass_kg: float = _NAN
    thrust_setpoint: float = _NAN


@dataclass(frozen=True, slots=True)
class PreflightReport:
    """Results of the IO layer's preflight queries.

    Attributes:
        link_ok: a heartbeat from the autopilot was seen.
        params: parameter values read from the autopilot, by the autopilot's own names (the runner
            looks up `profile.param_name(ParamKey...)`; PX4: COM_OF_LOSS_T, MPC_THR_HOVER); a
            parameter that could not be read is absent.
        gripper_state: UG_GRIPPER_STATUS state, -1 when no status was received.
        gripper: the gripper's description (`GripperWatch.describe()`: its component, or that none was heard).
        camera_ok: the camera stream delivered a frame (or None when the mission has no camera).
        autopilot: HEARTBEAT autopilot/type description for the log.
    """

    link_ok: bool
    params: dict[str, float] = field(default_factory=dict)
    gripper_state: int = -1
    camera_ok: bool | None = None
    autopilot: str = ""
    gripper: str = "gripper"  # who the gripper is (its component), to name it in a refusal

    def offboard_loss_problem(self, profile: AutopilotProfile, limit_s: float) -> str | None:
        """Why the offboard-loss timeout refuses the flight (unreadable, or not in (0, `limit_s`] s), or None."""
        name = profile.param_name(ParamKey.OFFBOARD_LOSS_TIMEOUT)
        loss_t = self.params.get(name)
        if loss_t is None:
            return f"cannot read {name}"
        if not 0.0 < loss_t <= limit_s:
            return (f"{name} = {loss_t:g} s, must be in (0, {limit_s:g}] s so the vehicle fails safe soon after "
                    "the GCS stops")
        return None
