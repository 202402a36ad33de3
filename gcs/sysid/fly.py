"""Flying the step experiments over MAVLink (the asyncio part of `aerograsp identify`), under `run`'s rules.

`identify_vehicle` refuses an unconfirmed flight (`gcs.sysid.preflight`: `--yes-it-flies` on anything but
the bundled simulator; a non-loopback link before it is even opened), connects, finds the autopilot,
runs `aerograsp run`'s vehicle preflight, then flies under `gcs.sysid.guard.FlightGuard` (the runner's
yield rule and link-loss watch): stream a zero body velocity, external control (PX4 OFFBOARD), arm, climb,
one `gcs.sysid.experiment.StepExperiment` per axis through the vehicle proxy, then land and wait for the
disarm. Its records go to the sans-IO fit of eq. (7) (`gcs.sysid.fit`). Samples are the vehicle's
LOCAL_POSITION_NED / ATTITUDE telemetry, on vehicle time; progress goes to `gcs.sysid.progress.Progress`.
After a takeover, a failsafe or a lost link nothing more is sent (no LAND, no re-arm, no mode); any
other failure in the air while the GCS still flies (a fit that fails, a stale position, Ctrl-C) lands.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from gcs.autopilot import PX4, AutopilotProfile, FlightMode, ParamKey
from gcs.flight.preflight import FACT_TYPES, VehicleFacts
from gcs.link import CommandTimeout, LinkError, LinkTimeout, MavConnection
from gcs.link.signing_options import link_signing_options
from gcs.sysid.experiment import StepExperiment
from gcs.sysid.fit import AXES, AxisFit, IdentificationError
from gcs.sysid.guard import FlightEnded, FlightGuard
from gcs.sysid.preflight import NotConfirmed, bundled_simulator, confirmation_message, link_is_loopback, run_preflight
from gcs.sysid.progress import Progress
from gcs.vehicle.proxy import Vehicle
from gcs.vehicle.state import VehicleState
from mavlink_dialect.codec import dialect

__all__ = ["StepPlan", "body_velocity", "identify_vehicle"]

_CLIMB_M_S = 0.8  # climb to the test altitude at this vertical speed
_MODE_WAIT_S = 5.0  # the HEARTBEAT (PX4: 1 Hz) must show external control, then armed, within this (> link loss)
_SAMPLE_WAIT_S = 3.5  # no LOCAL_POSITION_NED for this long while the autopilot is heard: the position is stale
_REFRESH_S = 0.1  # while a command or a HEARTBEAT is awaited, the setpoint is refreshed this often
T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class StepPlan:
    """The experiment: climb `altitude_m`, steps of `amplitude` (m/s, rad/s in yaw), `pre_s`/`hold_s`/`post_s`."""

    altitude_m: float = 2.0
    amplitude: float = 0.5
    pre_s: float = 1.5
    hold_s: float = 4.0
    post_s: float = 2.0


async def identify_vehicle(url: str, axes: Sequence[str], *, altitude_m: float = 2.0, amplitude: float = 0.5,
                           pre_s: float = 1.5, hold_s: float = 4.0, post_s: float = 2.0,
                           connect_timeout_s: float = 15.0, signing_key: Path | None = None,
                           require_signing: bool = False, profile: AutopilotProfile = PX4,
                           yes_it_flies: bool = False, progress: Progress | None = None) -> list[AxisFit]:
    """Confirm, preflight, fly the step experiments over MAVLink and fit each axis (module doc).

    ``yes_it_flies``: the operator's `--yes-it-flies` (else only the bundled simulator on a loopback link
    flies); ``signing_key``/``require_signing`` as for `run`; ``profile``: the autopilot family.

    Raises:
        NotConfirmed: no ``yes_it_flies`` and not the bundled simulator (before anything flies).
        SigningKeyError: the key file is unusable (before any socket is opened).
        PreflightRefused: a preflight check refused (nothing armed).
        FlightEnded: a takeover, a failsafe or a lost link; nothing was sent after it.
        gcs.link.LinkError: connection, command or time-out failures.
        IdentificationError: a response that cannot be fitted (the vehicle landed).
    """
    if not yes_it_flies and not link_is_loopback(url):
        raise NotConfirmed(confirmation_message(url, "not a loopback link, so not the bundled simulator"))
    plan = StepPlan(altitude_m, amplitude, pre_s, hold_s, post_s)
    say = progress if progress is not None else Progress(live=False)
    link = link_signing_options(signing_key, require_signing)
    async with await MavConnection.open(url, **link) as conn:
        vehicle = Vehicle(conn, profile=profile)
        facts = VehicleFacts()
        remove = conn.add_listener(facts.handle, FACT_TYPES)
        try:
            sysid, compid = await vehicle.discover(timeout_s=connect_timeout_s)
            say.say(f"autopilot: system {sysid} component {compid}")
            if not yes_it_flies and not await bundled_simulator(vehicle):
                raise NotConfirmed(confirmation_message(url, "the autopilot does not identify as the bundled "
                                                             "simulator (AUTOPILOT_VERSION)"))
            params = await run_preflight(vehicle, profile, facts, say)
            await vehicle.wait_until(lambda s: not math.isnan(s.position_t_s), connect_timeout_s, "local position")
            with contextlib.suppress(LinkError):  # a vehicle may refuse: its default rate is used
                await vehicle.set_message_rate(dialect.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50.0)
            loss_s = params.get(profile.param_name(ParamKey.OFFBOARD_LOSS_TIMEOUT), 1.0)
            async with FlightGuard(vehicle, offboard_loss_s=loss_s) as guard:
                return await _fly(vehicle, guard, axes, plan, say)
        finally:
            remove()
            vehicle.stop_setpoints()
            vehicle.close()


async def _fly(vehicle: Vehicle, guard: FlightGuard, axes: Sequence[str], plan: StepPlan,
               say: Progress) -> list[AxisFit]:
    """Take off, one step per axis, land: the GCS's own landing unless the flight ended (guard)."""
    fits: list[AxisFit] = []
    try:
        await _take_off(vehicle, guard, plan.altitude_m, say)
        for i, axis in enumerate(axes, 1):
            say.step(axis, i, len(axes), plan.amplitude, plan.hold_s)
            fit = await _step(vehicle, guard, axis, plan, f"axis {axis} ({i}/{len(axes)})", say)
            say.fitted(fit, i, len(axes))
            fits.append(fit)
    finally:
        if guard.ended is None and vehicle.state.armed:  # we still fly it: land (never after a takeover)
            await _land(vehicle, guard, say)
    return fits


