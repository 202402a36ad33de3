"""The flight's link-loss judgement (sans-IO): silent for too long means lost.

Anything the autopilot sends shows the link alive: its HEARTBEAT and its telemetry alike. On the
HEARTBEAT alone (1 Hz), three lost in a row under a lossy link would abort a flight whose telemetry
still arrives at 100 Hz (docs/deviations.md). The clock is the caller's: echoed vehicle time in
lockstep (deterministic), the wall clock otherwise.
"""

from __future__ import annotations

__all__ = ["LinkWatchdog"]


class LinkWatchdog:
    """Tracks a count of messages heard and says how long it has not grown.

    Args:
        limit_s: silence that is a lost link [s] (the mission's `timeouts.link_lost_s`).
        heard: the count so far (e.g. `VehicleStateTracker.heard`).
        t_s: the clock now [s].
    """

    def __init__(self, limit_s: float, heard: int, t_s: float) -> None:
        self.limit_s = limit_s
        self._heard, self._heard_t_s = heard, t_s
        self.silent_s = 0.0

    def update(self, heard: int, t_s: float) -> bool:
        """Feed the count and the clock; True when the link counts as lost (silent over the limit)."""
        if heard != self._heard:
            self._heard, self._heard_t_s = heard, t_s
        self.silent_s = t_s - self._heard_t_s
        return self.silent_s > self.limit_s
