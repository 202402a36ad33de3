"""Offboard setpoint streaming with a client-side dead-man.

Theory of operation
-------------------
An autopilot keeps external control (PX4 OFFBOARD) only while setpoints keep coming (PX4:
within COM_OF_LOSS_T, 1 s by default; `gcs.autopilot.SetpointRules` holds the rate rule);
the stream itself is the offboard heartbeat. :class:`SetpointStream` is the sans-IO
rule: the core ``update(now, msg)``s the latest setpoint whenever it has a new one; the
stream asks to be woken every ``1 / rate_hz`` (``get_timer``) and ``handle_timer(now)``
returns the message to (re-)send. If the core has not refreshed the setpoint for
``deadman_s`` the stream stops sending (``tripped``): a stalled core must not keep
the vehicle flying on a stale command; the autopilot's offboard-loss failsafe takes over. The
next ``update`` resumes the stream.

:class:`SetpointStreamer` runs that rule on a :class:`MavConnection` in a task.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import TYPE_CHECKING

from gcs.link.errors import LinkClosed
from mavlink_dialect.codec import MAVLinkMessage

if TYPE_CHECKING:
    from gcs.link.connection import MavConnection

__all__ = ["SetpointStream", "SetpointStreamer"]

log = logging.getLogger(__name__)


class SetpointStream:
    """Re-send the latest setpoint at ``rate_hz``; stop when it is older than ``deadman_s``.

    Args:
        rate_hz: send rate [Hz] (MAVSDK streams at 20 Hz; the profile's `min_rate_hz` is the floor, PX4: > 2 Hz).
        deadman_s: age of the latest setpoint after which sending stops [s].
    """

    def __init__(self, rate_hz: float = 20.0, deadman_s: float = 0.5) -> None:
        if not rate_hz > 0.0 or not deadman_s > 0.0:
            msg = f"rate_hz and deadman_s must be > 0 (got {rate_hz}, {deadman_s})"
            raise ValueError(msg)
        self.period_s = 1.0 / rate_hz
        self.deadman_s = deadman_s
        self.setpoint: MAVLinkMessage | None = None
        self.updated_t_s: float | None = None
        self.tripped = False
        self.trip_count = 0
        self.sent = 0
        self._next_t_s: float | None = None

    @property
    def active(self) -> bool:
        return self.setpoint is not None and not self.tripped

    def update(self, now: float, setpoint: MAVLinkMessage) -> None:
        """The core's new setpoint at ``now``; it goes out at the next timer (send at once if new)."""
        self.setpoint = setpoint
        self.updated_t_s = now
        if self.tripped or self._next_t_s is None:
            self.tripped = False
            self._next_t_s = now

    def stop(self) -> None:
        """Stop streaming (e.g. leaving external control on purpose); ``update`` restarts."""
        self.setpoint = None
        self.updated_t_s = None
        self._next_t_s = None

    def get_timer(self) -> float | None:
        return self._next_t_s if self.active else None

    def handle_timer(self, now: float) -> MAVLinkMessage | None:
        """The message to send at ``now`` (None: nothing due, stopped or dead-man tripped)."""
        if not self.active or self._next_t_s is None or now < self._next_t_s:
            return None
        assert self.updated_t_s is not None
        if now - self.updated_t_s > self.deadman_s:
            self.tripped = True
            self.trip_count += 1
            self._next_t_s = None
            return None
        # Fixed cadence; after a stall (now far past the slot) restart from now, no burst.
        nxt = self._next_t_s + self.period_s
        self._next_t_s = nxt if nxt > now else now + self.period_s
        self.sent += 1
        return self.setpoint


class SetpointStreamer:
    """Runs a :class:`SetpointStream` on a connection (a task started by :meth:`start`).

    Args:
        on_trip: called (in the task) when the dead-man stops the stream.
        clock: monotonic time [s]; default the loop's clock (a wall-clock IO-edge timer).
    """

    def __init__(self, conn: MavConnection, rate_hz: float = 20.0, deadman_s: float = 0.5, *,
                 on_trip: Callable[[], None] | None = None, clock: Callable[[], float] | None = None) -> None:
        self.conn = conn
        self.stream = SetpointStream(rate_hz, deadman_s)
        self._on_trip = on_trip
        self._clock = clock
        self._wake = asyncio.Event()
        self._task: asyncio.Task[None] | None = None

    def now(self) -> float:
        return self._clock() if self._clock is not None else asyncio.get_running_loop().time()

    def update(self, setpoint: MAVLinkMessage) -> None:
        """Refresh the setpoint (and the dead-man); starts the task if needed."""
        self.stream.update(self.now(), setpoint)
        self.start()
        self._wake.set()

    def stop(self) -> None:
        self.stream.stop()
        self._wake.set()

    def start(self) -> None:
        if self._task is None or self._task.done():
            self._task = asyncio.create_task(self.run(), name="setpoint-streamer")

    async def aclose(self) -> None:
        self.stream.stop()
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except (asyncio.CancelledError, Exception):  # noqa: BLE001 - closing anyway
                pass
            self._task = None

    async def run(self) -> None:
        """Send setpoints until the connection closes (run it in a TaskGroup or via start())."""
        while not self.conn.closed:
            was_tripped = self.stream.tripped
            msg = self.stream.handle_timer(self.now())
            if msg is not None:
                try:
                    self.conn.send(msg)
                except LinkClosed:
                    return
            elif self.stream.tripped and not was_tripped:
                log.warning("setpoint dead-man: no new setpoint for %.2f s, stream stopped",
                            self.stream.deadman_s)
                if self._on_trip is not None:
                    self._on_trip()
            timer = self.stream.get_timer()
            self._wake.clear()
            delay = None if timer is None else max(0.0, timer - self.now())
            try:
                async with asyncio.timeout(delay):
                    await self._wake.wait()
            except TimeoutError:
                pass
