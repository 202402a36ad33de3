"""`RealSenseSource`: an Intel RealSense (D435) as a `FrameSource`, via `pyrealsense2` (hardware only).

Without the package the constructor raises `CameraSourceError` saying so; without a device `start()`
does. Frames are stamped on arrival with the host's monotonic clock mapped to vehicle time.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

import numpy as np

from aerocommon.camera.wire import CameraFrame, Intrinsics
from gcs.perception.sources import CameraSourceError, frames_of

__all__ = ["RealSenseSource", "realsense_available"]


def realsense_available() -> bool:
    """True when `pyrealsense2` imports."""
    try:
        import pyrealsense2  # noqa: F401
    except ImportError:
        return False
    return True


class RealSenseSource:
    """An Intel RealSense (D435) RGB + depth aligned to colour, via `pyrealsense2` (hardware only).

    Args:
        width_px, height_px, rate_hz: stream profile for both colour and depth.
        vehicle_time_us: maps the host's monotonic clock [s] to vehicle time [us] (the link's
            time sync); frames are stamped with it when they arrive.

    Raises:
        CameraSourceError: `pyrealsense2` is not installed (here) or no device starts (`start`).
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
        self._rs: Any = rs  # pyrealsense2 ships no type information: an IO edge
        self._profile = (width_px, height_px, rate_hz)
        self._to_vehicle_us = vehicle_time_us
        self._pipe: Any = None
        self._align: Any = None
        self._depth_scale = 1.0
        self.intrinsics: Intrinsics | None = None
        self._seq = 0

    @property
    def streaming(self) -> bool:
        return self._pipe is not None

    async def start(self) -> None:
        """Start the device's pipeline (raises `CameraSourceError` naming the profile if it cannot)."""
        if self._pipe is not None:
            return
        rs = self._rs
        width_px, height_px, rate_hz = self._profile
        pipe = rs.pipeline()
        cfg = rs.config()
        cfg.enable_stream(rs.stream.color, width_px, height_px, rs.format.rgb8, rate_hz)
        cfg.enable_stream(rs.stream.depth, width_px, height_px, rs.format.z16, rate_hz)
        try:
            profile = await asyncio.to_thread(pipe.start, cfg)
        except RuntimeError as exc:
            msg = f"RealSense source: cannot start {width_px}x{height_px}@{rate_hz} Hz ({exc})"
            raise CameraSourceError(msg) from exc
        self._depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        self._align = rs.align(rs.stream.color)
        vp = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self.intrinsics = Intrinsics(vp.width, vp.height, vp.fx, vp.fy, vp.ppx, vp.ppy)
        self._pipe = pipe

    async def stop(self) -> None:
        """Stop the device's pipeline (`start()` starts it again)."""
        pipe, self._pipe = self._pipe, None
        if pipe is not None:
            await asyncio.to_thread(pipe.stop)

    def _wait(self, pipe: Any, intrinsics: Intrinsics) -> CameraFrame:
        frames = self._align.process(pipe.wait_for_frames())
        t_us = self._to_vehicle_us(time.monotonic())
        rgb = np.asanyarray(frames.get_color_frame().get_data()).copy()
        depth = np.asanyarray(frames.get_depth_frame().get_data()).astype(np.float32) * self._depth_scale
        frame = CameraFrame(t_us, self._seq, intrinsics, rgb, depth)
        self._seq += 1
        return frame

    async def read_frame(self) -> CameraFrame | None:
        """The next aligned colour + depth frame (starts the pipeline on first use)."""
        if self._pipe is None:
            await self.start()
        if self._pipe is None or self.intrinsics is None:  # pragma: no cover - start either runs or raises
            msg = "RealSense source: not started"
            raise CameraSourceError(msg)
        try:
            return await asyncio.to_thread(self._wait, self._pipe, self.intrinsics)  # wait_for_frames blocks
        except RuntimeError as exc:
            msg = f"RealSense source: no frame from the device ({exc})"
            raise CameraSourceError(msg) from exc

    def __aiter__(self) -> AsyncIterator[CameraFrame]:
        return frames_of(self)

    async def aclose(self) -> None:
        """Stop the device's pipeline."""
        await self.stop()
