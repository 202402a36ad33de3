"""`--forward`: a second ground station sees the vehicle through the GCS, and its commands reach the vehicle.

Real sockets on 127.0.0.1: the simulator (one link, for the GCS), the GCS's MavConnection, its
Forwarder to a UDP socket standing for QGroundControl (255/190, listening like QGC on a port of its own).
"""

from __future__ import annotations

import asyncio
import socket
import time

from gcs.flight.event_log import EventLog, LinkWatch
from gcs.link import MavConnection, open_transport
from gcs.link.forward import Forwarder
from hil_sim.server.server import SimServer
from mavlink_dialect.codec import MavCodec, MAVLinkMessage, dialect


def _qgc_socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


async def _recv_until(sock: socket.socket, codec: MavCodec, want: str, timeout_s: float = 5.0,
                      match: object = None) -> MAVLinkMessage:
    loop = asyncio.get_running_loop()
    deadline = time.monotonic() + timeout_s
    async with asyncio.timeout(timeout_s):
        while time.monotonic() < deadline:
            data, addr = await loop.sock_recvfrom(sock, 65535)
            sock.connect(addr)  # reply to the forwarder, as QGC does
            for m in codec.feed(data, whole_frames=True):
                if m.get_type() == want and (match is None or match(m)):  # type: ignore[operator]
                    return m
    raise TimeoutError(want)


async def test_that_qgroundcontrol_sees_the_vehicle_and_its_command_is_acked_and_observed() -> None:
    srv = SimServer(listen=["udpin:127.0.0.1:0"], camera_port=None, speed=2.0)
    await srv.start()
    qgc_sock, qgc = _qgc_socket(), MavCodec(255, 190)
    try:
        conn = MavConnection(await open_transport(f"udpout:127.0.0.1:{srv.udp_port(0)}"))
        async with conn:
            await conn.wait_heartbeat(timeout_s=10)
            watch = LinkWatch(conn, EventLog(None, time.monotonic), clock=time.monotonic, console=None).attach()
            fwd = await Forwarder.open(conn, f"udpout:127.0.0.1:{qgc_sock.getsockname()[1]}", observer=watch.on_foreign)
            hb = await _recv_until(qgc_sock, qgc, "HEARTBEAT", match=lambda m: m.get_srcSystem() == 1)
            assert hb.autopilot == dialect.MAV_AUTOPILOT_PX4
            ours = await _recv_until(qgc_sock, qgc, "HEARTBEAT", match=lambda m: m.get_srcSystem() == 245)
            assert ours.type == dialect.MAV_TYPE_GCS  # QGC sees us too
            qgc_sock.send(qgc.encode(qgc.mav.command_long_encode(1, 1, dialect.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0,
                                                                 0, 0, 0, 0, 0, 0, 0)))
            ack = await _recv_until(qgc_sock, qgc, "COMMAND_ACK", match=lambda m: m.target_system == 255)
            assert ack.command == dialect.MAV_CMD_NAV_RETURN_TO_LAUNCH  # the vehicle answered QGC itself
            assert fwd.to_vehicle >= 1 and fwd.to_station > 2
            a = watch.evidence.attribute(time.monotonic(), "AUTO_RTL", manual_mode=False)
            assert a.kind == "ground_station_takeover" and "system 255 component 190" in a.reason
            await fwd.aclose()
            watch.detach()
    finally:
        qgc_sock.close()
        await srv.aclose()
