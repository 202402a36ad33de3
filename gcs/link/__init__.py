"""The GCS's MAVLink link: the connection, heartbeats, commands, setpoint streams, signing, tlog, time sync.

The byte transports and URLs live in the neutral layer (`aerocommon.transport`) and are re-exported
here; the simulator uses those and `mavlink_dialect` directly, never this package. Stable API::

    from gcs.link import MavConnection, open_transport, UdpTransport, ...

    # from a URL (udpin:/udpout:/tcp:/tcpin:/DEVICE:BAUD, MAVSDK :// forms too)
    async with await MavConnection.open("udpin://0.0.0.0:14540") as conn:
        hb = await conn.wait_heartbeat(timeout_s=10)
        conn.send(conn.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        ack = await conn.wait_for("COMMAND_ACK", is_arm_ack, timeout_s=0.5)  # predicate(msg) -> bool
        async for msg in conn.messages(["ATTITUDE", "LOCAL_POSITION_NED"]): ...
        async for ev in conn.events(): ...          # PeerConnected / LinkLost / LinkRecovered
        conn.stats                                  # LinkStats snapshot

    # on a transport you opened, e.g. a peer in a test (tests/test_vehicle_commands.py)
    t = await UdpTransport.open(local=("127.0.0.1", 0), remote=("127.0.0.1", 14540))
    conn = MavConnection(t, system_id=1, component_id=1, heartbeat_rate_hz=10)

Rooms: `connection` (lifecycle, clock, stats) with `dispatch` (who hears a message) and `outbox`
(encode, hold, log); `heartbeat`, `sequence`, `timebase` (lockstep time-outs), `watchdog`, `radio` (a
telemetry radio's RADIO_STATUS: saturated or not) are sans-IO rules; `commands` (COMMAND_LONG with ack/retry), `setpoints` + `streamer` (ENU setpoints, dead-man),
`signing_options`, `tlog`, `timesync`; `testing` (in-memory link, fake clock) for tests.

Transport interface: ``send(bytes)`` (never blocks; drops and counts when it cannot),
``await recv() -> bytes`` (raises LinkClosed when closed), ``await aclose()``.
"""

from aerocommon.px4 import mav_cmd_name, mav_result_name
from aerocommon.transport.transport import Transport, TransportStats
from aerocommon.transport.transports import (
    FdTransport,
    PtyTransport,
    SerialTransport,
    TcpServerTransport,
    TcpTransport,
    UdpTransport,
    open_transport,
)
from aerocommon.transport.url import ACCEPTED_FORMS, LinkUrl, parse_link_url
from gcs.link.commands import send_command_long
from gcs.link.connection import LinkStats, MavConnection, Subscription
from gcs.link.errors import (
    CommandError,
    CommandRejected,
    CommandTimeout,
    LinkClosed,
    LinkError,
    LinkTimeout,
    LinkUrlError,
    ParamError,
    TransportError,
)
from gcs.link.events import LinkEvent, LinkLost, LinkRecovered, PeerConnected
from gcs.link.heartbeat import HeartbeatMonitor, HeartbeatSchedule
from gcs.link.setpoints import Target, attitude_thrust_msg, velocity_body_msg, velocity_enu_msg
from gcs.link.streamer import SetpointStream, SetpointStreamer
from gcs.link.tlog import TlogWriter, use_dialect_in_mavutil

__all__ = [
    "ACCEPTED_FORMS", "CommandError", "CommandRejected", "CommandTimeout", "FdTransport",
    "HeartbeatMonitor", "HeartbeatSchedule", "LinkClosed", "LinkError", "LinkEvent", "LinkLost",
    "LinkRecovered", "LinkStats", "LinkTimeout", "LinkUrl", "LinkUrlError", "MavConnection", "ParamError",
    "PeerConnected", "PtyTransport", "SerialTransport", "Subscription", "TcpServerTransport",
    "TcpTransport", "TlogWriter", "Transport", "TransportError", "TransportStats", "UdpTransport",
    "open_transport", "parse_link_url", "use_dialect_in_mavutil",
    "mav_cmd_name", "mav_result_name", "send_command_long", "Target", "attitude_thrust_msg",
    "velocity_body_msg", "velocity_enu_msg", "SetpointStream", "SetpointStreamer",
]
