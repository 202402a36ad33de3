"""`RealSenseSource`: an Intel RealSense D435 as a `FrameSource`, via `pyrealsense2` (hardware only).

Colour (RGB8) and depth (Z16) streams at one D435 mode (`D435_MODES`), depth aligned to colour by
librealsense (`rs.align`, the same maths as `align_depth_to_color` here, which the tests check on
synthetic frames), the colour stream's intrinsics read from the device. Frames are stamped on
arrival with the host's monotonic clock (`time_base` "companion"); `gcs.flight.frame_feed` puts them on
vehicle time through TIMESYNC. Without the package the constructor raises `CameraSourceError`
naming the extra to install; without a device (or with the wrong serial) `start()` does.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator
from types import ModuleType
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aerocommon.camera.wire import CameraFrame, Intrinsics
from gcs.perception.frame_source import CameraSourceError, TimeBase, frames_of
from gcs.perception.recording import depth_from_counts

__all__ = ["D435_MODES", "RealSenseSource", "align_depth_to_color", "check_d435_mode", "realsense_available"]

# (width, height) -> frame rates [Hz] that both the D435's colour and depth streams offer
D435_MODES: dict[tuple[int, int], tuple[int, ...]] = {
    (1280, 720): (6, 15, 30),
    (848, 480): (6, 15, 30, 60),
    (640, 480): (6, 15, 30, 60),
    (640, 360): (6, 15, 30, 60),
    (424, 240): (6, 15, 30, 60),
}


# The few pyrealsense2 calls this module makes, typed here: the package ships no type information.
class _RsFrame(Protocol):
    def get_data(self) -> ArrayLike: ...


class _RsFrameset(Protocol):
    def get_color_frame(self) -> _RsFrame: ...
    def get_depth_frame(self) -> _RsFrame: ...


class _RsAlign(Protocol):
    def process(self, frames: _RsFrameset) -> _RsFrameset: ...


class _RsPipeline(Protocol):
    def wait_for_frames(self) -> _RsFrameset: ...
    def stop(self) -> None: ...


def realsense_available() -> bool:
    """True when `pyrealsense2` imports."""
    try:
        import pyrealsense2  # noqa: F401
    except ImportError:
        return False
    return True


def check_d435_mode(width_px: int, height_px: int, rate_hz: int) -> None:
    """Raise `CameraSourceError` unless colour and depth both stream at this D435 mode."""
    rates = D435_MODES.get((width_px, height_px))
    if rates is None or rate_hz not in rates:
        modes = ", ".join(f"{w}x{h}@{'/'.join(map(str, r))}" for (w, h), r in D435_MODES.items())
        msg = f"RealSense source: {width_px}x{height_px}@{rate_hz} Hz is not a D435 colour+depth mode ({modes})"
        raise CameraSourceError(msg)


def align_depth_to_color(
    depth_m: NDArray[np.float32], depth_k: Intrinsics, color_k: Intrinsics,
    r_color_depth: NDArray[np.float64], t_color_depth_m: NDArray[np.float64],
) -> NDArray[np.float32]:
    """Depth image re-projected into the colour camera's pixels (what `rs.align(rs.stream.color)` does).

    Each valid depth pixel is deprojected with the depth intrinsics, moved into the colour frame
    (p_c = R p_d + t) and projected with the colour intrinsics; where several land on one colour
    pixel the nearest wins (occlusion), colour pixels that none reaches stay 0 (invalid).
    """
    h, w = depth_m.shape
    v, u = np.nonzero(depth_m > 0)
    z = depth_m[v, u].astype(np.float64)
    p = np.stack([(u - depth_k.cx_px) / depth_k.fx_px * z, (v - depth_k.cy_px) / depth_k.fy_px * z, z])
    pc = r_color_depth @ p + t_color_depth_m.reshape(3, 1)
    front = pc[2] > 0
    pc = pc[:, front]
    uc = np.rint(color_k.cx_px + color_k.fx_px * pc[0] / pc[2]).astype(np.int64)
    vc = np.rint(color_k.cy_px + color_k.fy_px * pc[1] / pc[2]).astype(np.int64)
    inside = (uc >= 0) & (uc < color_k.width_px) & (vc >= 0) & (vc < color_k.height_px)
    uc, vc, zc = uc[inside], vc[inside], pc[2][inside]
    out = np.full(color_k.height_px * color_k.width_px, np.inf)
    np.minimum.at(out, vc * color_k.width_px + uc, zc)
    out[~np.isfinite(out)] = 0.0
    return out.reshape(color_k.height_px, color_k.width_px).astype(np.float32)


class RealSenseSource:
    """An Intel RealSense (D435) RGB + depth aligned to colour, via `pyrealsense2` (hardware only).

    Args:
        width_px, height_px, rate_hz: the D435 mode for both colour and depth (`D435_MODES`).
        serial: the device's serial number (None: the first device found).

    Raises:
        CameraSourceError: not a D435 mode, `pyrealsense2` not installed (here) or no device (`start`).
    """

    time_base: TimeBase = "companion"

    def __init__(self, width_px: int = 640, height_px: int = 480, rate_hz: int = 30, *,
                 serial: str | None = None) -> None:
        check_d435_mode(width_px, height_px, rate_hz)
        try:
            import pyrealsense2 as rs
        except ImportError as exc:
            msg = ("RealSense source: the 'pyrealsense2' package is not installed "
                   "(pip install 'aerograsp[realsense]'); use --camera sim, replay:DIR or none instead")
            raise CameraSourceError(msg) from exc
        self._rs: ModuleType = rs
        self._profile = (width_px, height_px, rate_hz)
        self.serial = serial
        self._pipe: _RsPipeline | None = None
        self._align: _RsAlign | None = None
        self.depth_scale_m = 0.001
        self.intrinsics: Intrinsics | None = None
        self._seq = 0

    @property
    def streaming(self) -> bool:
        return self._pipe is not None

    def _device_config(self) -> object:
        """The `rs.config` for our device and mode (raises `CameraSourceError` without the device)."""
        rs = self._rs
        devices = [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]
        if not devices:
            msg = "RealSense source: no RealSense device connected (check the USB 3 cable and `rs-enumerate-devices`)"
            raise CameraSourceError(msg)
        if self.serial is not None and self.serial not in devices:
            msg = f"RealSense source: no device with serial {self.serial} (connected: {', '.join(devices)})"
            raise CameraSourceError(msg)
        width_px, height_px, rate_hz = self._profile
        cfg = rs.config()
        if self.serial is not None:
            cfg.enable_device(self.serial)
        cfg.enable_stream(rs.stream.color, width_px, height_px, rs.format.rgb8, rate_hz)
        cfg.enable_stream(rs.stream.depth, width_px, height_px, rs.format.z16, rate_hz)
        return cfg

    async def start(self) -> None:
        """Start the device's pipeline (raises `CameraSourceError` naming the device and mode if it cannot)."""
        if self._pipe is not None:
            return
        rs = self._rs
        cfg = self._device_config()
        pipe = rs.pipeline()
        try:
            profile = await asyncio.to_thread(pipe.start, cfg)
        except RuntimeError as exc:
            w, h, r = self._profile
            msg = f"RealSense source {self.serial or '(first device)'}: cannot start {w}x{h}@{r} Hz ({exc})"
            raise CameraSourceError(msg) from exc
        self.depth_scale_m = float(profile.get_device().first_depth_sensor().get_depth_scale())
        self._align = rs.align(rs.stream.color)
        vp = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self.intrinsics = Intrinsics(vp.width, vp.height, vp.fx, vp.fy, vp.ppx, vp.ppy)
        self._pipe = pipe

    async def stop(self) -> None:
        """Stop the device's pipeline (`start()` starts it again)."""
        pipe, self._pipe = self._pipe, None
        if pipe is not None:
            await asyncio.to_thread(pipe.stop)

    def _wait(self, pipe: _RsPipeline, align: _RsAlign, intrinsics: Intrinsics) -> CameraFrame:
        frames = align.process(pipe.wait_for_frames())
        t_us = time.monotonic_ns() // 1000  # the companion's clock; TIMESYNC maps it to vehicle time
        rgb = np.asanyarray(frames.get_color_frame().get_data()).copy()
        counts = np.asanyarray(frames.get_depth_frame().get_data())
        frame = CameraFrame(t_us, self._seq, intrinsics, rgb, depth_from_counts(counts, self.depth_scale_m))
        self._seq += 1
        return frame

    async def read_frame(self) -> CameraFrame | None:
        """The next aligned colour + depth frame (starts the pipeline on first use)."""
        if self._pipe is None:
            await self.start()
        if self._pipe is None or self._align is None or self.intrinsics is None:  # pragma: no cover - start runs or raises
            msg = "RealSense source: not started"
            raise CameraSourceError(msg)
        try:  # wait_for_frames blocks
            return await asyncio.to_thread(self._wait, self._pipe, self._align, self.intrinsics)
        except RuntimeError as exc:
            msg = f"RealSense source: no frame from the device ({exc})"
            raise CameraSourceError(msg) from exc

    def __aiter__(self) -> AsyncIterator[CameraFrame]:
        return frames_of(self)

    async def aclose(self) -> None:
        """Stop the device's pipeline."""
        await self.stop()
