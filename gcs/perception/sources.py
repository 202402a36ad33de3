"""Frame sources: one interface (an async iterator of `CameraFrame`s) and its implementations.

- `SimCameraSource`: the simulator's camera stream over TCP (protocol in `hil_sim.camera_stream`,
  frame format in `aerocommon.camera.wire`). `pause()` / `resume()` stop and restart the stream,
  so the simulator renders only while perception is needed.
- `ReplaySource` / `FrameRecorder`: a flight's frames recorded to one file (wire frames back to
  back) and played back; `recorded(source, recorder)` tees a live source into a recording.
- `RealSenseSource`: an Intel RealSense via `pyrealsense2`, only when that package imports.

This is the IO edge: the pipeline behind it only sees frames stamped with vehicle time.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import time
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from types import TracebackType
from typing import Any, Protocol, runtime_checkable

import numpy as np

from aerocommon.camera.wire import (
    CMD_START,
    CMD_STOP,
    HEADER_STRUCT,
    CameraFrame,
    FrameHeader,
    Intrinsics,
    decode_frame,
    encode_frame,
    encode_request,
)

__all__ = [
    "CameraSourceError",
    "FrameRecorder",
    "FrameSource",
    "RealSenseSource",
    "ReplaySource",
    "SimCameraSource",
    "realsense_available",
    "recorded",
]

_DEFAULT_PORT = 5601  # hil_sim.camera_stream.DEFAULT_PORT (the GCS does not import the simulator)


class CameraSourceError(ConnectionError):
    """A frame source could not be opened or broke (host, file or device named in the message)."""


@runtime_checkable
class FrameSource(Protocol):
    """Anything that yields camera frames: `async for frame in source`, then `await source.aclose()`."""

    def __aiter__(self) -> AsyncIterator[CameraFrame]: ...

    async def aclose(self) -> None: ...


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
        port: int = _DEFAULT_PORT,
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

    async def resume(self) -> None:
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

    async def pause(self) -> None:
        """Ask the simulator to stop rendering for us (frames already on the wire still arrive)."""
        if self._writer is not None and self.streaming:
            self._writer.write(encode_request(CMD_STOP, self._rate_hz))
            await self._writer.drain()
        self.streaming = False

    def __aiter__(self) -> AsyncIterator[CameraFrame]:
        return self._frames()

    async def _frames(self) -> AsyncIterator[CameraFrame]:
        if not self.streaming:
            await self.resume()
        while True:
            frame = await self.read_frame()
            if frame is None:
                return
            yield frame

    async def read_frame(self) -> CameraFrame | None:
        """The next frame, or None when the simulator closed the stream."""
        if self._reader is None:
            await self.resume()
        reader = self._reader
        if reader is None:  # pragma: no cover - resume either connects or raises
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

    def __aiter__(self) -> AsyncIterator[CameraFrame]:
        return self._frames()

    async def _frames(self) -> AsyncIterator[CameraFrame]:
        loop = asyncio.get_running_loop()
        first: tuple[int, float] | None = None
        while (frame := self.read_frame()) is not None:
            if self._realtime:
                if first is None:
                    first = (frame.t_us, loop.time())
                await asyncio.sleep(max(0.0, first[1] + (frame.t_us - first[0]) * 1e-6 - loop.time()))
            else:
                await asyncio.sleep(0)  # let other tasks run between frames
            yield frame

    def read_frame(self) -> CameraFrame | None:
        """The next recorded frame, or None at the end of the file (a truncated tail is ignored)."""
        head = self._file.read(HEADER_STRUCT.size)
        if len(head) < HEADER_STRUCT.size:
            return None
        header = FrameHeader.unpack(head)
        payload = self._file.read(header.payload_size)
        if len(payload) < header.payload_size:
            return None
        return decode_frame(header, payload)

    async def aclose(self) -> None:
        """Close the file."""
        self._file.close()


async def recorded(source: FrameSource, recorder: FrameRecorder) -> AsyncIterator[CameraFrame]:
    """Yield the frames of `source`, writing each to `recorder` first."""
    async for frame in source:
        recorder.write(frame)
        yield frame


def realsense_available() -> bool:
    """True when `pyrealsense2` imports."""
    try:
        import pyrealsense2  # noqa: F401
    except ImportError:
        return False
    return True


class RealSenseSource:
    """An Intel RealSense (D435) RGB + depth aligned to colour, via `pyrealsense2`.

    Args:
        width_px, height_px, rate_hz: stream profile for both colour and depth.
        vehicle_time_us: maps the host's monotonic clock [s] to vehicle time [us] (the link's
            time sync); frames are stamped with it when they arrive.

    Raises:
        CameraSourceError: `pyrealsense2` is not installed or no device starts.
    """

    def __init__(
        self, width_px: int, height_px: int, rate_hz: int, vehicle_time_us: Callable[[float], int]
    ) -> None:
        try:
            import pyrealsense2 as rs
        except ImportError as exc:
            msg = (
                "RealSense source: the 'pyrealsense2' package is not installed "
                "(pip install pyrealsense2); use the simulator's stream or a replay instead"
            )
            raise CameraSourceError(msg) from exc
        self._rs: Any = rs
        self._to_vehicle_us = vehicle_time_us
        self._pipe = rs.pipeline()
        cfg = rs.config()
        cfg.enable_stream(rs.stream.color, width_px, height_px, rs.format.rgb8, rate_hz)
        cfg.enable_stream(rs.stream.depth, width_px, height_px, rs.format.z16, rate_hz)
        try:
            profile = self._pipe.start(cfg)
        except RuntimeError as exc:
            msg = f"RealSense source: cannot start {width_px}x{height_px}@{rate_hz} Hz ({exc})"
            raise CameraSourceError(msg) from exc
        self._depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        self._align = rs.align(rs.stream.color)
        vp = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self.intrinsics = Intrinsics(vp.width, vp.height, vp.fx, vp.fy, vp.ppx, vp.ppy)
        self._seq = 0

    def _wait(self) -> CameraFrame:
        frames = self._align.process(self._pipe.wait_for_frames())
        t_us = self._to_vehicle_us(time.monotonic())
        rgb = np.asanyarray(frames.get_color_frame().get_data()).copy()
        depth = np.asanyarray(frames.get_depth_frame().get_data()).astype(np.float32) * self._depth_scale
        frame = CameraFrame(t_us, self._seq, self.intrinsics, rgb, depth)
        self._seq += 1
        return frame

    def __aiter__(self) -> AsyncIterator[CameraFrame]:
        return self._frames()

    async def _frames(self) -> AsyncIterator[CameraFrame]:
        while True:
            yield await asyncio.to_thread(self._wait)  # wait_for_frames blocks

    async def aclose(self) -> None:
        """Stop the device's pipeline."""
        self._pipe.stop()
