"""The transport interface every backend implements, and its receive queue.

A transport moves opaque byte chunks; it knows nothing of MAVLink framing (a stream
transport may cut a frame anywhere; the codec reassembles). The interface is tiny:

* ``send(data)``: queue ``data`` for sending and return at once (never blocks the loop).
  Bytes that cannot be sent (no peer yet, a full write buffer) are dropped and counted:
  MAVLink is a lossy protocol and the link layer above retries what matters.
* ``await recv()``: the next received chunk; raises :class:`LinkClosed` once the
  transport is closed and everything received before has been consumed.
* ``await aclose()``: close; idempotent.
* ``receive_with(callback)``: optional fast path: chunks go straight to ``callback`` from the
  transport's IO callback instead of through the queue (one loop turn less per chunk: a reader
  task woken for each datagram costs a turn; issue 16). ``recv()`` still reports the close.

Received chunks wait in a bounded queue; when it is full the oldest chunk is dropped
(and counted), so a stalled consumer cannot grow memory without bound.
"""

from __future__ import annotations

import asyncio
import logging
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from aerocommon.transport.errors import LinkClosed

__all__ = ["Transport", "TransportStats"]

log = logging.getLogger(__name__)


@dataclass(slots=True)
class TransportStats:
    """Byte and chunk counters of one transport."""

    rx_chunks: int = 0
    rx_bytes: int = 0
    tx_chunks: int = 0
    tx_bytes: int = 0
    rx_overflow: int = 0  # chunks dropped because the receive queue was full
    tx_dropped: int = 0  # chunks not sent: no peer known yet, write buffer full, send error
    errors: int = 0  # socket/OS errors reported by the OS and survived


class Transport:
    """Base class: the bounded receive queue and the close protocol. Subclasses add ``send``."""

    def __init__(self, *, max_queued_chunks: int = 8192) -> None:
        self.stats = TransportStats()
        self._rx: deque[bytes] = deque()
        self._max_queued = max_queued_chunks
        self._rx_ready = asyncio.Event()
        self._closed = False
        self._receiver: Callable[[bytes], object] | None = None

    @property
    def closed(self) -> bool:
        return self._closed

    def send(self, data: bytes) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    async def recv(self) -> bytes:
        """Return the next received chunk.

        Raises:
            LinkClosed: the transport is closed and no received chunk is left.
        """
        while not self._rx:
            if self._closed:
                msg = f"{self!r} is closed"
                raise LinkClosed(msg)
            self._rx_ready.clear()
            await self._rx_ready.wait()
        return self._rx.popleft()

    def receive_with(self, callback: Callable[[bytes], object] | None) -> None:
        """Hand every chunk received from now on to ``callback`` at once (None: back to the queue).

        Chunks already queued are handed over first, in order. An exception from ``callback`` is
        logged and counted in ``stats.errors``; the transport goes on.
        """
        self._receiver = callback
        if callback is not None:
            while self._rx:
                self._hand(callback, self._rx.popleft())

    def _hand(self, callback: Callable[[bytes], object], data: bytes) -> None:
        try:
            callback(data)
        except Exception:  # noqa: BLE001 - a consumer's bug must not take the transport down
            self.stats.errors += 1
            log.exception("%r: receiver failed", self)

    async def aclose(self) -> None:
        """Close the transport (idempotent)."""
        self._mark_closed()

    # -- for subclasses -------------------------------------------------------------------
    def _deliver(self, data: bytes) -> None:
        if not data:
            return
        self.stats.rx_chunks += 1
        self.stats.rx_bytes += len(data)
        if self._receiver is not None:
            self._hand(self._receiver, bytes(data))
            return
        if len(self._rx) >= self._max_queued:
            self._rx.popleft()
            self.stats.rx_overflow += 1
        self._rx.append(bytes(data))
        self._rx_ready.set()

    def _count_tx(self, data: bytes) -> None:
        self.stats.tx_chunks += 1
        self.stats.tx_bytes += len(data)

    def _mark_closed(self) -> None:
        self._closed = True
        self._rx_ready.set()
