"""Identity on a shared MAVLink network: not QGroundControl's ids by default, onboard identity, acks not stolen.

The real-socket test runs the simulator (real pybullet, real UDP on 127.0.0.1) with two links, one GCS on
each; the simulator, like a broadcast radio network, sends every COMMAND_ACK on every link, so each GCS
sees the other's acks and must take only those addressed to its system *and* component.
"""

from __future__ import annotations

import asyncio

import pytest

from gcs.link import CommandRejected, MavConnection, send_command_long
from gcs.link.identity import GROUND_STATION, ONBOARD, QGROUNDCONTROL, IdentityError, identity_from_args
from gcs.link.testing import MemoryLink
from hil_sim.server.server import SimServer
from mavlink_dialect.codec import MavCodec, dialect


def test_that_the_default_identity_is_not_qgroundcontrols() -> None:
    ident = identity_from_args()
    assert ident == GROUND_STATION
    assert (ident.system_id, ident.component_id) == (245, 190)  # MAVSDK's ground station
    assert (ident.system_id, ident.component_id) != (QGROUNDCONTROL.system_id, QGROUNDCONTROL.component_id)
    conn = MavConnection(MemoryLink.pair()[0], heartbeat_rate_hz=None, peer_timeout_s=None)
    assert (conn.codec.system_id, conn.codec.component_id) == (245, 190)


def test_that_onboard_speaks_as_the_vehicles_companion_computer() -> None:
    ident = identity_from_args(onboard=True, vehicle_system_id=7)
    assert (ident.system_id, ident.component_id, ident.mav_type) == (7, 191, dialect.MAV_TYPE_ONBOARD_CONTROLLER)
    assert ONBOARD.component_id == dialect.MAV_COMP_ID_ONBOARD_COMPUTER
    assert identity_from_args(200, 42).link_options() == {"system_id": 200, "component_id": 42,
                                                            "mav_type": dialect.MAV_TYPE_GCS}


@pytest.mark.parametrize(("sysid", "compid", "match"), [(0, None, "--system-id must be 1..255 .got 0"),
                                                        (256, None, "got 256"), (None, 0, "--component-id"),
                                                        (1, 1, "autopilot's own identity")])
def test_that_bad_ids_are_refused_with_the_flag_and_value(sysid: int | None, compid: int | None, match: str) -> None:
    with pytest.raises(IdentityError, match=match):
        identity_from_args(sysid, compid)


def test_that_onboard_counts_its_autopilots_heartbeat_not_its_own_systems_gripper() -> None:
    conn = MavConnection(MemoryLink.pair()[0], heartbeat_rate_hz=None, peer_timeout_s=None,
                         **identity_from_args(onboard=True).link_options())
    vehicle, gripper = MavCodec(1, 1), MavCodec(1, 25)
    assert conn._is_peer_heartbeat(conn.codec.feed(vehicle.encode(vehicle.mav.heartbeat_encode(
        dialect.MAV_TYPE_HEXAROTOR, dialect.MAV_AUTOPILOT_PX4, 0, 0, 3)))[0])
    assert not conn._is_peer_heartbeat(conn.codec.feed(gripper.encode(gripper.mav.heartbeat_encode(
        dialect.MAV_TYPE_GRIPPER, dialect.MAV_AUTOPILOT_INVALID, 0, 0, 3)))[0])


async def test_that_two_gcs_clients_on_one_simulator_do_not_steal_each_others_acks() -> None:
    srv = SimServer(listen=["udpin:127.0.0.1:0", "udpin:127.0.0.1:0"], camera_port=None, speed=2.0)
    await srv.start()
    try:
        # same system id, different components: only the component tells the acks apart
        a = MavConnection(await _open(srv, 0), system_id=245, component_id=190)
        b = MavConnection(await _open(srv, 1), system_id=245, component_id=191)
        async with a, b:
            await asyncio.gather(a.wait_heartbeat(timeout_s=10), b.wait_heartbeat(timeout_s=10))
            for _ in range(5):
                # b asks for a message the vehicle cannot build (UNSUPPORTED), a right after for one it can:
                # b's ack arrives first on both links
                got_b, got_a = await asyncio.gather(
                    send_command_long(b, 1, 1, dialect.MAV_CMD_REQUEST_MESSAGE, [60000], timeout_s=1.0),
                    send_command_long(a, 1, 1, dialect.MAV_CMD_REQUEST_MESSAGE,
                                      [dialect.MAVLINK_MSG_ID_AUTOPILOT_VERSION], timeout_s=1.0),
                    return_exceptions=True)
                assert isinstance(got_b, CommandRejected) and "UNSUPPORTED" in str(got_b)
                assert not isinstance(got_a, BaseException) and got_a.result == dialect.MAV_RESULT_ACCEPTED
                assert (got_a.target_system, got_a.target_component) == (245, 190)
    finally:
        await srv.aclose()


async def _open(srv: SimServer, link: int):  # noqa: ANN202 - a transport
    from gcs.link import open_transport

    return await open_transport(f"udpout:127.0.0.1:{srv.udp_port(link)}")
