"""The frame sources the GCS can fly with, and the one factory and parser that pick them.

Every source speaks `gcs.perception.frame_source.FrameSource`. The GCS (`gcs.flight.camera`) builds one
with `make_frame_source(parse_camera(text))`, where the text follows the one grammar of
`aerocommon.constants.CAMERA_SPEC_PATTERN` (`sim | none | realsense[:SERIAL] | replay:DIR`), so a new
camera is one class plus one case in each of the two functions here.

- `SimCameraSource`: the simulator's camera stream over TCP (the frame format and the start/stop
  requests are `aerocommon.camera.wire`). `stop()` asks the simulator to stop rendering for us.
- `ReplaySource`: a flight's recorded frames (`gcs.perception.recording`, `--record-camera`).
- `RealSenseSource` (`gcs.perception.realsense`): an Intel RealSense via `pyrealsense2` (hardware
  only; without the package or a device it raises `CameraSourceError` saying so).
- `none` (no class): the mission flies on its prior alone; `gcs.flight.camera` handles it.

This is the IO edge: the pipeline behind it only sees frames stamped with vehicle time (see
`time_base` and `gcs.link.timesync`).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import re
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from aerocommon.camera.wire import (
    CMD_START,
    CMD_STOP,
    HEADER_STRUCT,
    CameraFrame,
    FrameDecodeError,
    FrameHeader,
    decode_frame,
    encode_request,
)
from aerocommon.constants import CAMERA_SPEC_HELP, CAMERA_SPEC_PATTERN
from gcs.perception.frame_source import CameraSourceError, FrameSource, TimeBase, frames_of
from gcs.perception.realsense import RealSenseSource
from gcs.perception.recording import read_recording, recording_dir

__all__ = [
    "CAMERA_KINDS",
    "DEFAULT_STREAM_PORT",
    "MAX_CONSECUTIVE_REJECTED",
    "FrameSourceConfig",
    "ReplaySource",
    "SimCameraSource",
    "make_frame_source",
    "parse_camera",
]

# the bundled simulator's default camera-stream port (`aerograsp sim`, DESIGN.md); a contract number
DEFAULT_STREAM_PORT = 5601
# bad frames in a row before the stream counts as broken (a camera that only sends garbage is no camera)
MAX_CONSECUTIVE_REJECTED = 50


class SimCameraSource:
    """Client of the simulator's camera stream.

    Args:
        host, port: where the simulator's camera stream listens (default 127.0.0.1:5601).
        rate_hz: frame rate to ask for (0 = the camera's configured rate).
        connect_timeout_s: how long to wait for the connection.
        time_base: the clock the stream stamps with ("companion" for the embedded simulator, whose
            stamps come from its simulated companion clock).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = DEFAULT_STREAM_PORT,
        rate_hz: float = 0.0,
        connect_timeout_s: float = 5.0,
        time_base: TimeBase = "vehicle",
    ) -> None:
        self.time_base: TimeBase = time_base
        self._host = host
        self._port = port
        self._rate_hz = rate_hz
        self._timeout_s = connect_timeout_s
        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None
        self.streaming = False
        self.frames_rejected = 0  # frames dropped by the wire checks (FrameDecodeError), for the summary
        self.last_rejection: str | None = None
        self._consecutive_rejected = 0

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
            while True:
                head = await reader.readexactly(HEADER_STRUCT.size)
                try:
                    header = FrameHeader.unpack(head)
                    frame = decode_frame(header, await reader.readexactly(header.payload_size))
                    self._consecutive_rejected = 0
                    return frame
                except FrameDecodeError as exc:  # a corrupted or hostile frame never reaches perception
                    reader = await self._reject(exc, reader)
        except asyncio.IncompleteReadError:
            return None
        except CameraSourceError:
            raise
        except ConnectionError as exc:
            msg = f"camera stream tcp:{self._host}:{self._port}: connection lost ({exc})"
            raise CameraSourceError(msg) from exc

    async def _reject(self, exc: FrameDecodeError, reader: asyncio.StreamReader) -> asyncio.StreamReader:
        """Count and drop a bad frame; skip its bytes, or reconnect when the framing itself is lost."""
        self.frames_rejected += 1
        self.last_rejection = str(exc)
        self._consecutive_rejected += 1
        if self._consecutive_rejected > MAX_CONSECUTIVE_REJECTED:
            msg = (f"camera stream tcp:{self._host}:{self._port}: {self._consecutive_rejected} bad frames in a row "
                   f"(last: {exc})")
            raise CameraSourceError(msg)
        if exc.skip is not None:
            await reader.readexactly(exc.skip)
            return reader
        # sizes cannot be trusted: the next frame boundary is unknown, so start a fresh stream
        await self.aclose()
        await self.start()
        if self._reader is None:  # pragma: no cover - start either connects or raises
            raise CameraSourceError(f"camera stream tcp:{self._host}:{self._port}: not connected")
        return self._reader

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


