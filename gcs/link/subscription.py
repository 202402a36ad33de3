"""What a MavConnection hands its users: the link's counters and subscriber queues."""

from __future__ import annotations

import asyncio
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from mavlink_dialect.codec import MAVLinkMessage

if TYPE_CHECKING:
    from gcs.link.connection import MavConnection

__all__ = ["LinkStats", "Subscription", "Types", "type_set"]

Types = str | Iterable[str] | None


def type_set(types: Types) -> frozenset[str] | None:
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
    """An async iterator over received messages of some types; ``close()`` to stop."""

    def __init__(self, conn: MavConnection, types: frozenset[str] | None, maxsize: int) -> None:
        self._conn = conn
        self.types = types
        self._queue: asyncio.Queue[MAVLinkMessage | None] = asyncio.Queue(maxsize)
        self.overflow = 0

    def _put(self, msg: MAVLinkMessage | None) -> None:
        if self._queue.full():
            self._queue.get_nowait()  # keep the newest: telemetry is only useful fresh
            self.overflow += 1
            self._conn._queue_overflow += 1
        self._queue.put_nowait(msg)

    def close(self) -> None:
        self._conn._subs.discard(self)
        self._put(None)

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
