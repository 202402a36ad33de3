"""Test helpers shipped with the package: an in-memory link pair and a fake clock.

``MemoryLink.pair()`` returns two connected transports with the same interface as the
UDP/TCP/serial ones (``send``, ``await recv()``, ``await aclose()``), so a GCS core and a
simulator endpoint can talk in-process without sockets. Delivery is asynchronous (on the
next loop iteration), like a real socket. ``drop`` lets a test inject loss.

``FakeClock`` is a monotonic clock a test advances by hand; pass it where a ``clock``
callable is accepted (``MavConnection(clock=...)``, ``HeartbeatMonitor`` callers).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from aerocommon.transport.transport import Transport

__all__ = ["MemoryLink", "FakeClock"]


class MemoryLink(Transport):
    """One end of an in-memory byte link.

    Args:
        drop: ``drop(data) -> bool``; chunks for which it returns True are lost (counted
            in ``stats.tx_dropped``). Set or replace it at any time.
    """

    def __init__(self, *, drop: Callable[[bytes], bool] | None = None) -> None:
        super().__init__()
        self.peer: MemoryLink | None = None
        self.drop = drop
        self.sent: list[bytes] = []  # every chunk handed to send(), lost or not

    @classmethod
    def pair(cls) -> tuple[MemoryLink, MemoryLink]:
        """Two ends wired to each other."""
        a, b = cls(), cls()
        a.peer, b.peer = b, a
        return a, b

    def send(self, data: bytes) -> None:
        self.sent.append(bytes(data))
        peer = self.peer
        if self._closed or peer is None or peer.closed or (self.drop is not None and self.drop(data)):
            self.stats.tx_dropped += 1
            return
        self._count_tx(data)
        asyncio.get_running_loop().call_soon(peer._deliver, bytes(data))

    async def aclose(self) -> None:
        self._mark_closed()
        if self.peer is not None and not self.peer.closed:
            self.peer._mark_closed()

    def __repr__(self) -> str:
        return f"MemoryLink(closed={self._closed})"


class FakeClock:
    """A clock that only moves when told: ``clock()`` returns the time [s]."""

    def __init__(self, start_s: float = 0.0) -> None:
        self.t_s = start_s

    def __call__(self) -> float:
        return self.t_s

    def advance(self, dt_s: float) -> float:
        """Move forward by ``dt_s`` (must be >= 0); return the new time."""
        if dt_s < 0:
            msg = f"FakeClock.advance: dt_s must be >= 0 (got {dt_s})"
            raise ValueError(msg)
        self.t_s += dt_s
        return self.t_s

    def set(self, t_s: float) -> None:
        """Jump to ``t_s`` (must not go backwards)."""
        if t_s < self.t_s:
            msg = f"FakeClock.set: time must not go backwards ({t_s} < {self.t_s})"
            raise ValueError(msg)
        self.t_s = t_s