async def _step(vehicle: Vehicle, guard: FlightGuard, axis: str, plan: StepPlan, name: str,
                say: Progress) -> AxisFit:
    exp = StepExperiment(axis, amplitude=plan.amplitude, pre_s=plan.pre_s, hold_s=plan.hold_s, post_s=plan.post_s)
    t0 = vehicle.state.position_t_s
    exp.start(t0)
    total = plan.pre_s + plan.hold_s + plan.post_s
    while not exp.done(t := vehicle.state.position_t_s):
        cmd = exp.command(t)
        guard.setpoint(cmd[:3], float(cmd[3]))
        v = body_velocity(vehicle.state)
        exp.record(t, v)
        i = AXES.index(axis)
        say.status(f"{name}: {t - t0:4.1f}/{total:.1f} s, command {cmd[i]:+.2f}, measured {v[i]:+.2f}")
        await _next_sample(vehicle)
    return exp.fit()


async def _take_off(vehicle: Vehicle, guard: FlightGuard, altitude_m: float, say: Progress) -> None:
    """External control, arm, climb `altitude_m` above where the vehicle stands (the setpoint always streaming)."""
    z0 = vehicle.state.altitude_m
    zero = [0.0, 0.0, 0.0]
    # the autopilot wants a live setpoint stream before it grants external control
    t_ready = vehicle.state.position_t_s + vehicle.profile.setpoints.stream_before_external_s
    say.say(f"streaming zero velocity, then {vehicle.profile.mode_name(FlightMode.EXTERNAL)} and arm")
    while vehicle.state.position_t_s < t_ready:
        guard.setpoint(zero)
        await _next_sample(vehicle)
    guard.commanding(FlightMode.EXTERNAL)
    await _streaming(guard, zero, vehicle.set_mode(FlightMode.EXTERNAL))
    await _streaming(guard, zero, _reported(vehicle, lambda s: s.mode == FlightMode.EXTERNAL, "external control"))
    guard.check()
    await _streaming(guard, zero, vehicle.arm())
    await _streaming(guard, zero, _reported(vehicle, lambda s: s.armed, "armed"))
    guard.armed_by_us()
    say.say(f"armed in {vehicle.state.mode_name or vehicle.state.mode}; climbing {altitude_m:.1f} m")
    t_climb = vehicle.state.position_t_s
    deadline = t_climb + 10.0 + 3.0 * altitude_m / _CLIMB_M_S
    while vehicle.state.altitude_m < z0 + altitude_m:
        if vehicle.state.position_t_s > deadline:
            msg = f"identify: the climb to {altitude_m:.1f} m took longer than {deadline - t_climb:.0f} s"
            raise IdentificationError(msg)
        guard.setpoint([0.0, 0.0, _CLIMB_M_S])
        say.status(f"climbing: {vehicle.state.altitude_m - z0:4.2f}/{altitude_m:.1f} m")
        await _next_sample(vehicle)


