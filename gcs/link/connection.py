"""MavConnection: one MAVLink 2 endpoint under asyncio (transport, codec with signing, heartbeats, tlog).

Theory of operation
-------------------
One reader task pulls byte chunks from the transport and feeds the codec
(:class:`mavlink_dialect.codec.MavCodec`, which owns sequence numbers, signing and the
counting of malformed frames; it never raises on bad input). Every decoded message is
stamped (``msg._timestamp``, UNIX s, as mavutil does), written to the tlog, and handed
to the :class:`~gcs.link.dispatch.Dispatcher`: one-shot waiters (``wait_for``), callbacks
(``add_listener``) and subscriber queues (``subscribe`` / ``messages``), in that order,
synchronously in the reader task (or in the transport's IO callback, see ``_reader``).
What we send goes through the :class:`~gcs.link.outbox.Outbox` (encode, write or hold, log).

One timer task sends our HEARTBEAT (1 Hz by default, as a GCS: MAV_TYPE_GCS,
MAV_AUTOPILOT_INVALID, system 245 / component 190: gcs.link.identity) and drives the sans-IO
:class:`~gcs.link.heartbeat.HeartbeatMonitor` that turns the peer's heartbeats into
``PeerConnected`` / ``LinkLost`` / ``LinkRecovered`` events.

Run it either as ``async with MavConnection(transport) as conn:`` (tasks are started
on enter and cancelled on exit) or ``await conn.run()`` inside your own TaskGroup.
Wall clock is only used here, at the IO edge: for link time-outs and tlog stamps.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager
from pathlib import Path
from typing import Unpack

from aerocommon.transport.transport import Transport
from aerocommon.transport.transports import open_transport
from aerocommon.transport.udp import UdpTransport
from aerocommon.transport.url import LinkUrl
from gcs.link.dispatch import Dispatcher, Listener, Predicate
from gcs.link.errors import LinkClosed, LinkTimeout
from gcs.link.events import LinkEvent
from gcs.link.heartbeat import HeartbeatMonitor, HeartbeatSchedule
from gcs.link.identity import GROUND_STATION
from gcs.link.outbox import Outbox
from gcs.link.sequence import SequenceGaps
from gcs.link.signing_options import SigningOptions
from gcs.link.subscription import LinkStats, Subscription, Types
from gcs.link.timebase import SteppedTimebase
from gcs.link.tlog import TlogWriter
from mavlink_dialect.codec import MavCodec, MAVLinkMessage, dialect, load_signing_key

__all__ = ["ConnectionOptions", "MavConnection", "LinkStats", "Subscription"]

log = logging.getLogger(__name__)


class ConnectionOptions(SigningOptions, total=False):
    """The keyword arguments of `MavConnection(...)` (what `MavConnection.open` passes on)."""

    system_id: int
    component_id: int
    signing_link_id: int
    heartbeat_rate_hz: float | None
    mav_type: int
    autopilot: int
    heartbeat_factory: Callable[[], MAVLinkMessage] | None
    peer_timeout_s: float | None
    peer_system_id: int | None
    peer_component_id: int | None
    tlog: TlogWriter | str | Path | None
    clock: Callable[[], float] | None
    signing_clock: Callable[[], float]


class MavConnection:
    """A MAVLink 2 endpoint over any :class:`~aerocommon.transport.transport.Transport`.

    Args:
        transport: an open transport (see :func:`gcs.link.open_transport`).
        system_id, component_id: our ids (default 245/190, not QGroundControl's 255/190; gcs.link.identity).
        signing_key: 32-byte MAVLink 2 signing key: sign what we send, verify what we get.
        require_signed: drop unsigned incoming frames (needs ``signing_key``).
        signing_link_id: link id in our signatures.
        heartbeat_rate_hz: our HEARTBEAT rate [Hz], default 1; ``None`` sends none (a
            simulator on vehicle time sends its own).
        mav_type, autopilot: our HEARTBEAT's type/autopilot fields (GCS, INVALID).
        heartbeat_factory: builds our HEARTBEAT message instead (e.g. an autopilot's
            changing base/custom mode); called each time one is due.
        peer_timeout_s: peer silence that is a link loss [s], default 3 (as MAVSDK);
            ``None`` disables tracking.
        peer_system_id: only heartbeats from this system count (default: any other system).
        peer_component_id: only heartbeats from this component count (default: any).
        tlog: a :class:`TlogWriter` or a path to write every frame in and out to.
        clock: monotonic time [s] for heartbeats and time-outs (default: the loop's clock).
        signing_clock: UNIX time [s] for signing timestamps (default ``time.time``).
    """

    def __init__(
        self,
        transport: Transport,
        *,
        system_id: int = GROUND_STATION.system_id,
        component_id: int = GROUND_STATION.component_id,
        signing_key: bytes | None = None,
        require_signed: bool = False,
        signing_link_id: int = 0,
        heartbeat_rate_hz: float | None = 1.0,
        mav_type: int = dialect.MAV_TYPE_GCS,
        autopilot: int = dialect.MAV_AUTOPILOT_INVALID,
        heartbeat_factory: Callable[[], MAVLinkMessage] | None = None,
        peer_timeout_s: float | None = 3.0,
        peer_system_id: int | None = None,
        peer_component_id: int | None = None,
        tlog: TlogWriter | str | Path | None = None,
        clock: Callable[[], float] | None = None,
        signing_clock: Callable[[], float] = time.time,
    ) -> None:
        self.transport = transport
        self.codec = MavCodec(system_id, component_id, signing_key=signing_key,
                              require_signed=require_signed, link_id=signing_link_id,
                              signing_clock=signing_clock)
        self.mav = self.codec.mav  # message builders: conn.mav.heartbeat_encode(...)
        # a datagram holds whole frames: a frame cut short is dropped at once, not completed by the next one
        self._whole_frames = isinstance(transport, UdpTransport)
        self.tlog = TlogWriter(tlog) if isinstance(tlog, (str, Path)) else tlog
        self._own_tlog = isinstance(tlog, (str, Path))
        self._mav_type = mav_type
        self._autopilot = autopilot
        self._hb_factory = heartbeat_factory
        self._hb_schedule = HeartbeatSchedule(heartbeat_rate_hz) if heartbeat_rate_hz else None
        self.monitor = HeartbeatMonitor(peer_timeout_s) if peer_timeout_s else None
        self.peer_system_id = peer_system_id
        self.peer_component_id = peer_component_id
        self._clock = clock
        self._timebase: SteppedTimebase | None = None
        self._out = self.outbox = Outbox(self.codec, transport, self.tlog)
        self.sequence = SequenceGaps()  # frames lost on the way, per sender (sequence-number gaps)
        self._rx = Dispatcher()
        self._wake = asyncio.Event()
        self._tasks: list[asyncio.Task[None]] = []
        self._closed = False
        self._heartbeats_sent = 0
        self._peer_heartbeats = 0
        self.last_peer_heartbeat: MAVLinkMessage | None = None

    # -- construction -------------------------------------------------------------------
    @classmethod
    async def open(cls, url: str | LinkUrl, *, signing_key_file: str | Path | None = None,
                   connect_timeout_s: float = 5.0, **kwargs: Unpack[ConnectionOptions]) -> MavConnection:
        """Open the transport ``url`` names and build a connection on it (not yet running).

        ``signing_key_file`` loads a 32-byte key (raw or 64 hex chars); other keyword
        arguments are the constructor's. Use as ``async with await MavConnection.open(url) as c``.
        """
        if signing_key_file is not None:
            kwargs["signing_key"] = load_signing_key(signing_key_file)
        transport = await open_transport(url, connect_timeout_s=connect_timeout_s)
        try:
            return cls(transport, **kwargs)
        except BaseException:
            await transport.aclose()
            raise

    async def __aenter__(self) -> MavConnection:
        self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def start(self) -> None:
        """Start the reader and timer tasks (idempotent)."""
        if not self._tasks:
            self._tasks = [asyncio.create_task(self._reader(), name="mav-reader"),
                           asyncio.create_task(self._timers(), name="mav-timers")]

    async def run(self) -> None:
        """Run the reader and timer until the connection closes (for a caller's TaskGroup)."""
        async with asyncio.TaskGroup() as tg:
            tg.create_task(self._reader())
            tg.create_task(self._timers())

    async def aclose(self) -> None:
        """Stop the tasks, close the transport and the tlog; wake every waiter with LinkClosed."""
        if self._closed:
            return
        with contextlib.suppress(Exception):
            self.release_sends()
        self._closed = True
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            try:
                await task
            except (asyncio.CancelledError, Exception):  # noqa: BLE001 - closing anyway
                pass
        await asyncio.shield(self.transport.aclose())
        self._finish()

    def _finish(self) -> None:
        self._closed = True
        self._wake.set()
        self._rx.close()
        if self.tlog is not None and self._own_tlog:
            self.tlog.close()

    @property
    def closed(self) -> bool:
        return self._closed

    def now(self) -> float:
        return self._clock() if self._clock is not None else asyncio.get_running_loop().time()

    def use_timebase(self, timebase: SteppedTimebase) -> None:
        """Put every time-out and our HEARTBEAT schedule on ``timebase`` (lockstep vehicle time)."""
        self._timebase = timebase
        self._clock = timebase.now
        if self._hb_schedule is not None:
            self._hb_schedule = HeartbeatSchedule(1.0 / self._hb_schedule.period_s)  # restart on the new clock
        if self.monitor is not None:
            self.monitor = HeartbeatMonitor(self.monitor.timeout_s)
        self._wake.set()

    def timeout(self, delay_s: float | None) -> AbstractAsyncContextManager[object]:
        """``asyncio.timeout(delay_s)`` on this connection's clock (the stepped timebase, if any)."""
        return asyncio.timeout(delay_s) if self._timebase is None else self._timebase.timeout(delay_s)

    # -- sending ------------------------------------------------------------------------
    def send(self, msg: MAVLinkMessage) -> bytes:
        """Encode (seq, signature) and send ``msg``; return the frame. Never blocks. Raises LinkClosed once closed.

        ``outbox.observers`` (callables of the message) see every message sent (the event log, the takeover watch).
        """
        if self._closed:
            msg_text = f"cannot send {msg.get_type()}: connection closed"
            raise LinkClosed(msg_text)
        return self._out.send(msg)

    def hold_sends(self) -> None:
        """Keep the frames sent from now on until :meth:`release_sends` writes them together (lockstep:
        one tick's setpoint, commands and grant in one datagram instead of one each)."""
        self._out.hold()

    def release_sends(self) -> None:
        """Write the held frames in order, packed into writes of at most ~1200 bytes (whole frames)."""
        self._out.release(write=not self._closed)

    def send_heartbeat(self) -> None:
        """Send our HEARTBEAT now (the timer does this at the configured rate)."""
        if self._hb_factory is not None:
            hb = self._hb_factory()
        else:
            hb = self.mav.heartbeat_encode(self._mav_type, self._autopilot, 0, 0, dialect.MAV_STATE_ACTIVE)
        self.send(hb)
        self._heartbeats_sent += 1

    # -- receiving ----------------------------------------------------------------------
    def subscribe(self, types: Types = None, *, maxsize: int = 1000) -> Subscription:
        """A queue of received messages of ``types`` (names like ``"HEARTBEAT"``; None: all).

        When it holds ``maxsize`` messages the oldest is dropped (counted).
        """
        return self._rx.subscribe(types, maxsize)

    def messages(self, types: Types = None) -> Subscription:
        """``async for msg in conn.messages("ATTITUDE"): ...`` (same as :meth:`subscribe`)."""
        return self.subscribe(types)

    def add_listener(self, callback: Listener, types: Types = None) -> Callable[[], None]:
        """Call ``callback(msg)`` for each received message of ``types``; returns a remover.

        Callbacks run in the reader task and must not block; an exception is logged and
        the callback stays registered.
        """
        return self._rx.add_listener(callback, types)

    def add_event_listener(self, callback: Callable[[LinkEvent], None]) -> Callable[[], None]:
        """Call ``callback(event)`` on PeerConnected / LinkLost / LinkRecovered."""
        return self._rx.add_event_listener(callback)

    def events(self) -> AsyncIterator[LinkEvent]:
        """Async iterator over link events, until the connection closes."""
        return self._rx.events()

    async def wait_for(self, types: Types, predicate: Predicate | None = None,
                       timeout_s: float = 5.0) -> MAVLinkMessage:
        """Wait for the next received message of ``types`` for which ``predicate(msg)`` holds.

        The waiter is registered when this coroutine starts, so ``conn.send(cmd)`` followed
        by ``await conn.wait_for("COMMAND_ACK", ...)`` cannot miss a fast answer. It is
        one-shot: to follow a *sequence* (e.g. IN_PROGRESS then ACCEPTED, which may arrive
        in one read) use :meth:`subscribe`, whose queue keeps every message.

        Raises:
            LinkTimeout: nothing matching within ``timeout_s``.
            LinkClosed: the connection closed while waiting.
        """
        if self._closed:
            raise LinkClosed("connection closed")
        fut = self._rx.expect(types, predicate)
        try:
            async with self.timeout(timeout_s):
                return await fut
        except TimeoutError:
            msg = f"no {types} message{' matching the predicate' if predicate else ''} within {timeout_s:g} s"
            raise LinkTimeout(msg) from None
        finally:
            self._rx.forget(fut)

    async def wait_heartbeat(self, timeout_s: float = 10.0) -> MAVLinkMessage:
        """Wait for a HEARTBEAT from the peer (per ``peer_system_id``/``peer_component_id``)."""
        return await self.wait_for("HEARTBEAT", self._is_peer_heartbeat, timeout_s)

    @property
    def link_up(self) -> bool:
        """The peer's heartbeat was seen and is not overdue."""
        return self.monitor is not None and self.monitor.connected

    @property
    def stats(self) -> LinkStats:
        c, t = self.codec.stats, self.transport.stats
        return LinkStats(
            rx_messages=c.rx_messages, tx_messages=c.tx_messages, rx_bytes=c.rx_bytes, tx_bytes=c.tx_bytes,
            bad_frames=c.bad_frames, bad_signature=c.bad_signature, unsigned_rejected=c.unsigned_rejected,
            queue_overflow=self._rx.queue_overflow + t.rx_overflow, tx_dropped=t.tx_dropped,
            heartbeats_sent=self._heartbeats_sent, peer_heartbeats=self._peer_heartbeats,
            link_losses=self.monitor.loss_count if self.monitor else 0)

    # -- internals ----------------------------------------------------------------------
    def feed(self, data: bytes) -> list[MAVLinkMessage]:
        """Decode ``data`` and dispatch the messages, as the reader does (for tests/replay)."""
        msgs = self.codec.feed(data, whole_frames=self._whole_frames)
        stamp = time.time()
        tlog = self.tlog
        if tlog is not None and msgs:  # logged before any is handled (a handler may fail), flushed once
            for msg in msgs:
                tlog.write(bytes(msg.get_msgbuf()), stamp, flush=False)
            tlog.flush()
        seq = self.sequence
        for msg in msgs:
            msg._timestamp = stamp  # type: ignore[attr-defined]  # mavutil's attribute; the generated class does not declare it
            seq.update(msg.get_srcSystem(), msg.get_srcComponent(), msg.get_seq())
            self._dispatch(msg)
        return msgs

    async def _reader(self) -> None:
        # Chunks are fed from the transport's IO callback (no loop turn between a datagram and its
        # messages' listeners, issue 16); this task feeds what was queued before and sees the close.
        self.transport.receive_with(self.feed)
        try:
            while True:
                self.feed(await self.transport.recv())
        except LinkClosed:
            log.info("transport %r closed", self.transport)
            self._finish()

    def _is_peer_heartbeat(self, msg: MAVLinkMessage) -> bool:
        src = msg.get_srcSystem()
        if self.peer_system_id is not None:
            if src != self.peer_system_id:
                return False
        elif src == self.codec.system_id and (msg.get_srcComponent() == self.codec.component_id
                                               or getattr(msg, "autopilot", None) == dialect.MAV_AUTOPILOT_INVALID):
            return False  # ourselves; onboard (the vehicle's system) only its autopilot is the peer
        return self.peer_component_id is None or msg.get_srcComponent() == self.peer_component_id

    def _dispatch(self, msg: MAVLinkMessage) -> None:
        if msg.get_type() == "HEARTBEAT" and self._is_peer_heartbeat(msg):
            self._peer_heartbeats += 1
            self.last_peer_heartbeat = msg
            if self.monitor is not None:
                was_timer = self.monitor.get_timer()
                self._rx.emit(self.monitor.on_heartbeat(self.now(), msg.get_srcSystem(), msg.get_srcComponent()))
                if was_timer is None:
                    self._wake.set()
        self._rx.dispatch(msg)

    async def _timers(self) -> None:
        while not self._closed:
            now = self.now()
            if self._hb_schedule is not None and self._hb_schedule.due(now):
                try:
                    self.send_heartbeat()
                except LinkClosed:
                    return
            if self.monitor is not None:
                self._rx.emit(self.monitor.handle_timer(now))
            deadlines = [d for d in (
                self._hb_schedule.get_timer() if self._hb_schedule else None,
                self.monitor.get_timer() if self.monitor else None) if d is not None]
            self._wake.clear()
            delay = max(0.0, min(deadlines) - self.now()) if deadlines else None
            try:
                async with self.timeout(delay):
                    await self._wake.wait()
            except TimeoutError:
                pass
