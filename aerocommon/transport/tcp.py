"""TCP transports: a client (``tcp:HOST:PORT``) and a server (``tcpin:HOST:PORT``).

Wire contract: a plain byte stream of MAVLink frames (no extra framing); frames may be
cut anywhere and the codec reassembles them. TCP_NODELAY is set (as PX4 does) so small
frames are not delayed by Nagle's algorithm.

The server accepts any number of clients; what it sends goes to every connected
client and what any client sends is received. A simulator listening like a PX4 TCP
port, or a GCS waiting for a companion computer, uses it. A client that disconnects is
forgotten; the server stays open until ``aclose``.
"""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Callable

from aerocommon.transport.errors import TransportError
from aerocommon.transport.transport import Transport

__all__ = ["TcpTransport", "TcpServerTransport"]

# Bytes allowed to wait in one socket's write buffer before new chunks are dropped.
_MAX_WRITE_BUFFER = 1 << 20


def _nodelay(transport: asyncio.BaseTransport) -> None:
    sock = transport.get_extra_info("socket")
    if sock is not None and sock.family in (socket.AF_INET, socket.AF_INET6):
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


class _StreamProtocol(asyncio.Protocol):
    def __init__(self, on_data: Callable[[bytes], None], on_lost: Callable[[_StreamProtocol], None]) -> None:
        self._on_data = on_data
        self._on_lost = on_lost
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]
        _nodelay(transport)

    def data_received(self, data: bytes) -> None:
        self._on_data(data)

    def connection_lost(self, exc: Exception | None) -> None:
        self._on_lost(self)


def _write(owner: Transport, tr: asyncio.Transport | None, data: bytes) -> bool:
    if tr is None or tr.is_closing() or tr.get_write_buffer_size() > _MAX_WRITE_BUFFER:
        return False
    tr.write(data)
    return True


class TcpTransport(Transport):
    """TCP client. The peer closing the connection closes the transport."""

    def __init__(self) -> None:
        super().__init__()
        self._proto: _StreamProtocol | None = None

    @classmethod
    async def connect(cls, host: str, port: int, *, timeout_s: float = 5.0) -> TcpTransport:
        """Connect to ``host:port``.

        Raises:
            TransportError: refused, unreachable, or not connected within ``timeout_s``.
        """
        loop = asyncio.get_running_loop()
        self = cls()
        try:
            async with asyncio.timeout(timeout_s):
                _, proto = await loop.create_connection(
                    lambda: _StreamProtocol(self._deliver, lambda _p: self._mark_closed()), host, port)
        except (OSError, TimeoutError) as exc:
            msg = f"TCP: cannot connect to {host}:{port}: {exc or 'timed out'}"
            raise TransportError(msg) from exc
        self._proto = proto
        return self

    @property
    def local_address(self) -> tuple[str, int]:
        assert self._proto is not None and self._proto.transport is not None
        name = self._proto.transport.get_extra_info("sockname")
        return (name[0], name[1])

    def send(self, data: bytes) -> None:
        if self._closed or self._proto is None or not _write(self, self._proto.transport, data):
            self.stats.tx_dropped += 1
            return
        self._count_tx(data)

    async def aclose(self) -> None:
        if self._proto is not None and self._proto.transport is not None:
            self._proto.transport.close()
        self._mark_closed()

    def __repr__(self) -> str:
        return f"TcpTransport(closed={self._closed})"


class TcpServerTransport(Transport):
    """TCP server: receives from every client, sends to every client."""

    def __init__(self) -> None:
        super().__init__()
        self._server: asyncio.Server | None = None
        self._clients: list[_StreamProtocol] = []
        self._client_event = asyncio.Event()

    @classmethod
    async def listen(cls, host: str, port: int) -> TcpServerTransport:
        """Listen on ``host:port`` (port 0: the OS picks, see :attr:`local_address`).

        Raises:
            TransportError: the address cannot be bound.
        """
        loop = asyncio.get_running_loop()
        self = cls()
        try:
            self._server = await loop.create_server(self._new_protocol, host, port)
        except OSError as exc:
            msg = f"TCP: cannot listen on {host}:{port}: {exc}"
            raise TransportError(msg) from exc
        return self

    def _new_protocol(self) -> _StreamProtocol:
        proto = _StreamProtocol(self._deliver, self._forget)
        self._clients.append(proto)
        self._client_event.set()
        return proto

    def _forget(self, proto: _StreamProtocol) -> None:
        if proto in self._clients:
            self._clients.remove(proto)

    @property
    def local_address(self) -> tuple[str, int]:
        assert self._server is not None
        name = self._server.sockets[0].getsockname()
        return (name[0], name[1])

    @property
    def client_count(self) -> int:
        return len(self._clients)

    async def wait_for_client(self) -> None:
        """Return once at least one client is connected."""
        while not self._clients:
            self._client_event.clear()
            await self._client_event.wait()

    def send(self, data: bytes) -> None:
        sent = False
        if not self._closed:
            for proto in list(self._clients):
                sent = _write(self, proto.transport, data) or sent
        if not sent:
            self.stats.tx_dropped += 1
            return
        self._count_tx(data)

    async def aclose(self) -> None:
        for proto in list(self._clients):
            if proto.transport is not None:
                proto.transport.close()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
        self._mark_closed()

    def __repr__(self) -> str:
        return f"TcpServerTransport(clients={len(self._clients)}, closed={self._closed})"
