"""The camera side of a flight: read a `FrameSource` in its own task, hand frames on in batches.

The lockstep loop waits until the frames the simulator announced in its echo have arrived
(`wait_for`), so every run sees the same frames at the same ticks.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging

from gcs.perception import CameraFrame, CameraSourceError, FrameSource

__all__ = ["FrameFeed"]

log = logging.getLogger(__name__)


class FrameFeed:
    """Frames of one source, counted and buffered until the control loop takes them."""

    def __init__(self, source: FrameSource) -> None:
        self.source = source
        self.received = 0  # frames read so far
        self._pending: list[CameraFrame] = []
        self._arrived = asyncio.Event()

    async def run(self) -> None:
        """Read until the stream ends or breaks (a broken camera is a warning, not a crash)."""
        try:
            while (frame := await self.source.read_frame()) is not None:
                self._pending.append(frame)
                self.received += 1
                self._arrived.set()
        except CameraSourceError as exc:
            log.warning("camera: %s", exc)

    def take(self) -> list[CameraFrame]:
        """The frames read since the last call, oldest first."""
        frames, self._pending = self._pending, []
        return frames

    async def wait_for(self, count: int, timeout_s: float) -> None:
        """Wait (at most `timeout_s`) until `count` frames have been read, while the source streams."""
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(timeout_s):
                while self.source.streaming and self.received < count:
                    self._arrived.clear()
                    await self._arrived.wait()
