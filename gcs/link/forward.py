"""`--forward URL`: relay the vehicle's link to a second ground station, both ways (a small mavlink-router).

QGroundControl (or any GCS) on the forward link sees the vehicle as if it were connected to it: every
frame that arrives on our vehicle link is written, byte for byte, to the forward link, and every valid
frame from the forward link is written, byte for byte, to the vehicle link. Frames keep their sender's
system/component, sequence number and signature: we never re-sign another station's frames (on a link
that requires signing the vehicle then drops them, which is the point of signing). Our own frames are
forwarded too, so the other station sees what we command.

What the other station sends passes through our parser first (a frame is relayed only whole and
valid) and each message is handed to ``observer``: the takeover watch sees QGroundControl's commands
directly, the strongest evidence that another station took the vehicle.

Typical use: `aerograsp run ... --connect serial:///dev/ttyACM0:921600 --forward udpout:192.168.1.20:14550`
(QGroundControl listens on UDP 14550).
"""

from __future__ import annotations

from collections.abc import Callable

from aerocommon.transport.transport import Transport
from aerocommon.transport.transports import open_transport
from aerocommon.transport.udp import UdpTransport
from gcs.link.connection import MavConnection
from mavlink_dialect.codec import MavCodec, MAVLinkMessage

__all__ = ["Forwarder"]


class Forwarder:
    """Relays frames between ``conn`` (the vehicle link) and a second transport."""

    def __init__(self, conn: MavConnection, transport: Transport,
                 observer: Callable[[MAVLinkMessage], object] | None = None) -> None:
        self.conn = conn
        self.transport = transport
        self.observer = observer
        # parses the other station's frames only to relay them whole; its ids are never used to send
        self._codec = MavCodec(conn.codec.system_id, conn.codec.component_id)
        self.to_vehicle = 0  # frames relayed each way
        self.to_station = 0
        self._remove: Callable[[], None] | None = None

    @classmethod
    async def open(cls, conn: MavConnection, url: str,
                   observer: Callable[[MAVLinkMessage], object] | None = None) -> Forwarder:
        """Open the forward link ``url`` and start relaying (raises TransportError / LinkUrlError)."""
        return cls(conn, await open_transport(url), observer).start()

    def start(self) -> Forwarder:
        self._remove = self.conn.add_listener(self._from_vehicle)
        self.conn.outbox.observers.append(self._from_us)
        self.transport.receive_with(self._from_station)
        return self

    async def aclose(self) -> None:
        if self._remove is not None:
            self._remove()
            self._remove = None
        if self._from_us in self.conn.outbox.observers:
            self.conn.outbox.observers.remove(self._from_us)
        self.transport.receive_with(None)
        await self.transport.aclose()

    def _from_vehicle(self, msg: MAVLinkMessage) -> None:
        if not self.transport.closed:
            self.transport.send(bytes(msg.get_msgbuf()))
            self.to_station += 1

    def _from_us(self, msg: MAVLinkMessage) -> None:
        buf = msg.get_msgbuf()  # set by pack() when the outbox encoded it
        if buf and not self.transport.closed:
            self.transport.send(bytes(buf))
            self.to_station += 1

    def _from_station(self, data: bytes) -> None:
        for msg in self._codec.feed(data, whole_frames=isinstance(self.transport, UdpTransport)):
            if self.observer is not None:
                self.observer(msg)
            if not self.conn.transport.closed:
                self.conn.transport.send(bytes(msg.get_msgbuf()))
                self.to_vehicle += 1