async def _streaming(guard: FlightGuard, velocity: list[float], awaitable: Awaitable[T]) -> T:
    """Await a command or a wait while the setpoint keeps being refreshed (the proxy's dead-man is 0.5 s)."""
    async def refresh() -> None:
        with contextlib.suppress(FlightEnded):  # the guard stopped the stream: refresh no more
            while True:
                guard.setpoint(velocity)
                await asyncio.sleep(_REFRESH_S)

    keep = asyncio.create_task(refresh(), name="identify-setpoint-refresh")
    try:
        return await awaitable
    finally:
        keep.cancel()


async def _reported(vehicle: Vehicle, predicate: Callable[[VehicleState], bool], what: str) -> None:
    """The vehicle's telemetry shows `what` within `_MODE_WAIT_S` (else `IdentificationError`)."""
    try:
        await vehicle.wait_until(predicate, _MODE_WAIT_S, what)
    except LinkTimeout:  # the guard's link watch ends a silent link first: the vehicle did not do it
        msg = f"identify: the vehicle did not report {what} within {_MODE_WAIT_S:g} s of the command"
        raise IdentificationError(msg) from None


async def _land(vehicle: Vehicle, guard: FlightGuard, say: Progress, attempts: int = 3) -> None:
    """Zero velocity, MAV_CMD_NAV_LAND (asked again when a busy link loses every ack of one round), disarm."""
    guard.setpoint([0.0, 0.0, 0.0])
    say.say("landing")
    guard.commanding(FlightMode.LAND)
    for k in range(attempts):
        try:
            await vehicle.land()
            break
        except CommandTimeout:
            if k == attempts - 1:
                raise
    vehicle.stop_setpoints()
    await vehicle.wait_until(lambda s: not s.armed, 60.0, "disarm after landing")
    say.say("landed and disarmed")


async def _next_sample(vehicle: Vehicle, timeout_s: float = _SAMPLE_WAIT_S) -> None:
    t_prev = vehicle.state.position_t_s
    try:
        await vehicle.wait_until(lambda s: s.position_t_s > t_prev, timeout_s, "next LOCAL_POSITION_NED")
    except LinkTimeout:  # the guard's link watch ends a silent link first: the position alone is stale
        msg = f"identify: no LOCAL_POSITION_NED for {timeout_s:g} s while the autopilot is heard"
        raise IdentificationError(msg) from None


def body_velocity(state: VehicleState) -> tuple[float, float, float, float]:
    """(vx, vy, vz) in the yaw-rotated body frame and the yaw rate, from ENU telemetry."""
    c, s = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
    v = state.velocity_enu_m_s
    return (float(c * v[0] + s * v[1]), float(-s * v[0] + c * v[1]), float(v[2]),
            float(state.body_rates_flu_rad_s[2]))

