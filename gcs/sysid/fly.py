"""Flying the step experiments over MAVLink (the asyncio part of `aerograsp identify`).

`identify_vehicle` connects, arms, climbs and runs one `gcs.sysid.experiment.StepExperiment` per axis
through the vehicle proxy (`gcs.vehicle.proxy.Vehicle`, every setpoint and command), then lands; the
records go to the sans-IO fit of eq. (7) (`gcs.sysid.fit`). Samples are the vehicle's
LOCAL_POSITION_NED / ATTITUDE telemetry, on vehicle time.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from pathlib import Path

from gcs.autopilot import PX4, AutopilotProfile, FlightMode
from gcs.link import CommandTimeout, LinkError, MavConnection
from gcs.link.signing_options import link_signing_options
from gcs.sysid.experiment import StepExperiment
from gcs.sysid.fit import AxisFit
from gcs.vehicle.proxy import Vehicle
from gcs.vehicle.state import VehicleState
from mavlink_dialect.codec import dialect

__all__ = ["body_velocity", "identify_vehicle"]

_CLIMB_M_S = 0.8  # climb to the test altitude at this vertical speed


async def identify_vehicle(url: str, axes: Sequence[str], *, altitude_m: float = 2.0, amplitude: float = 0.5,
                           pre_s: float = 1.5, hold_s: float = 4.0, post_s: float = 2.0,
                           connect_timeout_s: float = 15.0, signing_key: Path | None = None,
                           require_signing: bool = False, profile: AutopilotProfile = PX4) -> list[AxisFit]:
    """Fly the step experiments over MAVLink and fit each axis.

    Sequence: wait for a heartbeat, stream a zero body velocity, external control (PX4 OFFBOARD), arm, climb to
    ``altitude_m`` above the start, one ``StepExperiment`` per axis (body-frame velocity steps of
    ``amplitude`` m/s, yaw-rate step of ``amplitude`` rad/s; ``pre_s``/``hold_s``/``post_s`` as in
    ``StepExperiment``), then land and wait for disarm. ``signing_key``/``require_signing`` as for `run`;
    ``profile``: the autopilot family (modes, setpoint rules).

    Raises:
        SigningKeyError: the key file is unusable (before any socket is opened).
        gcs.link.LinkError: connection, command or time-out failures.
        IdentificationError: a response that cannot be fitted.
    """
    link = link_signing_options(signing_key, require_signing)
    async with await MavConnection.open(url, **link) as conn:
        vehicle = Vehicle(conn, profile=profile)
        await vehicle.wait_connected(timeout_s=connect_timeout_s)
        await vehicle.wait_until(lambda s: not math.isnan(s.position_t_s), connect_timeout_s, "local position")
        with contextlib.suppress(LinkError):  # a vehicle may refuse: its default rate is used
            await vehicle.set_message_rate(dialect.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50.0)
        fits: list[AxisFit] = []
        try:
            await _take_off(vehicle, altitude_m)
            for axis in axes:
                exp = StepExperiment(axis, amplitude=amplitude, pre_s=pre_s, hold_s=hold_s, post_s=post_s)
                exp.start(vehicle.state.position_t_s)
                while not exp.done(t := vehicle.state.position_t_s):
                    cmd = exp.command(t)
                    vehicle.set_velocity_body(cmd[:3], float(cmd[3]))
                    exp.record(t, body_velocity(vehicle.state))
                    await _next_sample(vehicle)
                fits.append(exp.fit())
        finally:
            if vehicle.state.armed:
                vehicle.set_velocity_body([0.0, 0.0, 0.0])
                await _land(vehicle)
                vehicle.stop_setpoints()
                await vehicle.wait_until(lambda s: not s.armed, 60.0, "disarm after landing")
            vehicle.stop_setpoints()
            vehicle.close()
        return fits


async def _take_off(vehicle: Vehicle, altitude_m: float) -> None:
    """External control, arm, climb `altitude_m` above where the vehicle stands."""
    z0 = vehicle.state.altitude_m
    # the autopilot wants a live setpoint stream before it grants external control
    t_ready = vehicle.state.position_t_s + vehicle.profile.setpoints.stream_before_external_s
    while vehicle.state.position_t_s < t_ready:
        vehicle.set_velocity_body([0.0, 0.0, 0.0])
        await _next_sample(vehicle)
    await vehicle.set_mode(FlightMode.EXTERNAL)
    await vehicle.arm()
    while vehicle.state.altitude_m < z0 + altitude_m:
        vehicle.set_velocity_body([0.0, 0.0, _CLIMB_M_S])
        await _next_sample(vehicle)


async def _land(vehicle: Vehicle, attempts: int = 3) -> None:
    """MAV_CMD_NAV_LAND, asked again when a busy link loses every ack of one round."""
    for k in range(attempts):
        try:
            await vehicle.land()
            return
        except CommandTimeout:
            if k == attempts - 1:
                raise


async def _next_sample(vehicle: Vehicle, timeout_s: float = 2.0) -> None:
    t_prev = vehicle.state.position_t_s
    await vehicle.wait_until(lambda s: s.position_t_s > t_prev, timeout_s, "next LOCAL_POSITION_NED")


def body_velocity(state: VehicleState) -> tuple[float, float, float, float]:
    """(vx, vy, vz) in the yaw-rotated body frame and the yaw rate, from ENU telemetry."""
    c, s = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
    v = state.velocity_enu_m_s
    return (float(c * v[0] + s * v[1]), float(-s * v[0] + c * v[1]), float(v[2]),
            float(state.body_rates_flu_rad_s[2]))
