"""The camera side of a flight: read a `FrameSource` in its own task, hand frames on in batches.

The lockstep loop waits until the frames the simulator announced in its echo have arrived
(`wait_for`), so every run sees the same frames at the same ticks. Frames of a source on the
companion's clock (`time_base` "companion") are put on vehicle time through the TIMESYNC estimate
(`gcs.link.timesync`); until it has enough samples they are counted (`unsynced`) and dropped.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging

from gcs.link.timesync import TimesyncEstimator
from gcs.perception import CameraFrame, CameraSourceError, FrameSource

__all__ = ["FrameFeed"]

log = logging.getLogger(__name__)


class FrameFeed:
    """Frames of one source, counted and buffered until the control loop takes them."""

    def __init__(self, source: FrameSource, clock: TimesyncEstimator | None = None) -> None:
        self.source = source
        self.clock = clock if source.time_base == "companion" else None
        self.received = 0  # frames read so far
        self.unsynced = 0  # companion-clock frames dropped before TIMESYNC was ready
        self.source_stamps: dict[int, int] = {}  # seq -> the source's own stamp [us] (recordings)
        self._pending: list[CameraFrame] = []
        self._arrived = asyncio.Event()

    async def run(self) -> None:
        """Read until the stream ends or breaks (a broken camera is a warning, not a crash)."""
        try:
            while (frame := await self.source.read_frame()) is not None:
                self.received += 1
                if self.clock is not None:
                    if not self.clock.ready:
                        self.unsynced += 1
                        self._arrived.set()
                        continue
                    self.source_stamps[frame.seq] = frame.t_us
                    frame = dataclasses.replace(frame, t_us=self.clock.to_vehicle_us(frame.t_us))
                self._pending.append(frame)
                self._arrived.set()
        except CameraSourceError as exc:
            log.warning("camera: %s", exc)

    @property
    def has_frames(self) -> bool:
        """A frame on vehicle time has arrived (taken or not)."""
        return self.received > self.unsynced

    def take(self) -> list[CameraFrame]:
        """The frames read since the last call, oldest first."""
        frames, self._pending = self._pending, []
        return frames

    async def wait_for(self, count: int, timeout_s: float) -> bool:
        """Wait (at most `timeout_s`) until `count` frames have been read, while the source streams;
        False when they did not all arrive in time."""
        if not (self.source.streaming and self.received < count):
            return True  # the usual lockstep tick: no timer to schedule and cancel (issue 16)
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(timeout_s):
                while self.source.streaming and self.received < count:
                    self._arrived.clear()
                    await self._arrived.wait()
        return not (self.source.streaming and self.received < count)
