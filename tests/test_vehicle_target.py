"""Issue 13 item 5: the GCS flies the autopilot, not whoever sends a HEARTBEAT first (real UDP)."""

from __future__ import annotations

import asyncio

import pytest

from aerocommon.px4 import Px4Mode
from gcs.link import LinkTimeout, MavConnection, UdpTransport, open_transport
from gcs.vehicle.proxy import Vehicle
from mavlink_dialect.codec import dialect


def _px4_heartbeat(conn: MavConnection):  # type: ignore[no-untyped-def]
    return conn.mav.heartbeat_encode(dialect.MAV_TYPE_HEXAROTOR, dialect.MAV_AUTOPILOT_PX4,
                                     dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Px4Mode.POSCTL.custom_mode,
                                     dialect.MAV_STATE_STANDBY)


async def _fly_with_peers(peers: list[tuple[int, int, bool]], target_system: int | None = None,
                          timeout_s: float = 3.0) -> tuple[tuple[int, int], Vehicle, list[MavConnection]]:
    """Peers (sysid, compid, is_autopilot) send heartbeats at 10 Hz to one GCS; returns what it targets."""
    gcs_t = await open_transport("udpin:127.0.0.1:0")
    conns = []
    for sysid, compid, ap in peers:
        t = await UdpTransport.open(local=("127.0.0.1", 0), remote=gcs_t.local_address)
        kw = {} if not ap else {"mav_type": dialect.MAV_TYPE_HEXAROTOR, "autopilot": dialect.MAV_AUTOPILOT_PX4}
        c = MavConnection(t, system_id=sysid, component_id=compid, heartbeat_rate_hz=10, **kw)
        if ap:
            c._hb_factory = lambda c=c: _px4_heartbeat(c)  # noqa: SLF001 - a PX4-like heartbeat with a mode
        c.start()
        conns.append(c)
    gcs = MavConnection(gcs_t)
    gcs.start()
    vehicle = Vehicle(gcs)
    try:
        found = await vehicle.discover(timeout_s=timeout_s, target_system=target_system)
    finally:
        pass
    return found, vehicle, [gcs, *conns]


async def _close(conns: list[MavConnection]) -> None:
    for c in conns:
        await c.aclose()


class TestTargetVehicle:
    async def test_that_the_first_autopilot_heartbeat_is_the_target_not_another_gcs(self) -> None:
        found, vehicle, conns = await _fly_with_peers([(200, 190, False), (7, 1, True)])
        try:
            assert found == (7, 1)
            assert vehicle.target.system_id == 7 and vehicle.tracker.system_id == 7
            assert vehicle.state.heartbeats >= 1 and vehicle.state.autopilot == dialect.MAV_AUTOPILOT_PX4
            assert conns[0].peer_system_id == 7  # link loss is judged on its heartbeat only
        finally:
            await _close(conns)

    async def test_that_target_system_picks_one_of_two_autopilots(self) -> None:
        found, vehicle, conns = await _fly_with_peers([(3, 1, True), (9, 1, True)], target_system=9)
        try:
            assert found == (9, 1)
            seen = vehicle.state.heartbeats
            await asyncio.sleep(0.35)
            assert vehicle.state.heartbeats > seen  # its own heartbeats keep coming: only system 9 counts
            assert vehicle.target.system_id == 9
        finally:
            await _close(conns)

    async def test_that_no_autopilot_is_a_link_timeout_naming_the_system(self) -> None:
        with pytest.raises(LinkTimeout, match="system 5"):
            await _fly_with_peers([(200, 190, False)], target_system=5, timeout_s=0.5)
