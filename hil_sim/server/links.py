"""The simulator's links: opening them, what one link holds and how frames leave on it.

`hil_sim.server.server` owns the loop; this is the wire below it: `open_links` opens PX4 SITL's default
UDP pair or the given URLs (plus a pty), a `LinkInfo` per transport, whole frames packed into as few
writes as possible (`Outbox`), the per-link rate limiter's decision made before encoding, the link
faults on the way out (`encode_for_links`) and the wire's size both ways (`through_wire`, `uplink_due`,
:mod:`hil_sim.server.wire`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass, field

from aerocommon.transport import PtyTransport, Transport, UdpTransport, open_transport
from aerocommon.transport.packing import pack_frames
from aerocommon.transport.url import parse_link_url
from hil_sim.config.realism import LinkRealism
from hil_sim.px4.outbox import Outgoing
from hil_sim.server.faults import LinkFaults
from hil_sim.server.link_rate import LinkRateLimiter
from hil_sim.server.signing import SimSigning
from hil_sim.server.wire import RADIO_SYSTEM_ID, RadioStatus, SerialWire
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec, MAVLinkMessage

__all__ = ["DEFAULT_LINKS", "LinkInfo", "Outbox", "encode_for_links", "encode_limited",
           "encode_beside_wire", "forward", "open_links", "send_packed", "through_wire", "uplink_due"]

# (bind port, send-to port) of PX4 SITL instance 0: the onboard/API link, the GCS link and the onboard
# payload link (a companion computer's gripper node: `aerograsp gripper --connect udpin:0.0.0.0:14030`).
DEFAULT_LINKS = ((14580, 14540), (18570, 14550), (14280, 14030))


@dataclass(slots=True)
class LinkInfo:
    """One MAVLink link of the server: its transport, codec and a printable description."""

    name: str
    transport: Transport
    codec: MavCodec
    datagrams: bool = False  # UDP: every datagram holds whole frames
    limiter: LinkRateLimiter | None = None  # PX4's rate limiter for the link's data rate (sim.realism.link)
    trusted: bool = False  # the serial pty stands for USB: MAV_SIGN_CFG=1 accepts unsigned there
    wire_down: SerialWire[bytes] | None = None  # the wire's size (sim.realism.link radio/usb/custom)
    wire_up: SerialWire[MAVLinkMessage] | None = None
    radio: RadioStatus | None = None  # a SiK radio's RADIO_STATUS (kind radio)
    component_seq: dict[int, int] = field(default_factory=dict)  # other components' sequence numbers

    @property
    def local_address(self) -> tuple[str, int] | None:
        addr = getattr(self.transport, "local_address", None)  # only socket transports have one
        return addr if isinstance(addr, tuple) else None


async def open_links(listen: Sequence[str], *, serial_pty: bool, signing: SimSigning, system_id: int,
                     link_cfg: LinkRealism) -> tuple[list[LinkInfo], str | None]:
    """Open the links (PX4 SITL's defaults without ``listen``) and the pty; return them and the pty's device.

    ``link_cfg`` (``sim.realism.link``): PX4's rate limiter and the wire's size on every link (udp:
    unlimited). When a link fails to open, the ones opened before it are closed and the error is raised.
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
    rate, cap, buf = link_cfg.data_rate_b_s, link_cfg.capacity_b_s, link_cfg.buffer_b
    for link in links:
        if rate is not None:
            link.limiter = LinkRateLimiter(rate)
        if cap is not None and buf is not None:
            link.wire_down, link.wire_up = SerialWire(cap, buf), SerialWire(cap, buf)
            link.radio = RadioStatus() if link_cfg.kind == "radio" else None
    return links, pty_device


def through_wire(link: LinkInfo, t: float, frames: list[bytes]) -> list[bytes]:
    """The downlink frames that leave ``link``'s wire by ``t`` (``frames`` queue behind what waits; no wire:
    ``frames`` at once). A SiK radio adds its RADIO_STATUS to the same budget."""
    down, up = link.wire_down, link.wire_up
    if down is None or up is None:
        return frames
    if link.radio is not None and (status := link.radio.due(t, down, up.stats.dropped_frames)) is not None:
        frames = [*frames, status]
    for frame in frames:
        down.push(t, frame, len(frame))
    return down.pop(t)


def encode_beside_wire(link: LinkInfo, t: float, msg: MAVLinkMessage) -> bytes:
    """A frame that bypasses ``link``'s wire (the lockstep echo, the wall-clock HEARTBEAT): while frames
    still wait on the wire it repeats the last delivered frame's sequence number (a reader counts a
    repeat as out of order, not the waiting frames as lost)."""
    codec, down = link.codec, link.wire_down
    waiting = 0 if down is None else sum(1 for f in down.waiting(t) if f[0] != 0xFD or f[5] != RADIO_SYSTEM_ID)
    if waiting == 0:
        return codec.encode(msg)
    saved = codec.mav.seq
    codec.mav.seq = (saved - waiting - 1) % 256  # the last delivered frame's number
    try:
        return codec.encode(msg)
    finally:
        codec.mav.seq = saved


def uplink_due(links: Sequence[LinkInfo], t: float) -> list[MAVLinkMessage]:
    """Inbound messages whose last byte has crossed their link's wire by ``t`` (links in order)."""
    out: list[MAVLinkMessage] = []
    for link in links:
        if link.wire_up is not None:
            out.extend(link.wire_up.pop(t))
    return out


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


def encode_as_sender(link: LinkInfo, msg: MAVLinkMessage) -> bytes:
    """Encode ``msg`` on ``link`` as the component that sent it: the autopilot, or another component of
    the vehicle (the gripper: ``msg._src_component``) with a sequence of its own, as MAVLink wants."""
    comp = getattr(msg, "_src_component", None)
    if comp is None:
        return link.codec.encode(msg)
    m = link.codec.mav
    saved = (m.srcComponent, m.seq)
    m.srcComponent, m.seq = comp, link.component_seq.get(comp, 0)
    try:
        return link.codec.encode(msg)
    finally:
        link.component_seq[comp] = m.seq
        m.srcComponent, m.seq = saved


def encode_limited(link: LinkInfo, out: Outgoing, t: float, intervals: dict[int, float]) -> bytes | None:
    """The encoded frame for ``link``, or None when its rate limiter decimates this stream message."""
    msg, lim = out.msg, link.limiter
    if lim is None:
        return encode_as_sender(link, msg)
    msg_id = msg.get_msgId()
    if out.stream and not lim.admit(t, msg_id, intervals.get(msg_id)):
        return None  # decided before encoding: a dropped message uses no sequence number
    frame = encode_as_sender(link, msg)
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


def forward(links: list[LinkInfo], src: LinkInfo, msgs: list[MAVLinkMessage], system_id: int) -> None:
    """PX4's MAV_x_FORWARD (on in SITL): what is not addressed to the autopilot alone goes out on the other
    links verbatim, so a GCS and a gripper node on different links hear each other."""
    for msg in msgs:
        if getattr(msg, "target_system", 0) == system_id and getattr(msg, "target_component", 0) == 1:
            continue
        if isinstance(msg, mav.MAVLink_ug_sim_lockstep_message):
            continue
        frame = bytes(msg.get_msgbuf())
        for link in links:
            if link is not src:
                link.transport.send(frame)
