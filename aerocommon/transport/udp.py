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

from aerocommon.transport.errors import TransportError
from aerocommon.transport.transport import Transport

__all__ = ["UdpTransport"]

Addr = tuple[str, int]

# Small datagrams cost ~750 B each in the kernel's receive accounting, so the default
# 208 KiB buffer holds only ~250 of them: a burst while the loop is busy would be lost.
# Ask for 4 MiB (the kernel caps this at net.core.rmem_max).
_SOCKET_BUFFER_BYTES = 4 << 20


class UdpTransport(Transport):
    """A bound UDP socket that sends to one peer (fixed, learned, or followed).

    The socket is non-blocking and watched with ``loop.add_reader``; each wake-up drains
    every queued datagram (asyncio's datagram endpoint reads one per loop iteration,
    which lets a burst overflow the kernel buffer while the loop is busy).
    """

    def __init__(self, sock: socket.socket, follow_sender: bool, remote: Addr | None) -> None:
        super().__init__()
        self._sock: socket.socket | None = sock
        self._follow = follow_sender
        self._peer: Addr | None = remote
        self._loop = asyncio.get_running_loop()
        self._local: Addr = sock.getsockname()[:2]
        self._loop.add_reader(sock.fileno(), self._on_readable)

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
        try:
            if remote is not None:
                infos = await loop.getaddrinfo(remote[0], remote[1], type=socket.SOCK_DGRAM)
                family, _, _, _, sockaddr = infos[0]
                remote = (str(sockaddr[0]), int(sockaddr[1]))
                if local is None:
                    local = ("::" if family == socket.AF_INET6 else "0.0.0.0", 0)
            assert local is not None
            infos = await loop.getaddrinfo(local[0], local[1], type=socket.SOCK_DGRAM,
                                           flags=socket.AI_PASSIVE)
            family, _, _, _, bind_addr = infos[0]
            sock = socket.socket(family, socket.SOCK_DGRAM)
        except OSError as exc:
            msg = f"UDP: cannot resolve {local} / {remote}: {exc}"
            raise TransportError(msg) from exc
        try:
            sock.setblocking(False)
            for opt in (socket.SO_RCVBUF, socket.SO_SNDBUF):
                try:
                    sock.setsockopt(socket.SOL_SOCKET, opt, _SOCKET_BUFFER_BYTES)
                except OSError:
                    pass
            sock.bind(bind_addr)
        except OSError as exc:
            sock.close()
            msg = f"UDP: cannot bind {local[0]}:{local[1]}: {exc}"
            raise TransportError(msg) from exc
        return cls(sock, follow, remote)

    @property
    def local_address(self) -> Addr:
        """The bound (host, port), e.g. to learn the port the OS chose for port 0."""
        return self._local

    @property
    def peer(self) -> Addr | None:
        """Where ``send`` goes: the fixed remote, or the latest sender; None until known."""
        return self._peer

    def _on_readable(self) -> None:
        sock = self._sock
        if sock is None:
            return
        for _ in range(4096):
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                # e.g. ECONNREFUSED from an ICMP port-unreachable while the peer is down
                self.stats.errors += 1
                return
            if self._follow or self._peer is None:
                self._peer = (addr[0], addr[1])
            self._deliver(data)

    def send(self, data: bytes) -> None:
        if self._sock is None or self._peer is None:
            self.stats.tx_dropped += 1
            return
        try:
            self._sock.sendto(data, self._peer)
        except OSError:  # BlockingIOError (buffer full), unreachable, ...
            self.stats.tx_dropped += 1
            return
        self._count_tx(data)

    async def aclose(self) -> None:
        if self._sock is not None:
            self._loop.remove_reader(self._sock.fileno())
            self._sock.close()
            self._sock = None
        self._mark_closed()

    def __repr__(self) -> str:
        return f"UdpTransport(local={self._local}, peer={self._peer}, follow_sender={self._follow})"
