"""The tick's inputs, read from the vehicle proxy's state and the camera (`TickFeed.read`).

`observation` and `stream_stamps` turn the proxy's `VehicleState` (world ENU, vehicle time) into the
planner's plain values; `TickFeed` adds the camera frames that arrived since the last tick and the
vehicle time by which the newest one had arrived (the camera stream's age for the safety supervisor).
"""

from __future__ import annotations

import math

from gcs.flight.camera import FlightCamera
from gcs.planner.observation import Observation
from gcs.planner.tick import StreamStamps, TickInputs
from gcs.vehicle.proxy import Vehicle
from gcs.vehicle.state import VehicleState
from mavlink_dialect.codec import dialect

__all__ = ["TickFeed", "observation", "stream_stamps"]


def observation(state: VehicleState) -> Observation:
    """The planner's input from the vehicle proxy's state (ENU, SI)."""
    g = state.gripper
    p, v, q = state.position_enu_m, state.velocity_enu_m_s, state.q_enu_flu
    landed = None if state.landed_state == dialect.MAV_LANDED_STATE_UNDEFINED else state.on_ground
    return Observation(
        t_s=state.t_s, position_m=(float(p[0]), float(p[1]), float(p[2])),
        velocity_m_s=(float(v[0]), float(v[1]), float(v[2])),
        q_wxyz=(float(q[0]), float(q[1]), float(q[2]), float(q[3])), yaw_rad=state.yaw_rad,
        yaw_rate_rad_s=float(state.body_rates_flu_rad_s[2]), armed=state.armed, mode=state.mode, landed=landed,
        force_n=g.force_n, force_t_s=g.t_s, beta=g.beta, gripper_state=int(g.state),
        payload_attached=g.payload_attached, payload_mass_kg=g.payload_mass_kg,
        thrust_setpoint=state.thrust_setpoint if state.t_s - state.thrust_setpoint_t_s < 0.5 else math.nan)


def stream_stamps(state: VehicleState, camera_t_s: float = math.nan) -> StreamStamps:
    """The age inputs of the safety supervisor from the vehicle proxy's state."""
    return StreamStamps(position_t_s=state.position_t_s, attitude_t_s=state.attitude_t_s,
                        force_t_s=state.gripper.t_s, camera_t_s=camera_t_s)


class TickFeed:
    """Reads one tick's `TickInputs`: the camera's new frames, then the vehicle's newest state."""

    def __init__(self, vehicle: Vehicle, camera: FlightCamera) -> None:
        self._vehicle = vehicle
        self._camera = camera
        self._camera_t_s = math.nan  # vehicle time by which the newest camera frame had arrived

    def read(self) -> TickInputs:
        state = self._vehicle.state
        frames = self._camera.take_frames()
        if self._camera.frame_arrived():
            self._camera_t_s = state.t_s
        return TickInputs(observation(state), stream_stamps(state, self._camera_t_s), frames)
