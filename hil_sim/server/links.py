"""The simulator's links: what one link holds and how frames leave on it (packing, PX4's rate limiter).

Split from `hil_sim.server.server` (which owns the loop): a `LinkInfo` per transport, whole frames packed
into as few writes as possible, and the per-link rate limiter's decision made before encoding.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from aerocommon.transport import Transport
from aerocommon.transport.packing import pack_frames
from hil_sim.server.link_rate import LinkRateLimiter
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec

__all__ = ["LinkInfo", "Outbox", "drop_partial_frame", "encode_limited", "send_packed"]


@dataclass(slots=True)
class LinkInfo:
    """One MAVLink link of the server: its transport, codec and a printable description."""

    name: str
    transport: Transport
    codec: MavCodec
    datagrams: bool = False  # UDP: every datagram holds whole frames
    limiter: LinkRateLimiter | None = None  # PX4's rate limiter for the link's data rate (sim.realism.link)
    trusted: bool = False  # the serial pty stands for USB: MAV_SIGN_CFG=1 accepts unsigned there

    @property
    def local_address(self) -> tuple[str, int] | None:
        addr = getattr(self.transport, "local_address", None)
        return addr if isinstance(addr, tuple) else None


def send_packed(link: LinkInfo, frames: list[bytes]) -> None:
    """Send whole frames back to back: one write on a stream, datagrams of <= DATAGRAM_BYTES on UDP
    (a frame never spans datagrams; MAVLink readers take several frames per datagram)."""
    if not frames:
        return
    if not link.datagrams:
        link.transport.send(b"".join(frames))
        return
    for datagram in pack_frames(frames):
        link.transport.send(datagram)


class Outbox:
    """Encoded frames whose write waits for the next frames of the same link (one write instead of two).

    In lockstep the last autopilot tick of a grant and the echo that ends it are flushed back to
    back: holding the tick's frames until the echo puts both in one datagram (issue 16: one send and
    one receive fewer per tick). Only the write moves: encoding, sequence numbers, rate-limiter and
    fault decisions happen when they did. The holder must ``release()`` before anything else can
    run or write (an await, a direct send), so every reader sees the same bytes in the same order.
    """

    def __init__(self) -> None:
        self._held: dict[int, tuple[LinkInfo, list[bytes]]] = {}

    def send(self, link: LinkInfo, frames: list[bytes], *, hold: bool = False) -> None:
        """Write the link's held frames and ``frames`` (or hold them all when ``hold``)."""
        held = self._held.pop(id(link), None)
        if held is not None:
            frames = held[1] + frames
        if hold:
            if frames:
                self._held[id(link)] = (link, frames)
        else:
            send_packed(link, frames)

    def release(self) -> None:
        """Write everything held."""
        if self._held:
            held, self._held = self._held, {}
            for link, frames in held.values():
                send_packed(link, frames)


def drop_partial_frame(codec: MavCodec) -> None:
    """Before a new UDP datagram: a partial frame left by the previous one is garbage (a frame never
    spans datagrams), so drop it instead of letting it swallow the next, valid frames."""
    m = codec.mav
    if len(m.buf) - m.buf_index > 0:
        codec.stats.bad_frames += 1
        m.buf = bytearray()
        m.buf_index = 0
        m.expected_length = mav.HEADER_LEN_V1 + 2


def encode_limited(link: LinkInfo, msg: Any, t: float, intervals: dict[int, float]) -> bytes | None:
    """The encoded frame for ``link``, or None when its rate limiter decimates this stream message."""
    lim = link.limiter
    if lim is None:
        return link.codec.encode(msg)
    msg_id = msg.get_msgId()
    if getattr(msg, "_ug_stream", False) and not lim.admit(t, msg_id, intervals.get(msg_id)):
        return None  # decided before encoding: a dropped message uses no sequence number
    frame = link.codec.encode(msg)
    lim.record(msg_id, len(frame))
    return frame
