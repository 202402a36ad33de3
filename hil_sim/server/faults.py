"""Link faults of the simulated vehicle: packet loss and latency per direction and a link drop (sans-IO).

The server pushes every outbound (downlink) and inbound (uplink) MAVLink frame through
:class:`LinkFaults`, stamped with vehicle time, and pops what is due. Everything is decided in
vehicle time with a seeded generator, so a lockstep run with faults is deterministic. A frame is
lost with the direction's probability; a kept frame is delivered ``latency_s`` (vehicle time) later,
in order; while the link is dropped (``link_drop_start_s`` for ``link_drop_duration_s``) nothing
passes either way, including frames that were in flight. The simulator's own lockstep control
messages bypass the faults (they are not part of the vehicle's link).

The sensor faults of ``FaultsConfig``/``SimConfig`` are wired elsewhere: wind and load-cell noise/bias
live in the physics (``hil_sim.physics.wind``, ``hil_sim.physics.sensors``), camera dropouts are drawn here (:meth:`camera_frame_lost`) by the server's
camera loop.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from hil_sim.config.sim import FaultsConfig

__all__ = ["FaultStats", "LinkFaults"]

T = TypeVar("T")
U = TypeVar("U")  # what the uplink carries (the server queues decoded messages)
D = TypeVar("D")  # what the downlink carries (the server queues (link, frame) pairs)


@dataclass(slots=True)
class FaultStats:
    """Frames lost per direction and camera frames dropped."""

    uplink_lost: int = 0
    downlink_lost: int = 0
    dropped_by_outage: int = 0
    camera_frames_lost: int = 0


class _Line(Generic[T]):
    def __init__(self, loss: float, latency_s: float) -> None:
        self.loss = loss
        self.latency_s = latency_s
        self.queue: deque[tuple[float, T]] = deque()


class LinkFaults(Generic[U, D]):
    """Loss, latency and outage on both directions of the simulated link.

    Args:
        config: the ``faults`` section of the sim config.
        seed: seed of the generator that draws the losses.
    """

    def __init__(self, config: FaultsConfig | None = None, seed: int = 0) -> None:
        self.config = config or FaultsConfig()
        self._rng = np.random.default_rng(seed)
        self.stats = FaultStats()
        c = self.config
        self._up: _Line[U] = _Line(c.uplink_loss, c.uplink_latency_s)
        self._down: _Line[D] = _Line(c.downlink_loss, c.downlink_latency_s)

    @property
    def passthrough(self) -> bool:
        """True when no link fault is configured (the server may skip the queues)."""
        c = self.config
        return (c.uplink_loss == 0.0 and c.downlink_loss == 0.0 and c.uplink_latency_s == 0.0
                and c.downlink_latency_s == 0.0 and (c.link_drop_start_s is None or c.link_drop_duration_s <= 0.0))

    def link_down(self, t_s: float) -> bool:
        """True while the configured link outage lasts."""
        c = self.config
        return c.link_drop_start_s is not None and c.link_drop_start_s <= t_s < c.link_drop_start_s + c.link_drop_duration_s

    def _push(self, line: _Line[T], t_s: float, frame: T, up: bool) -> None:
        if self.link_down(t_s):
            self.stats.dropped_by_outage += 1
            return
        if line.loss > 0.0 and self._rng.random() < line.loss:
            if up:
                self.stats.uplink_lost += 1
            else:
                self.stats.downlink_lost += 1
            return
        line.queue.append((t_s + line.latency_s, frame))

    def _pop(self, line: _Line[T], t_s: float) -> list[T]:
        out: list[T] = []
        q = line.queue
        while q and q[0][0] <= t_s + 1e-12:
            due_s, frame = q.popleft()
            if self.link_down(due_s):
                self.stats.dropped_by_outage += 1
                continue
            out.append(frame)
        return out

    def uplink(self, t_s: float, frame: U) -> None:
        """A frame from the GCS arrived at vehicle time ``t_s``."""
        self._push(self._up, t_s, frame, up=True)

    def downlink(self, t_s: float, frame: D) -> None:
        """A frame for the GCS was produced at vehicle time ``t_s``."""
        self._push(self._down, t_s, frame, up=False)

    def pop_uplink(self, t_s: float) -> list[U]:
        """Inbound frames due for processing by vehicle time ``t_s``."""
        return self._pop(self._up, t_s)

    def pop_downlink(self, t_s: float) -> list[D]:
        """Outbound frames due for sending by vehicle time ``t_s``."""
        return self._pop(self._down, t_s)

    def camera_frame_lost(self) -> bool:
        """Draw whether the next camera frame is dropped (``camera_dropout`` probability)."""
        p = self.config.camera_dropout
        lost = p > 0.0 and self._rng.random() < p
        if lost:
            self.stats.camera_frames_lost += 1
        return lost
