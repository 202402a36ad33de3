"""UDP transport (``udpin``, ``udpout`` and the autopilot-side bind-and-send form).

Wire contract: one MAVLink frame or more per datagram, no extra framing. Three shapes,
all one class:

* ``udpin:HOST:PORT`` (GCS listening, e.g. ``udpin://0.0.0.0:14540``): bind, learn the
  peer from the first datagram and reply to the latest sender.
* ``udpout:HOST:PORT`` (e.g. ``udpout://127.0.0.1:14580``): bind an ephemeral port and
  send to the fixed peer; datagrams from anyone are received.
* autopilot side, as PX4 SITL (binds 14580, sends to 127.0.0.1:14540):
  ``UdpTransport.open(local=("0.0.0.0", 14580), remote=("127.0.0.1", 14540))``, with
  ``follow_sender=True`` so that a ``udpout`` client on another port is answered too.
"""

from __future__ import annotations

import asyncio
import socket

from gcs.link.errors import TransportError
from gcs.link.transport import Transport

__all__ = ["UdpTransport"]

Addr = tuple[str, int]

# Small datagrams cost ~1 KiB each in the kernel's receive accounting, so the default
# 208 KiB buffer holds only ~250 of them: a burst while the loop is busy would be lost.
# Ask for 4 MiB (the kernel caps this at net.core.rmem_max).
_SOCKET_BUFFER_BYTES = 4 << 20


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, owner: UdpTransport) -> None:
        self._owner = owner

    def datagram_received(self, data: bytes, addr: tuple) -> None:
        self._owner._on_datagram(data, (addr[0], addr[1]))

    def error_received(self, exc: Exception) -> None:
        # e.g. ICMP port unreachable while the peer is not up yet: survivable.
        self._owner.stats.errors += 1

    def connection_lost(self, exc: Exception | None) -> None:
        self._owner._mark_closed()


class UdpTransport(Transport):
    """A bound UDP socket that sends to one peer (fixed, learned, or followed)."""

    def __init__(self, follow_sender: bool, remote: Addr | None) -> None:
        super().__init__()
        self._follow = follow_sender
        self._peer: Addr | None = remote
        self._dgram: asyncio.DatagramTransport | None = None

    @classmethod
    async def open(
        cls,
        local: Addr | None = None,
        remote: Addr | None = None,
        *,
        follow_sender: bool | None = None,
    ) -> UdpTransport:
        """Bind a UDP socket.

        Args:
            local: (host, port) to bind; ``None`` binds an ephemeral port on all interfaces.
                Port 0 lets the OS choose (see :attr:`local_address`).
            remote: the peer to send to from the start; ``None`` waits for a first datagram.
            follow_sender: reply to the latest sender; default True when ``remote`` is None.

        Raises:
            TransportError: the address cannot be resolved or bound.
        """
        loop = asyncio.get_running_loop()
        if local is None and remote is None:
            msg = "UdpTransport.open needs a local address to bind, a remote peer, or both"
            raise ValueError(msg)
        follow = remote is None if follow_sender is None else follow_sender
        family = socket.AF_INET
        try:
            if remote is not None:
                infos = await loop.getaddrinfo(remote[0], remote[1], type=socket.SOCK_DGRAM)
                family, _, _, _, sockaddr = infos[0]
                remote = (sockaddr[0], sockaddr[1])
            if local is None:
                local = ("::" if family == socket.AF_INET6 else "0.0.0.0", 0)
            self = cls(follow, remote)
            dgram, _ = await loop.create_datagram_endpoint(lambda: _Protocol(self), local_addr=local)
        except OSError as exc:
            msg = f"UDP: cannot bind {local} / reach {remote}: {exc}"
            raise TransportError(msg) from exc
        self._dgram = dgram
        sock = dgram.get_extra_info("socket")
        if sock is not None:
            for opt in (socket.SO_RCVBUF, socket.SO_SNDBUF):
                try:
                    sock.setsockopt(socket.SOL_SOCKET, opt, _SOCKET_BUFFER_BYTES)
                except OSError:
                    self.stats.errors += 1
        return self

    @property
    def local_address(self) -> Addr:
        """The bound (host, port), e.g. to learn the port the OS chose for port 0."""
        assert self._dgram is not None
        name = self._dgram.get_extra_info("sockname")
        return (name[0], name[1])

    @property
    def peer(self) -> Addr | None:
        """Where ``send`` goes: the fixed remote, or the latest sender; None until known."""
        return self._peer

    def _on_datagram(self, data: bytes, addr: Addr) -> None:
        if self._follow or self._peer is None:
            self._peer = addr
        self._deliver(data)

    def send(self, data: bytes) -> None:
        if self._closed or self._dgram is None or self._peer is None:
            self.stats.tx_dropped += 1
            return
        try:
            self._dgram.sendto(data, self._peer)
        except OSError:
            self.stats.tx_dropped += 1
            return
        self._count_tx(data)

    async def aclose(self) -> None:
        if self._dgram is not None:
            self._dgram.close()
        self._mark_closed()

    def __repr__(self) -> str:
        local = self.local_address if self._dgram is not None else None
        return f"UdpTransport(local={local}, peer={self._peer}, follow_sender={self._follow})"