class ReplaySource:
    """Plays back a camera recording (`gcs.perception.recording`; a recording or a log directory).

    Its frames carry the vehicle time the flight gave them (`time_base` "vehicle").

    Args:
        path: the recording directory, or a log directory with `camera/` in it.
        realtime: pace frames by their timestamps (wall clock; for viewing); default as fast as read.
    """

    time_base: TimeBase = "vehicle"

    def __init__(self, path: str | os.PathLike[str], realtime: bool = False) -> None:
        self.path = Path(path)
        try:
            recording_dir(self.path)
        except FileNotFoundError as exc:
            raise CameraSourceError(str(exc)) from None
        self._frames = read_recording(self.path)
        self._realtime = realtime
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
        """The next recorded frame, or None at the end of the recording."""
        await self._running.wait()
        try:
            rec = next(self._frames, None)
        except FileNotFoundError as exc:
            raise CameraSourceError(str(exc)) from None
        if rec is None:
            return None
        frame = rec.frame
        loop = asyncio.get_running_loop()
        if self._realtime:
            if self._first is None:
                self._first = (frame.t_us, loop.time())
            await asyncio.sleep(max(0.0, self._first[1] + (frame.t_us - self._first[0]) * 1e-6 - loop.time()))
        else:
            await asyncio.sleep(0)  # let other tasks run between frames
        return frame

    async def aclose(self) -> None:
        """Stop playing."""
        self._running.clear()


# ----------------------------------------------------------------------------------------- factory

CAMERA_KINDS = ("sim", "none", "realsense", "replay")


class FrameSourceConfig(BaseModel):
    """Which camera the GCS reads, and how (`make_frame_source` builds it; `parse_camera` reads the
    `--camera` / `camera.source` text)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["sim", "none", "replay", "realsense"] = Field(
        "sim", description="sim stream, no camera, replay of a recording or RealSense.")
    host: str = Field("127.0.0.1", description="sim: camera stream host.")
    port: int = Field(DEFAULT_STREAM_PORT, ge=0, le=65535, description="sim: camera stream TCP port; 5601.")
    rate_hz: float = Field(0.0, ge=0.0, description="sim: frame rate to ask for (0 = the camera's); realsense: "
                           "stream rate (0 = 30 Hz).")
    connect_timeout_s: float = Field(5.0, gt=0.0, description="sim: how long to wait for the connection [s].")
    time_base: TimeBase = Field("vehicle", description="sim: the clock the stream stamps frames with "
                                "(companion: the embedded simulator's companion clock, put on vehicle time "
                                "by TIMESYNC).")
    path: Path | None = Field(None, description="replay: the recording (or a log directory).")
    realtime: bool = Field(False, description="replay: pace frames by their timestamps.")
    serial: str | None = Field(None, description="realsense: the device's serial number (None: the first).")
    width_px: int = Field(640, gt=0, description="realsense: stream width (a D435 mode).")
    height_px: int = Field(480, gt=0, description="realsense: stream height (a D435 mode).")


def parse_camera(text: str) -> FrameSourceConfig:
    """A camera text of `CAMERA_SPEC_PATTERN` (`sim`, `none`, `realsense[:SERIAL]`, `replay:DIR`) as a
    `FrameSourceConfig`.

    Raises:
        ValueError: any other text (the message lists the forms).
    """
    spec = text.strip()
    if re.fullmatch(CAMERA_SPEC_PATTERN, spec) is None:
        msg = f"camera must be {CAMERA_SPEC_HELP} (got {text!r})"
        raise ValueError(msg)
    kind, _, arg = spec.partition(":")
    match kind:
        case "sim" | "none":
            return FrameSourceConfig(kind=kind)
        case "realsense":
            return FrameSourceConfig(kind="realsense", serial=arg or None)
        case _:  # the pattern leaves only replay:DIR
            return FrameSourceConfig(kind="replay", path=Path(arg))


def make_frame_source(cfg: FrameSourceConfig) -> FrameSource:
    """The frame source `cfg` names (not started yet).

    Raises:
        CameraSourceError: the source cannot be built (kind none, missing recording or package).
    """
    match cfg.kind:
        case "sim":
            return SimCameraSource(cfg.host, cfg.port, rate_hz=cfg.rate_hz, connect_timeout_s=cfg.connect_timeout_s,
                                   time_base=cfg.time_base)
        case "replay":
            if cfg.path is None:
                msg = "camera replay: no recording given (replay:DIR)"
                raise CameraSourceError(msg)
            return ReplaySource(cfg.path, realtime=cfg.realtime)
        case "realsense":  # pyrealsense2 itself is imported only here, by the constructor
            return RealSenseSource(cfg.width_px, cfg.height_px, int(cfg.rate_hz or 30), serial=cfg.serial)
        case "none":
            msg = "camera none: there is no frame source to build (the mission flies on its prior)"
            raise CameraSourceError(msg)
