"""The receive side of a MavConnection: who hears a decoded message or a link event (no IO).

A received message goes, synchronously and in this order, to the one-shot waiters (`expect`, what
`MavConnection.wait_for` awaits), the callbacks (`add_listener`) and the subscriptions
(`subscribe`, queues with their own drop counters). Link events (PeerConnected / LinkLost /
LinkRecovered) go to the event callbacks and the `events()` iterators. A failing callback is logged
and stays registered; a failing waiter predicate fails that waiter only. `close()` wakes every
waiter with LinkClosed and ends every subscription and event iterator.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator, Callable

from gcs.link.errors import LinkClosed
from gcs.link.events import LinkEvent
from gcs.link.subscription import Subscription, Types, type_set
from mavlink_dialect.codec import MAVLinkMessage

__all__ = ["Dispatcher", "Listener", "Predicate"]

log = logging.getLogger(__name__)

Listener = Callable[[MAVLinkMessage], None]
Predicate = Callable[[MAVLinkMessage], bool]
_Waiter = tuple[frozenset[str] | None, Predicate | None, "asyncio.Future[MAVLinkMessage]"]


class Dispatcher:
    """Waiters, listeners, subscriptions and event hearers of one connection."""

    def __init__(self) -> None:
        self._waiters: list[_Waiter] = []
        self._listeners: list[tuple[frozenset[str] | None, Listener]] = []
        self._subs: set[Subscription] = set()
        self._event_listeners: list[Callable[[LinkEvent], None]] = []
        self._event_queues: set[asyncio.Queue[LinkEvent | None]] = set()
        self._closed = False
        self._retired_overflow = 0  # drops of the subscriptions already closed

    @property
    def queue_overflow(self) -> int:
        """Messages every subscription, open or closed, dropped because its reader fell behind."""
        return self._retired_overflow + sum(s.overflow for s in self._subs)

    # -- registering ----------------------------------------------------------------------
    def expect(self, types: Types, predicate: Predicate | None) -> asyncio.Future[MAVLinkMessage]:
        """A future for the next message of ``types`` that ``predicate`` accepts; `forget` it after."""
        if self._closed:
            raise LinkClosed("connection closed")
        fut: asyncio.Future[MAVLinkMessage] = asyncio.get_running_loop().create_future()
        self._waiters.append((type_set(types), predicate, fut))
        return fut

    def forget(self, fut: asyncio.Future[MAVLinkMessage]) -> None:
        self._waiters = [w for w in self._waiters if w[2] is not fut]

    def add_listener(self, callback: Listener, types: Types = None) -> Callable[[], None]:
        entry = (type_set(types), callback)
        self._listeners.append(entry)
        return lambda: self._listeners.remove(entry) if entry in self._listeners else None

    def subscribe(self, types: Types, maxsize: int) -> Subscription:
        sub = Subscription(type_set(types), maxsize, on_close=self._unsubscribe)
        if self._closed:
            sub.deliver(None)
        else:
            self._subs.add(sub)
        return sub

    def _unsubscribe(self, sub: Subscription) -> None:
        if sub in self._subs:
            self._subs.discard(sub)
            self._retired_overflow += sub.overflow

    def add_event_listener(self, callback: Callable[[LinkEvent], None]) -> Callable[[], None]:
        self._event_listeners.append(callback)
        return lambda: self._event_listeners.remove(callback) if callback in self._event_listeners else None

    async def events(self) -> AsyncIterator[LinkEvent]:
        q: asyncio.Queue[LinkEvent | None] = asyncio.Queue()
        if self._closed:
            return
        self._event_queues.add(q)
        try:
            while (ev := await q.get()) is not None:
                yield ev
        finally:
            self._event_queues.discard(q)

    # -- delivering -----------------------------------------------------------------------
    def dispatch(self, msg: MAVLinkMessage) -> None:
        """Hand ``msg`` to the waiters, then the listeners, then the subscriptions."""
        mtype = msg.get_type()
        for types, pred, fut in list(self._waiters):
            if fut.done() or (types is not None and mtype not in types):
                continue
            try:
                if pred is None or pred(msg):
                    fut.set_result(msg)
            except Exception as exc:  # noqa: BLE001 - report to the waiter, keep the link alive
                fut.set_exception(exc)
        for types, cb in list(self._listeners):
            if types is None or mtype in types:
                try:
                    cb(msg)
                except Exception:  # noqa: BLE001
                    log.exception("listener %r failed on %s", cb, mtype)
        for sub in list(self._subs):
            if sub.wants(mtype):
                sub.deliver(msg)

    def emit(self, events: list[LinkEvent]) -> None:
        """Hand each link event to the event callbacks and the `events()` iterators."""
        for ev in events:
            log.info("link event: %s", ev)
            for cb in list(self._event_listeners):
                try:
                    cb(ev)
                except Exception:  # noqa: BLE001
                    log.exception("event listener %r failed on %s", cb, ev)
            for q in list(self._event_queues):
                q.put_nowait(ev)

    def close(self) -> None:
        """The connection closed: waiters get LinkClosed, subscriptions and event iterators end."""
        self._closed = True
        for _, _, fut in self._waiters:
            if not fut.done():
                fut.set_exception(LinkClosed("connection closed"))
        self._waiters.clear()
        for sub in list(self._subs):
            sub.close()
        for q in list(self._event_queues):
            q.put_nowait(None)
