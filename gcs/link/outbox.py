"""The send side of a MavConnection: encode, write or hold, log (no asyncio).

Each message is encoded by the codec (sequence number, signature), written to the transport at once
or kept while sends are held, and written to the tlog. Held frames (lockstep: one tick's setpoint,
commands and time grant) go out together on `release`, packed into writes of whole frames
(`aerocommon.transport.packing.pack_frames`), so the simulator gets one datagram instead of one each.
`link_bytes` counts what we put on the link (`gcs.link.radio` measures our uplink rate with it).
"""

from __future__ import annotations

from collections.abc import Callable

from aerocommon.transport.packing import pack_frames
from aerocommon.transport.transport import Transport
from gcs.link.tlog import TlogWriter
from mavlink_dialect.codec import MavCodec, MAVLinkMessage, dialect

__all__ = ["Outbox"]

_LOCKSTEP_ID = dialect.MAVLINK_MSG_ID_UG_SIM_LOCKSTEP  # the simulator's clock: never on a vehicle's link


class Outbox:
    """Encodes and sends frames on one transport; holds them between `hold` and `release`."""

    def __init__(self, codec: MavCodec, transport: Transport, tlog: TlogWriter | None) -> None:
        self.codec = codec
        self.transport = transport
        self.tlog = tlog
        self._held: list[bytes] | None = None  # frames kept since hold()
        self.observers: list[Callable[[MAVLinkMessage], object]] = []  # see each message sent (must not raise)
        # bytes of every frame sent but the lockstep grants (the simulator takes those off its wire)
        self.link_bytes = 0

    @property
    def holding(self) -> bool:
        return self._held is not None

    def send(self, msg: MAVLinkMessage) -> bytes:
        """Encode ``msg``, write (or hold) the frame and log it; return the frame."""
        frame = self.codec.encode(msg)
        if msg.get_msgId() != _LOCKSTEP_ID:
            self.link_bytes += len(frame)
        if self._held is not None:
            self._held.append(frame)
        else:
            self.transport.send(frame)
        if self.tlog is not None:
            self.tlog.write(frame)
        for observe in self.observers:
            observe(msg)
        return frame

    def hold(self) -> None:
        """Keep the frames sent from now on until `release` (idempotent)."""
        if self._held is None:
            self._held = []

    def release(self, *, write: bool = True) -> None:
        """Stop holding; write the held frames in order, packed (``write=False`` drops them)."""
        held, self._held = self._held, None
        if not held or not write:
            return
        for chunk in pack_frames(held):
            self.transport.send(chunk)
