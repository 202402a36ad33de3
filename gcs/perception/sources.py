"""Frame sources: one protocol (`FrameSource`), its implementations and the factory that builds them.

Every source speaks `FrameSource`: `start()` / `stop()` streaming, `await read_frame()` for the next
frame (None at the end of the stream), `aclose()`; `async for frame in source` starts it and reads
until the end. The GCS (`gcs.app`) uses only this protocol and builds a source with
`make_frame_source(FrameSourceConfig(...))`, so a new camera is one class plus one case there.

- `SimCameraSource`: the simulator's camera stream over TCP (the frame format and the start/stop
  requests are `aerocommon.camera.wire`). `stop()` asks the simulator to stop rendering for us.
- `ReplaySource` / `FrameRecorder`: a flight's frames recorded to one file (wire frames back to
  back) and played back; `recorded(frames, recorder)` tees a live source into a recording.
- `RealSenseSource` (`gcs.perception.realsense`): an Intel RealSense via `pyrealsense2` (hardware
  only; without the package or a device it raises `CameraSourceError` saying so).

This is the IO edge: the pipeline behind it only sees frames stamped with vehicle time.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
from collections.abc import AsyncIterable, AsyncIterator, Callable
from pathlib import Path
from types import TracebackType
from typing import Literal, Protocol, runtime_checkable

from pydantic import BaseModel, ConfigDict, Field

from aerocommon.camera.wire import (
    CMD_START,
    CMD_STOP,
    HEADER_STRUCT,
    CameraFrame,
    FrameHeader,
    decode_frame,
    encode_frame,
    encode_request,
)

__all__ = [
    "DEFAULT_STREAM_PORT",
    "CameraSourceError",
    "FrameRecorder",
    "FrameSource",
    "FrameSourceConfig",
    "ReplaySource",
    "SimCameraSource",
    "frames_of",
    "make_frame_source",
    "recorded",
]

# the bundled simulator's default camera-stream port (`aerograsp sim`, DESIGN.md); a contract number
DEFAULT_STREAM_PORT = 5601


class CameraSourceError(ConnectionError):
    """A frame source could not be opened or broke (host, file or device named in the message)."""


@runtime_checkable
class FrameSource(Protocol):
    """A camera: start/stop streaming, read the next frame, close."""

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


class SimCameraSource:
    """Client of the simulator's camera stream.

    Args:
        host, port: where the simulator's camera stream listens (default 127.0.0.1:5601).
        rate_hz: frame rate to ask for (0 = the camera's configured rate).
        connect_timeout_s: how long to wait for the connection.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = DEFAULT_STREAM_PORT,
        rate_hz: float = 0.0,
        connect_timeout_s: float = 5.0,
    ) -> None:
        self._host = host
        self._port = port
        self._rate_hz = rate_hz
        self._timeout_s = connect_timeout_s
        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None
        self.streaming = False

    async def _connect(self) -> None:
        try:
            async with asyncio.timeout(self._timeout_s):
                self._reader, self._writer = await asyncio.open_connection(self._host, self._port)
        except (OSError, TimeoutError) as exc:
            msg = f"camera stream tcp:{self._host}:{self._port}: cannot connect ({exc or 'timed out'})"
            raise CameraSourceError(msg) from exc

    async def start(self) -> None:
        """Ask for frames (connects on first use)."""
        if self._writer is None:
            await self._connect()
        writer = self._writer
        if writer is None:  # pragma: no cover - _connect either sets it or raises
            msg = f"camera stream tcp:{self._host}:{self._port}: not connected"
            raise CameraSourceError(msg)
        writer.write(encode_request(CMD_START, self._rate_hz))
        await writer.drain()
        self.streaming = True

    async def stop(self) -> None:
        """Ask the simulator to stop rendering for us (frames already on the wire still arrive)."""
        if self._writer is not None and self.streaming:
            self._writer.write(encode_request(CMD_STOP, self._rate_hz))
            await self._writer.drain()
        self.streaming = False

    def __aiter__(self) -> AsyncIterator[CameraFrame]:
        return frames_of(self)

    async def read_frame(self) -> CameraFrame | None:
        """The next frame, or None when the simulator closed the stream."""
        if self._reader is None:
            await self.start()
        reader = self._reader
        if reader is None:  # pragma: no cover - start either connects or raises
            msg = f"camera stream tcp:{self._host}:{self._port}: not connected"
            raise CameraSourceError(msg)
        try:
            head = await reader.readexactly(HEADER_STRUCT.size)
            header = FrameHeader.unpack(head)
            return decode_frame(header, await reader.readexactly(header.payload_size))
        except asyncio.IncompleteReadError:
            return None
        except ConnectionError as exc:
            msg = f"camera stream tcp:{self._host}:{self._port}: connection lost ({exc})"
            raise CameraSourceError(msg) from exc

    async def aclose(self) -> None:
        """Stop the stream and close the connection."""
        writer, self._writer, self._reader = self._writer, None, None
        self.streaming = False
        if writer is not None:
            with contextlib.suppress(ConnectionError):
                writer.write(encode_request(CMD_STOP, self._rate_hz))
            writer.close()
            with contextlib.suppress(ConnectionError):
                await writer.wait_closed()


