"""Peer heartbeat tracking and our own heartbeat schedule, as sans-IO units.

Theory of operation
-------------------
:class:`HeartbeatMonitor` is told when a peer HEARTBEAT arrives (``on_heartbeat(now, ...)``)
and asks to be woken (``get_timer()``) at the instant the peer would be declared lost:
``last + timeout_s``. ``handle_timer(now)`` then returns ``[LinkLost]`` if nothing came
in between. The next heartbeat returns ``[LinkRecovered]``. The first ever heartbeat
returns ``[PeerConnected]``; before it there is no timer (a link that never came up is
the caller's connect time-out, not a loss). Time is any monotonic clock in seconds.

:class:`HeartbeatSchedule` says when our own next HEARTBEAT is due (1 Hz by default).
"""

from __future__ import annotations

from gcs.link.events import LinkEvent, LinkLost, LinkRecovered, PeerConnected

__all__ = ["HeartbeatMonitor", "HeartbeatSchedule"]


class HeartbeatMonitor:
    """Declares the peer lost after ``timeout_s`` without a HEARTBEAT, and recovered on the next.

    Args:
        timeout_s: silence that means the link is lost [s] (MAVSDK uses 3 s).
    """

    def __init__(self, timeout_s: float = 3.0) -> None:
        if not timeout_s > 0.0:
            msg = f"heartbeat timeout_s must be > 0 (got {timeout_s})"
            raise ValueError(msg)
        self.timeout_s = timeout_s
        self.last_heartbeat_t_s: float | None = None
        self.lost = False
        self._lost_at: float | None = None
        self.loss_count = 0

    @property
    def connected(self) -> bool:
        """A heartbeat was seen and the link is not lost."""
        return self.last_heartbeat_t_s is not None and not self.lost

    def on_heartbeat(self, now: float, system_id: int = 0, component_id: int = 0) -> list[LinkEvent]:
        """Record a peer HEARTBEAT received at ``now``; return the events it causes."""
        events: list[LinkEvent] = []
        if self.last_heartbeat_t_s is None:
            events.append(PeerConnected(now, system_id, component_id))
        elif self.lost:
            assert self._lost_at is not None
            events.append(LinkRecovered(now, now - self.last_heartbeat_t_s))
            self.lost = False
            self._lost_at = None
        self.last_heartbeat_t_s = now
        return events

    def get_timer(self) -> float | None:
        """When to call :meth:`handle_timer` next (None: nothing pending)."""
        if self.last_heartbeat_t_s is None or self.lost:
            return None
        return self.last_heartbeat_t_s + self.timeout_s

    def handle_timer(self, now: float) -> list[LinkEvent]:
        """Check for loss at ``now``; return ``[LinkLost]`` once per outage."""
        deadline = self.get_timer()
        if deadline is None or now < deadline:
            return []
        assert self.last_heartbeat_t_s is not None
        self.lost = True
        self._lost_at = now
        self.loss_count += 1
        return [LinkLost(now, self.last_heartbeat_t_s, self.timeout_s)]


class HeartbeatSchedule:
    """When our own HEARTBEAT is due: at start, then every ``1 / rate_hz`` seconds."""

    def __init__(self, rate_hz: float = 1.0) -> None:
        if not rate_hz > 0.0:
            msg = f"heartbeat rate_hz must be > 0 (got {rate_hz})"
            raise ValueError(msg)
        self.period_s = 1.0 / rate_hz
        self._next: float | None = None

    def get_timer(self) -> float | None:
        return self._next

    def due(self, now: float) -> bool:
        """True if a heartbeat should go out at ``now``; advances the schedule when it does."""
        if self._next is None or now >= self._next:
            # Skip missed slots instead of bursting after a stall.
            self._next = now + self.period_s if self._next is None or now - self._next > self.period_s \
                else self._next + self.period_s
            return True
        return False
