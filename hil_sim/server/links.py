"""The simulator's links: opening them, what one link holds and how frames leave on it.

`hil_sim.server.server` owns the loop; this is the wire below it: `open_links` opens PX4 SITL's default
UDP pair or the given URLs (plus a pty), a `LinkInfo` per transport, whole frames packed into as few
writes as possible (`Outbox`), the per-link rate limiter's decision made before encoding, and the link
faults on the way out (`encode_for_links`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass

from aerocommon.transport import PtyTransport, Transport, UdpTransport, open_transport
from aerocommon.transport.packing import pack_frames
from aerocommon.transport.url import parse_link_url
from hil_sim.px4.outbox import Outgoing
from hil_sim.server.faults import LinkFaults
from hil_sim.server.link_rate import LinkRateLimiter
from hil_sim.server.signing import SimSigning
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec, MAVLinkMessage

__all__ = ["DEFAULT_LINKS", "LinkInfo", "Outbox", "drop_partial_frame", "encode_for_links", "encode_limited",
           "open_links", "send_packed"]

# (bind port, send-to port) of PX4 SITL instance 0: the onboard/API link and the GCS link.
DEFAULT_LINKS = ((14580, 14540), (18570, 14550))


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
        addr = getattr(self.transport, "local_address", None)  # only socket transports have one
        return addr if isinstance(addr, tuple) else None


async def open_links(listen: Sequence[str], *, serial_pty: bool, signing: SimSigning, system_id: int,
                     data_rate_b_s: float | None) -> tuple[list[LinkInfo], str | None]:
    """Open the links (PX4 SITL's defaults without ``listen``) and the pty; return them and the pty's device.

    ``data_rate_b_s``: PX4's rate limiter on every link (``sim.realism.link``; None: unlimited). When a
    link fails to open, the ones opened before it are closed and the error is raised.
    """
    links: list[LinkInfo] = []
    pty_device: str | None = None
    try:
        t: Transport
        if not listen:
            for bind, peer in DEFAULT_LINKS:
                t = await UdpTransport.open(local=("0.0.0.0", bind), remote=("127.0.0.1", peer), follow_sender=True)
                links.append(LinkInfo(f"udp bind :{bind} -> 127.0.0.1:{peer}", t, signing.codec(system_id), True))
        for url in listen:
            if url.startswith(("udpout:", "udpout://")):
                u = parse_link_url(url)
                t = await UdpTransport.open(remote=(u.host, u.port), follow_sender=True)
            else:
                t = await open_transport(url)
            links.append(LinkInfo(url, t, signing.codec(system_id), isinstance(t, UdpTransport)))
        if serial_pty:
            pty = await PtyTransport.open()
            pty_device = pty.device
            links.append(LinkInfo(f"serial pty {pty.device}", pty, signing.codec(system_id, trusted=True),
                                  trusted=True))
    except BaseException:
        for link in links:
            with contextlib.suppress(Exception):
                await link.transport.aclose()
        raise
    if data_rate_b_s is not None:
        for link in links:
            link.limiter = LinkRateLimiter(data_rate_b_s)
    return links, pty_device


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


def encode_limited(link: LinkInfo, out: Outgoing, t: float, intervals: dict[int, float]) -> bytes | None:
    """The encoded frame for ``link``, or None when its rate limiter decimates this stream message."""
    msg, lim = out.msg, link.limiter
    if lim is None:
        return link.codec.encode(msg)
    msg_id = msg.get_msgId()
    if out.stream and not lim.admit(t, msg_id, intervals.get(msg_id)):
        return None  # decided before encoding: a dropped message uses no sequence number
    frame = link.codec.encode(msg)
    lim.record(msg_id, len(frame))
    return frame


def encode_for_links(links: Sequence[LinkInfo], out: Sequence[Outgoing], t: float, intervals: dict[int, float],
                     faults: LinkFaults[MAVLinkMessage, tuple[LinkInfo, bytes]]) -> dict[int, list[bytes]]:
    """Each link's frames due now (by ``id(link)``): ``out`` through its rate limiter, then the link faults.

    Every message is encoded on every link at ``t`` (sequence numbers and limiter decisions as they happen);
    with faults configured, frames wait in ``faults``' downlink queue and what is due comes out.
    """
    for link in links:
        if link.limiter is not None:
            link.limiter.update_rate_mult(t, intervals)
    pending: dict[int, list[bytes]] = {id(link): [] for link in links}
    if faults.passthrough:
        for link in links:
            frames = pending[id(link)]
            for o in out:
                frame = encode_limited(link, o, t, intervals)
                if frame is not None:
                    frames.append(frame)
        return pending
    for o in out:
        for link in links:
            frame = encode_limited(link, o, t, intervals)
            if frame is not None:
                faults.downlink(t, (link, frame))
    for link, frame in faults.pop_downlink(t):
        pending[id(link)].append(frame)
    return pending
