"""Time-outs on a stepped clock: vehicle time granted in lockstep instead of the wall clock.

A lockstep run must not depend on machine speed (DESIGN.md), so every time-out on its path (a
COMMAND_ACK, a PARAM_VALUE, the GCS's own HEARTBEAT schedule) counts vehicle time, which only moves
when the simulator echoes a grant. :class:`SteppedTimebase` holds that time; ``advance(t)`` fires
the timers that are due, in deadline order. ``timeout(delay)`` is the drop-in for
``asyncio.timeout(delay)``: it raises ``TimeoutError`` once ``delay`` of *stepped* time has passed
(an ``asyncio.Timeout`` without a deadline, expired by the clock). ``MavConnection.use_timebase``
puts a connection's time-outs on it; without one, they stay on the loop's clock (real time).
"""

from __future__ import annotations

import asyncio
import contextlib
import heapq
import itertools
from collections.abc import AsyncIterator, Callable

__all__ = ["SteppedTimebase"]


class SteppedTimebase:
    """A clock that jumps when told (``advance``) and the timers that wait for it."""

    def __init__(self, t_s: float = 0.0) -> None:
        self.t_s = t_s
        self._heap: list[tuple[float, int, Callable[[], None]]] = []
        self._seq = itertools.count()  # ties fire in the order they were set (determinism)
        self._cancelled: set[int] = set()

    def now(self) -> float:
        return self.t_s

    def call_at(self, t_s: float, callback: Callable[[], None]) -> Callable[[], None]:
        """Run ``callback`` when the clock reaches ``t_s``; returns a canceller."""
        n = next(self._seq)
        heapq.heappush(self._heap, (t_s, n, callback))
        return lambda: self._cancelled.add(n)

    def advance(self, t_s: float) -> None:
        """Move the clock to ``t_s`` (never back) and fire the timers due by then."""
        self.t_s = max(self.t_s, t_s)
        while self._heap and self._heap[0][0] <= self.t_s + 1e-9:
            _, n, callback = heapq.heappop(self._heap)
            if n in self._cancelled:
                self._cancelled.discard(n)
                continue
            callback()

    @contextlib.asynccontextmanager
    async def timeout(self, delay_s: float | None) -> AsyncIterator[None]:
        """``asyncio.timeout`` on this clock: TimeoutError once ``delay_s`` has passed (None: never)."""
        async with asyncio.timeout(None) as cm:
            cancel = None
            if delay_s is not None:
                loop = asyncio.get_running_loop()
                cancel = self.call_at(self.t_s + max(0.0, delay_s), lambda: cm.reschedule(loop.time()))
            try:
                yield
            finally:
                if cancel is not None:
                    cancel()
