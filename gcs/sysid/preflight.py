"""`aerograsp identify`'s gate before anything arms: the confirmation that it flies, and `aerograsp run`'s preflight.

Confirmation (`--yes-it-flies`). identify arms, takes off and flies velocity steps, so it asks for the
flag on every link except one to the bundled simulator, and it must know that before anything flies:
  1. a link that is not loopback (`link_is_loopback`: serial, any non-127/::1 address, udpin on 0.0.0.0)
     without the flag is refused before it is opened (`NotConfirmed`, exit 2: nothing is sent);
  2. on a loopback link (a vehicle can sit behind mavlink-router on 127.0.0.1, or the GCS runs on the
     companion computer) identify asks the autopilot for AUTOPILOT_VERSION and flies without the flag
     only when its uid2 is the bundled simulator's marker (`aerocommon.constants.BUNDLED_SIMULATOR_UID2`,
     which no real autopilot sends); otherwise `NotConfirmed`, before any parameter, mode or arm.
Preflight (`run_preflight`). The vehicle checks of `aerograsp run` (`gcs.flight.preflight.check_vehicle`
over the same `VehicleFacts` and failsafe parameters, a data-link-loss action required as over any
`--connect`) and the runner's offboard-loss-timeout rule (`PreflightReport.offboard_loss_problem`, limit
the mission default `vehicle.offboard_loss_timeout_s`). What needs a mission is left out: no obstacles
(no accuracy margin), no gripper, camera, frame anchoring or hover thrust. Lines print as `preflight: ...`,
refusals as `preflight REFUSED: ...`; any refusal raises `PreflightRefused` (exit 1, as `run`) before arming.
"""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress

from aerocommon.constants import BUNDLED_SIMULATOR_UID2
from aerocommon.transport.url import parse_link_url
from gcs.autopilot import AutopilotProfile, ParamKey
from gcs.flight.preflight import VEHICLE_PARAM_KEYS, VehicleFacts, check_vehicle
from gcs.link import LinkError
from gcs.mission.schema import Vehicle as VehicleSpec
from gcs.planner.observation import PreflightReport
from gcs.sysid.progress import Progress
from gcs.vehicle.proxy import Vehicle
from mavlink_dialect.codec import MAVLinkMessage, dialect

__all__ = ["NotConfirmed", "PreflightRefused", "bundled_simulator", "confirmation_message", "link_is_loopback",
           "run_preflight"]

_HEALTH_WAIT_S = 2.0  # as `run`: SYS_STATUS (1 Hz) or ESTIMATOR_STATUS must have come by then
_VERSION_WAIT_S = 2.0


class NotConfirmed(Exception):
    """identify would fly a vehicle that is not the bundled simulator without `--yes-it-flies` (exit 2)."""


class PreflightRefused(Exception):
    """A preflight check refused the flight (exit 1); nothing was armed."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("preflight refused: " + "; ".join(problems))


def link_is_loopback(url: str) -> bool:
    """Only this machine can be at the other end: a network URL whose host is a loopback address."""
    link = parse_link_url(url)
    if link.kind == "serial":
        return False
    if link.host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(link.host).is_loopback
    except ValueError:  # a host name: it may resolve anywhere
        return False


def confirmation_message(url: str, why: str) -> str:
    """What identify will do and how to confirm it (the refusal's text)."""
    return (f"--connect {url}: {why}. identify FLIES the vehicle: it arms, switches to external control "
            "(PX4 OFFBOARD), takes off to about 2 m, flies a velocity step of 0.5 m/s (0.5 rad/s in yaw) on each "
            "axis (about 2 m on each of x, y and z, a turn in yaw), then lands. With clear airspace and a safety "
            f"pilot ready to take over, confirm with: aerograsp identify --connect {url} --yes-it-flies")


async def bundled_simulator(vehicle: Vehicle, timeout_s: float = _VERSION_WAIT_S) -> bool:
    """The autopilot says it is the bundled simulator (AUTOPILOT_VERSION.uid2 is its marker)."""
    got = asyncio.Event()
    seen: list[MAVLinkMessage] = []
    target = (vehicle.target.system_id, vehicle.target.component_id)

    def on_version(msg: MAVLinkMessage) -> None:
        if (msg.get_srcSystem(), msg.get_srcComponent()) == target:
            seen.append(msg)
            got.set()

    remove = vehicle.conn.add_listener(on_version, ("AUTOPILOT_VERSION",))
    try:
        with contextlib.suppress(LinkError):  # a refusal or no answer: not the simulator
            await vehicle.request_message(dialect.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            with contextlib.suppress(TimeoutError):
                async with vehicle.conn.timeout(timeout_s):
                    await got.wait()
    finally:
        remove()
    return any(tuple(getattr(m, "uid2", ())) == BUNDLED_SIMULATOR_UID2 for m in seen)


async def run_preflight(vehicle: Vehicle, profile: AutopilotProfile, facts: VehicleFacts,
                        progress: Progress) -> dict[str, float]:
    """Read and judge the vehicle (module doc); print every line; the parameters read.

    Raises:
        PreflightRefused: any problem (nothing has been armed or commanded).
    """
    params: dict[str, float] = {}
    for key in (*VEHICLE_PARAM_KEYS, ParamKey.OFFBOARD_LOSS_TIMEOUT):
        with contextlib.suppress(LinkError, KeyError):
            name = profile.param_name(key)
            params[name] = float((await vehicle.get_param(name)).value)
    with contextlib.suppress(LinkError):
        await vehicle.wait_until(lambda _: "SYS_STATUS" in facts.types or "ESTIMATOR_STATUS" in facts.types,
                                 _HEALTH_WAIT_S, "SYS_STATUS or ESTIMATOR_STATUS")
    problems, lines = check_vehicle(facts, params, profile, datalink_action_required=True, obstacle_margin_m=None)
    limit_s = VehicleSpec().offboard_loss_timeout_s  # the mission's default: identify has no mission
    loss = PreflightReport(link_ok=True, params=params).offboard_loss_problem(profile, limit_s)
    name = profile.param_name(ParamKey.OFFBOARD_LOSS_TIMEOUT)
    lines.insert(0, f"{name} = {params[name]:g} s" if name in params else f"{name}: not readable")
    if loss is not None:
        problems.insert(0, loss)
    for line in lines:
        progress.line(f"preflight: {line}")
    for problem in problems:
        progress.line(f"preflight REFUSED: {problem}")
    if problems:
        raise PreflightRefused(problems)
    return params
