"""The camera seam: the `FrameSource` protocol every camera speaks, its error and its clock.

`FrameSource`: `start()` / `stop()` streaming, `await read_frame()` for the next frame (None at the end
of the stream), `aclose()`; `async for frame in source` starts it and reads until the end (`frames_of`).
`time_base` says which clock a source stamps frames with. The implementations (`gcs.perception.sources`,
`gcs.perception.realsense`) import this module; it imports none of them.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Literal, Protocol, runtime_checkable

from aerocommon.camera.wire import CameraFrame

__all__ = ["CameraSourceError", "FrameSource", "TimeBase", "frames_of"]

# the clock a source stamps frames with: vehicle time already, or the companion's clock (TIMESYNC maps it)
TimeBase = Literal["vehicle", "companion"]


class CameraSourceError(ConnectionError):
    """A frame source could not be opened or broke (host, file or device named in the message)."""


@runtime_checkable
class FrameSource(Protocol):
    """A camera: start/stop streaming, read the next frame, close.

    `time_base` says which clock the frames' `t_us` is on: "vehicle" (used as is) or "companion"
    (the GCS host's clock; `gcs.flight.frame_feed` maps it to vehicle time through TIMESYNC).
    """

    time_base: TimeBase

    @property
    def streaming(self) -> bool:
        """True between `start()` and `stop()`."""
        ...

    async def start(self) -> None:
        """Begin streaming (opens the connection, file or device on first use)."""
        ...

    async def stop(self) -> None:
        """Stop streaming; frames already in flight may still be read."""
        ...

    async def read_frame(self) -> CameraFrame | None:
        """The next frame (waits for it); None when the stream has ended."""
        ...

    async def aclose(self) -> None:
        """Stop and release the connection, file or device."""
        ...

    def __aiter__(self) -> AsyncIterator[CameraFrame]: ...


async def frames_of(source: FrameSource) -> AsyncIterator[CameraFrame]:
    """`async for` over a source: start it, read until the stream ends (sources' `__aiter__`)."""
    if not source.streaming:
        await source.start()
    while (frame := await source.read_frame()) is not None:
        yield frame