class FrameRecorder:
    """Writes frames to one file in the wire format, back to back (`ReplaySource` reads it)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("wb")
        self.frames_written = 0

    def write(self, frame: CameraFrame) -> None:
        """Append one frame."""
        self._file.write(encode_frame(frame))
        self.frames_written += 1

    def close(self) -> None:
        """Flush and close the file."""
        self._file.close()

    def __enter__(self) -> FrameRecorder:
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


class ReplaySource:
    """Plays back a `FrameRecorder` file.

    Args:
        path: the recording.
        realtime: pace frames by their timestamps (wall clock; for viewing); default as fast as read.
    """

    def __init__(self, path: str | os.PathLike[str], realtime: bool = False) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            msg = f"camera replay {self.path}: no such file"
            raise CameraSourceError(msg)
        self._realtime = realtime
        self._file = self.path.open("rb")
        self._running = asyncio.Event()
        self._first: tuple[int, float] | None = None  # (frame t_us, loop time) of the first frame played

    @property
    def streaming(self) -> bool:
        return self._running.is_set()

    async def start(self) -> None:
        """Play (again, from where it stopped)."""
        self._running.set()

    async def stop(self) -> None:
        """Pause: `read_frame` waits until `start()`."""
        self._running.clear()
        self._first = None  # realtime pacing restarts at the next frame

    def __aiter__(self) -> AsyncIterator[CameraFrame]:
        return frames_of(self)

    async def read_frame(self) -> CameraFrame | None:
        """The next recorded frame, or None at the end of the file (a truncated tail is ignored)."""
        await self._running.wait()
        head = self._file.read(HEADER_STRUCT.size)
        if len(head) < HEADER_STRUCT.size:
            return None
        header = FrameHeader.unpack(head)
        payload = self._file.read(header.payload_size)
        if len(payload) < header.payload_size:
            return None
        frame = decode_frame(header, payload)
        loop = asyncio.get_running_loop()
        if self._realtime:
            if self._first is None:
                self._first = (frame.t_us, loop.time())
            await asyncio.sleep(max(0.0, self._first[1] + (frame.t_us - self._first[0]) * 1e-6 - loop.time()))
        else:
            await asyncio.sleep(0)  # let other tasks run between frames
        return frame

    async def aclose(self) -> None:
        """Close the file."""
        self._running.clear()
        self._file.close()


async def recorded(source: AsyncIterable[CameraFrame], recorder: FrameRecorder) -> AsyncIterator[CameraFrame]:
    """Yield the frames of `source` (e.g. a `FrameSource`), writing each to `recorder` first."""
    async for frame in source:
        recorder.write(frame)
        yield frame


# ----------------------------------------------------------------------------------------- factory

class FrameSourceConfig(BaseModel):
    """Which camera the GCS reads, and how (`make_frame_source` builds it)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["sim", "replay", "realsense"] = Field("sim", description="sim stream, replay file or RealSense.")
    host: str = Field("127.0.0.1", description="sim: camera stream host.")
    port: int = Field(DEFAULT_STREAM_PORT, ge=0, le=65535, description="sim: camera stream TCP port; 5601.")
    rate_hz: float = Field(0.0, ge=0.0, description="sim: frame rate to ask for (0 = the camera's); realsense: "
                           "stream rate (0 = 30 Hz).")
    connect_timeout_s: float = Field(5.0, gt=0.0, description="sim: how long to wait for the connection [s].")
    path: Path | None = Field(None, description="replay: the recording.")
    realtime: bool = Field(False, description="replay: pace frames by their timestamps.")
    width_px: int = Field(640, gt=0, description="realsense: stream width.")
    height_px: int = Field(480, gt=0, description="realsense: stream height.")


def make_frame_source(cfg: FrameSourceConfig, *,
                      vehicle_time_us: Callable[[float], int] | None = None) -> FrameSource:
    """The frame source `cfg` names (not started yet).

    `vehicle_time_us` maps host monotonic time to vehicle time; sources that stamp frames on the host
    (RealSense) need it.

    Raises:
        CameraSourceError: the source cannot be built (missing file, package or clock map).
    """
    match cfg.kind:
        case "sim":
            return SimCameraSource(cfg.host, cfg.port, rate_hz=cfg.rate_hz, connect_timeout_s=cfg.connect_timeout_s)
        case "replay":
            if cfg.path is None:
                msg = "camera replay: no recording given (path)"
                raise CameraSourceError(msg)
            return ReplaySource(cfg.path, realtime=cfg.realtime)
        case "realsense":
            from gcs.perception.realsense import RealSenseSource  # hardware only: imported on demand

            if vehicle_time_us is None:
                msg = "RealSense source: needs the link's host -> vehicle time map to stamp frames"
                raise CameraSourceError(msg)
            return RealSenseSource(cfg.width_px, cfg.height_px, int(cfg.rate_hz or 30), vehicle_time_us)
