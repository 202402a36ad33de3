"""Frames lost on the way, counted from the gaps in each sender's MAVLink sequence numbers.

Every sender (system, component) numbers its frames 0-255 and wraps. A frame whose number is k
ahead of the one expected means k frames were lost (as MAVProxy and QGroundControl count link
loss). A number behind the expected one (a duplicate, a reordered frame, a sender that restarted)
is counted apart and never as up to 255 losses. Sans-IO: fed by `MavConnection` per decoded frame.
"""

from __future__ import annotations

__all__ = ["SequenceGaps"]

_AHEAD_MAX = 128  # a jump of more than half the ring is a frame from the past, not 128+ losses


class SequenceGaps:
    """Per-sender sequence tracking: received, lost (gaps) and out-of-order frames."""

    def __init__(self) -> None:
        self._next: dict[tuple[int, int], int] = {}
        self.received: dict[int, int] = {}  # per source system
        self.lost: dict[int, int] = {}  # per source system
        self.out_of_order = 0

    def update(self, system_id: int, component_id: int, seq: int) -> None:
        """One decoded frame from (system_id, component_id) with sequence number ``seq``."""
        key = (system_id, component_id)
        expected = self._next.get(key)
        self.received[system_id] = self.received.get(system_id, 0) + 1
        if expected is not None and seq != expected:
            ahead = (seq - expected) & 0xFF
            if ahead < _AHEAD_MAX:
                self.lost[system_id] = self.lost.get(system_id, 0) + ahead
            else:
                self.out_of_order += 1
                return  # keep expecting the newer number
        self._next[key] = (seq + 1) & 0xFF

    def loss_fraction(self, system_id: int) -> float:
        """Lost / (lost + received) of one system's frames (0 before any)."""
        lost, got = self.lost.get(system_id, 0), self.received.get(system_id, 0)
        return lost / (lost + got) if lost + got else 0.0
