"""A wire with a size (issue 24): a serial link's byte budget, queueing, serialisation delay and a bounded buffer.

One :class:`SerialWire` per link and direction for the ``radio``/``usb``/``custom`` kinds of
``sim.realism.link``. A frame pushed at vehicle time ``t`` waits for the frames before it, then takes
``len / capacity`` on the wire (8N1: ``baud / 10`` bytes/s); it is delivered when its last byte has
left. The buffer in front of the wire is bounded, as a SiK radio's serial buffer: a frame that does not
fit is dropped whole (a SiK radio drops the bytes; a frame with missing bytes fails its CRC, so the
reader loses exactly that frame). :class:`RadioStatus` builds the RADIO_STATUS a SiK radio injects
once a second (system 51, component 68 = MAV_COMP_ID_TELEMETRY_RADIO) with its buffer fill.
Sans-IO: the server pushes and pops at vehicle time.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Generic, TypeVar

from mavlink_dialect import jamming_gripper as mav

__all__ = ["RADIO_COMPONENT_ID", "RADIO_SYSTEM_ID", "RadioStatus", "SerialWire", "WireStats"]

T = TypeVar("T")

RADIO_SYSTEM_ID = 51  # SiK firmware's RADIO_STATUS source (mavlink.c: sysid '3', compid 'D')
RADIO_COMPONENT_ID = 68


@dataclass(slots=True)
class WireStats:
    """What one direction of a wire carried and dropped."""

    delivered_frames: int = 0
    delivered_bytes: int = 0
    dropped_frames: int = 0
    dropped_bytes: int = 0
    max_queue_bytes: int = 0


class SerialWire(Generic[T]):
    """One direction of a serial link (see the module docstring).

    Args:
        capacity_b_s: bytes per second the wire carries (baud / 10).
        buffer_b: bytes the buffer in front of the wire holds (frames in it wait; more are dropped).
    """

    def __init__(self, capacity_b_s: float, buffer_b: int) -> None:
        if capacity_b_s <= 0.0 or buffer_b <= 0:
            msg = f"SerialWire: capacity {capacity_b_s} B/s and buffer {buffer_b} B must be positive"
            raise ValueError(msg)
        self.capacity_b_s = capacity_b_s
        self.buffer_b = buffer_b
        self._free_at = 0.0  # when the wire finishes the last queued byte
        self._queue: deque[tuple[float, int, T]] = deque()  # (delivery time, size, item)
        self.stats = WireStats()

    def queued_bytes(self, t_s: float) -> int:
        """Bytes not yet off the wire at ``t_s`` (the buffer's fill)."""
        return sum(size for due, size, _ in self._queue if due > t_s)

    def waiting(self, t_s: float) -> list[T]:
        """The items not yet off the wire at ``t_s``, in order."""
        return [item for due, _, item in self._queue if due > t_s]

    def push(self, t_s: float, item: T, size_b: int) -> bool:
        """Queue ``item`` of ``size_b`` bytes at ``t_s``; False (dropped) when the buffer has no room."""
        fill = self.queued_bytes(t_s)
        if fill + size_b > self.buffer_b:
            self.stats.dropped_frames += 1
            self.stats.dropped_bytes += size_b
            return False
        start = max(t_s, self._free_at)
        self._free_at = start + size_b / self.capacity_b_s
        self._queue.append((self._free_at, size_b, item))
        self.stats.max_queue_bytes = max(self.stats.max_queue_bytes, fill + size_b)
        return True

    def pop(self, t_s: float) -> list[T]:
        """The items whose last byte has left the wire by ``t_s``, in order."""
        out: list[T] = []
        q = self._queue
        while q and q[0][0] <= t_s + 1e-9:
            _, size, item = q.popleft()
            self.stats.delivered_frames += 1
            self.stats.delivered_bytes += size
            out.append(item)
        return out


class RadioStatus:
    """SiK's RADIO_STATUS, once per vehicle second, from the radio's own identity (unsigned)."""

    def __init__(self, rssi: int = 200, noise: int = 40) -> None:
        self._mav = mav.MAVLink(None, srcSystem=RADIO_SYSTEM_ID, srcComponent=RADIO_COMPONENT_ID)
        self._mav.robust_parsing = True
        self._rssi, self._noise = rssi, noise
        self._next_s = 0.0

    def due(self, t_s: float, down: SerialWire[bytes], up_dropped: int) -> bytes | None:
        """The encoded RADIO_STATUS frame when one is due at ``t_s``, else None."""
        if t_s + 1e-9 < self._next_s:
            return None
        self._next_s = t_s + 1.0
        free = max(0, down.buffer_b - down.queued_bytes(t_s))
        txbuf = round(100 * free / down.buffer_b)  # % of the radio's serial buffer free
        rxerrors = min(65535, up_dropped + down.stats.dropped_frames)  # serial overruns
        msg = self._mav.radio_status_encode(self._rssi, self._rssi, txbuf, self._noise, self._noise, rxerrors, 0)
        return bytes(msg.pack(self._mav))
