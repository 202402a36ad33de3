"""PX4's mavlink rate limiter for one link (``Mavlink::update_rate_mult`` and ``MavlinkStream::update``).

PX4 sums the bytes per second its configured streams need (average message size x rate), keeps the
constant-rate streams (HEARTBEAT) whole, and scales every other stream's interval by
``1 / rate_mult`` with ``rate_mult = min(1, (data_rate - const_rate) / rate)``; without hardware flow
control ``data_rate`` is half the serial byte rate (``baud / 20``). Replies (COMMAND_ACK,
PARAM_VALUE, STATUSTEXT, one-shot REQUEST_MESSAGE answers) are not streams and always go out.
Sans-IO: :meth:`admit` is asked, at vehicle time, for every outbound stream message of the link.
"""

from __future__ import annotations

import math

__all__ = ["CONST_RATE_IDS", "LinkRateLimiter"]

CONST_RATE_IDS = frozenset({0})  # HEARTBEAT: PX4's const_rate() streams are never scaled
_MULT_FLOOR = 0.05  # PX4: rate_mult = math::constrain(..., 0.05f, 1.0f)
_RECOMPUTE_S = 1.0  # PX4 recomputes rate_mult about once a second (every update_rate_mult call)
_TICK_SLACK_S = 0.005  # half the autopilot tick: a due message is not pushed to the next tick


class LinkRateLimiter:
    """Decimates stream messages so their bytes fit the link's data rate (see module docstring).

    Args:
        data_rate_b_s: PX4's data rate for the link [bytes/s]; None = unlimited.
    """

    def __init__(self, data_rate_b_s: float | None) -> None:
        self.data_rate_b_s = data_rate_b_s
        self.rate_mult = 1.0
        self._size: dict[int, float] = {}
        self._next: dict[int, float] = {}
        self._t_mult = -math.inf
        self.sent_bytes = 0
        self.dropped = 0

    def update_rate_mult(self, t_s: float, intervals_s: dict[int, float]) -> float:
        """Recompute ``rate_mult`` from the configured stream intervals (at most once a second)."""
        if self.data_rate_b_s is None or t_s - self._t_mult < _RECOMPUTE_S:
            return self.rate_mult
        self._t_mult = t_s
        const = rate = 0.0
        for msg_id, period in intervals_s.items():
            if period <= 0.0:
                continue
            need = self._size.get(msg_id, 40.0) / period
            if msg_id in CONST_RATE_IDS:
                const += need
            else:
                rate += need
        self.rate_mult = 1.0 if rate <= 0.0 else max(_MULT_FLOOR, min(1.0, (self.data_rate_b_s - const) / rate))
        return self.rate_mult

    def admit(self, t_s: float, msg_id: int, interval_s: float | None) -> bool:
        """Whether a stream message of ``msg_id`` (configured ``interval_s``) goes out at ``t_s``."""
        if self.data_rate_b_s is None or interval_s is None or msg_id in CONST_RATE_IDS:
            return True
        due = self._next.get(msg_id, -math.inf)
        if t_s + 1e-9 < due:
            self.dropped += 1
            return False
        self._next[msg_id] = t_s + interval_s / self.rate_mult - _TICK_SLACK_S
        return True

    def record(self, msg_id: int, size_b: int) -> None:
        """A message that went out (stream or reply): its size feeds the average and the byte count."""
        avg = self._size.get(msg_id)
        self._size[msg_id] = float(size_b) if avg is None else 0.9 * avg + 0.1 * size_b
        self.sent_bytes += size_b
