"""What a MavConnection hands its users: the link's counters and subscriber queues.

A `Subscription` is a listener with a queue: the connection's dispatcher `deliver`s every received
message of its types, the subscriber iterates them. It keeps its own drop counter (`overflow`);
`close()` tells its owner through the `on_close` callback it was built with, so it never touches
the connection.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from mavlink_dialect.codec import MAVLinkMessage

__all__ = ["LinkStats", "Subscription", "Types", "type_set"]

Types = str | Iterable[str] | None


def type_set(types: Types) -> frozenset[str] | None:
    """Message type names as a set (None: every type)."""
    if types is None:
        return None
    return frozenset([types]) if isinstance(types, str) else frozenset(types)


@dataclass(frozen=True, slots=True)
class LinkStats:
    """A snapshot of a connection's counters."""

    rx_messages: int
    tx_messages: int
    rx_bytes: int
    tx_bytes: int
    bad_frames: int  # bad CRC / unknown id / garbage
    bad_signature: int  # wrong key, replayed timestamp
    unsigned_rejected: int  # unsigned while signing is required
    queue_overflow: int  # chunks or messages dropped because a consumer fell behind
    tx_dropped: int  # frames the transport could not send (no peer yet, buffer full)
    heartbeats_sent: int
    peer_heartbeats: int
    link_losses: int

    @property
    def dropped(self) -> int:
        """Every incoming frame or message that was not delivered."""
        return self.bad_frames + self.bad_signature + self.unsigned_rejected + self.queue_overflow


class Subscription:
    """An async iterator over received messages of some types; ``close()`` to stop.

    Args:
        types: the message types it wants (None: all).
        maxsize: queue length; when full, the oldest message is dropped and counted in `overflow`.
        on_close: called once with this subscription when it is closed (its owner stops delivering).
    """

    def __init__(self, types: frozenset[str] | None, maxsize: int,
                 on_close: Callable[[Subscription], None] | None = None) -> None:
        self.types = types
        self._queue: asyncio.Queue[MAVLinkMessage | None] = asyncio.Queue(maxsize)
        self._on_close = on_close
        self.overflow = 0

    @property
    def pending(self) -> int:
        """Messages queued and not yet taken."""
        return self._queue.qsize()

    def wants(self, mtype: str) -> bool:
        return self.types is None or mtype in self.types

    def deliver(self, msg: MAVLinkMessage | None) -> None:
        """Queue ``msg`` (None ends the iteration), dropping the oldest when full."""
        if self._queue.full():
            self._queue.get_nowait()  # keep the newest: telemetry is only useful fresh
            self.overflow += 1
        self._queue.put_nowait(msg)

    def close(self) -> None:
        """Stop receiving: the owner is told, and the iteration ends after what is queued."""
        on_close, self._on_close = self._on_close, None
        self.deliver(None)
        if on_close is not None:
            on_close(self)

    def __aiter__(self) -> Subscription:
        return self

    async def __anext__(self) -> MAVLinkMessage:
        msg = await self._queue.get()
        if msg is None:
            raise StopAsyncIteration
        return msg

    async def __aenter__(self) -> Subscription:
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.close()

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
