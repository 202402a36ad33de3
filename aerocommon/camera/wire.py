"""RGB-D camera frame and its wire encoding (the one module both ends import).

The simulator's stream server (`hil_sim.server.camera_stream`, `encode_frame`) and the GCS stream
client (`gcs.perception.sources`, `FrameHeader.unpack` + `decode_frame`) both use it, so the format
lives here only.

Wire format of one frame, all little-endian, no padding (`HEADER_STRUCT`, 72 bytes):

    offset size type     field
    0      4    char[4]  magic  b"AGCF"
    4      2    u16      version (1)
    6      2    u16      header size in bytes (72; a reader skips any extra, for later versions)
    8      8    u64      t_us: capture time in *vehicle* time [us] (the autopilot's clock)
    16     4    u32      seq: frame sequence number, +1 per rendered frame
    20     2    u16      width [px]
    22     2    u16      height [px]
    24     8    f64      fx [px]
    32     8    f64      fy [px]
    40     8    f64      cx [px]  (pixel centres at integer coordinates, (0, 0) the top-left pixel)
    48     8    f64      cy [px]
    56     4    f32      depth unit [m] per count (0.001: millimetres)
    60     1    u8       rgb format (1 = RGB8, rows top to bottom)
    61     1    u8       depth format (1 = Z16: u16 z-depth along the optical axis, 0 = invalid)
    62     2    u16      reserved (0)
    64     4    u32      rgb payload size [bytes] (= width * height * 3)
    68     4    u32      depth payload size [bytes] (= width * height * 2)

followed by the RGB payload and then the depth payload. Depth in metres = count * depth unit.
A reader refuses (`FrameDecodeError`, with the reason) anything else: sizes inconsistent with
width x height or above `MAX_PIXELS`, fx/fy not finite > 0, cx/cy off the image, a depth unit not in (0, 1] m.
(A camera recording is PNG files, not this format: `gcs.perception.recording`.)

The stream's client -> server requests (START/STOP, `REQUEST_STRUCT`) are defined here too and
documented with the stream protocol in `hil_sim.server.camera_stream`.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CMD_START",
    "CMD_STOP",
    "DEPTH_UNIT_M",
    "HEADER_STRUCT",
    "MAGIC",
    "MAX_PIXELS",
    "REQUEST_STRUCT",
    "VERSION",
    "CameraFrame",
    "FrameDecodeError",
    "FrameHeader",
    "Intrinsics",
    "StreamRequest",
    "decode_frame",
    "decode_request",
    "encode_frame",
    "encode_request",
]

MAGIC = b"AGCF"
VERSION = 1
DEPTH_UNIT_M = 0.001
RGB8 = 1
Z16 = 1
HEADER_STRUCT = struct.Struct("<4sHHQIHHddddfBBHII")
if HEADER_STRUCT.size != 72:  # layout invariant documented above
    raise RuntimeError(f"camera frame header must be 72 bytes (got {HEADER_STRUCT.size})")


MAX_PIXELS = 4096 * 4096  # a reader never allocates more than ~84 MB for one frame
MAX_DEPTH_UNIT_M = 1.0  # m per count; Z16 cameras use 0.0001..0.001


class FrameDecodeError(ValueError):
    """Bytes that are not a valid camera frame (bad magic, version, sizes, intrinsics or depth unit).

    ``skip``: when the framing is intact (sizes consistent) but a value is not, the number of bytes
    after the fixed header that belong to this frame, so a stream reader can drop just the frame;
    None when the stream cannot be trusted to continue at the next frame boundary.
    """

    def __init__(self, msg: str, skip: int | None = None) -> None:
        super().__init__(msg)
        self.skip = skip


@dataclass(frozen=True, slots=True)
class Intrinsics:
    """Pinhole intrinsics; pixel centres at integer coordinates, (0, 0) the top-left pixel."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float

    @classmethod
    def from_fov(cls, width_px: int, height_px: int, hfov_deg: float, vfov_deg: float) -> Intrinsics:
        """Intrinsics of an ideal camera with the principal point at the image centre."""
        fx = 0.5 * width_px / math.tan(math.radians(hfov_deg) / 2.0)
        fy = 0.5 * height_px / math.tan(math.radians(vfov_deg) / 2.0)
        return cls(width_px, height_px, fx, fy, (width_px - 1) / 2.0, (height_px - 1) / 2.0)

    def deproject(self, u_px: float, v_px: float, z_m: float) -> NDArray[np.float64]:
        """Point in the optical frame [m] seen at pixel (u, v) with z-depth z."""
        return np.array([(u_px - self.cx_px) / self.fx_px * z_m, (v_px - self.cy_px) / self.fy_px * z_m, z_m])

    def project(self, p_cam_m: NDArray[np.float64]) -> tuple[float, float]:
        """Pixel (u, v) of a point in the optical frame (z > 0)."""
        x, y, z = (float(c) for c in p_cam_m)
        return self.cx_px + self.fx_px * x / z, self.cy_px + self.fy_px * y / z


@dataclass(frozen=True, slots=True, eq=False)
class CameraFrame:
    """One RGB-D frame: RGB uint8 HxWx3 and z-depth float32 HxW in metres (0 = invalid)."""

    t_us: int
    seq: int
    intrinsics: Intrinsics
    rgb: NDArray[np.uint8]
    depth_m: NDArray[np.float32]

    @property
    def t_s(self) -> float:
        """Capture time in vehicle time [s]."""
        return self.t_us * 1e-6


@dataclass(frozen=True, slots=True)
class FrameHeader:
    """The decoded fixed header of a wire frame (see the module docstring)."""

    t_us: int
    seq: int
    intrinsics: Intrinsics
    depth_unit_m: float
    rgb_size: int
    depth_size: int
    header_size: int

    @property
    def payload_size(self) -> int:
        """Bytes that follow the fixed 72-byte header: extra header bytes, RGB and depth."""
        return self.header_size - HEADER_STRUCT.size + self.rgb_size + self.depth_size

    @classmethod
    def unpack(cls, data: bytes) -> FrameHeader:
        """Decode the first 72 bytes of a frame.

        Raises:
            FrameDecodeError: wrong magic, version or format, sizes that do not match width x height (or
                more than `MAX_PIXELS`), intrinsics that are not finite and > 0 (principal point off the
                image), a depth unit that is not finite in (0, 1] m.
        """
        if len(data) < HEADER_STRUCT.size:
            msg = f"camera frame header: need {HEADER_STRUCT.size} bytes (got {len(data)})"
            raise FrameDecodeError(msg)
        (
            magic,
            version,
            hsize,
            t_us,
            seq,
            w,
            h,
            fx,
            fy,
            cx,
            cy,
            unit,
            rgb_fmt,
            depth_fmt,
            _res,
            rgb_size,
            depth_size,
        ) = HEADER_STRUCT.unpack_from(data)
        if magic != MAGIC:
            msg = f"camera frame header: magic must be {MAGIC!r} (got {magic!r})"
            raise FrameDecodeError(msg)
        if version != VERSION or rgb_fmt != RGB8 or depth_fmt != Z16:
            msg = (
                "camera frame header: version/rgb/depth format must be 1/1/1 "
                f"(got {version}/{rgb_fmt}/{depth_fmt})"
            )
            raise FrameDecodeError(msg)
        if hsize < HEADER_STRUCT.size or w == 0 or h == 0 or rgb_size != w * h * 3 or depth_size != w * h * 2:
            msg = (
                f"camera frame header: sizes must match {w}x{h} "
                f"(got header {hsize}, rgb {rgb_size}, depth {depth_size})"
            )
            raise FrameDecodeError(msg)
        if w * h > MAX_PIXELS:
            msg = f"camera frame header: {w}x{h} is more than {MAX_PIXELS} pixels"
            raise FrameDecodeError(msg)
        skip = hsize - HEADER_STRUCT.size + rgb_size + depth_size  # framing intact from here on
        bad = _bad_optics(w, h, fx, fy, cx, cy, unit)
        if bad is not None:
            raise FrameDecodeError(f"camera frame header: {bad}", skip=skip)
        return cls(t_us, seq, Intrinsics(w, h, fx, fy, cx, cy), unit, rgb_size, depth_size, hsize)


def _bad_optics(w: int, h: int, fx: float, fy: float, cx: float, cy: float, unit: float) -> str | None:
    """Why intrinsics / depth unit cannot come from a camera (deprojection would give NaN/inf), or None."""
    for name, v in (("fx", fx), ("fy", fy)):
        if not (math.isfinite(v) and v > 0.0):
            return f"{name} must be finite and > 0 (got {v})"
    for name, v, size in (("cx", cx, w), ("cy", cy, h)):
        if not (math.isfinite(v) and -1.0 <= v <= size):  # the principal point lies on the image
            return f"{name} must be finite and within [-1, {size}] (got {v})"
    if not (math.isfinite(unit) and 0.0 < unit <= MAX_DEPTH_UNIT_M):
        return f"depth unit must be finite and in (0, {MAX_DEPTH_UNIT_M:g}] m (got {unit})"
    return None


def encode_frame(frame: CameraFrame) -> bytes:
    """Wire bytes of a frame; depth is rounded to whole depth units and clipped to u16."""
    k = frame.intrinsics
    h, w = frame.depth_m.shape
    if frame.rgb.shape != (h, w, 3) or (w, h) != (k.width_px, k.height_px):
        msg = (
            f"camera frame: rgb {frame.rgb.shape} and depth {frame.depth_m.shape} "
            f"must match {k.width_px}x{k.height_px}"
        )
        raise ValueError(msg)
    depth = np.nan_to_num(frame.depth_m, nan=0.0, posinf=0.0, neginf=0.0) * (1.0 / DEPTH_UNIT_M)
    depth_u16 = np.clip(np.rint(depth), 0, 65535).astype("<u2")
    rgb = np.ascontiguousarray(frame.rgb, dtype=np.uint8)
    header = HEADER_STRUCT.pack(
        MAGIC,
        VERSION,
        HEADER_STRUCT.size,
        frame.t_us,
        frame.seq & 0xFFFFFFFF,
        w,
        h,
        k.fx_px,
        k.fy_px,
        k.cx_px,
        k.cy_px,
        DEPTH_UNIT_M,
        RGB8,
        Z16,
        0,
        rgb.nbytes,
        depth_u16.nbytes,
    )
    return b"".join((header, rgb.tobytes(), depth_u16.tobytes()))


def decode_frame(header: FrameHeader, payload: bytes) -> CameraFrame:
    """Frame from its header and the `header.payload_size` bytes that follow the fixed header."""
    if len(payload) != header.payload_size:
        msg = f"camera frame payload: need {header.payload_size} bytes (got {len(payload)})"
        raise FrameDecodeError(msg)
    off = header.header_size - HEADER_STRUCT.size
    k = header.intrinsics
    rgb = np.frombuffer(payload, dtype=np.uint8, count=header.rgb_size, offset=off)
    depth = np.frombuffer(payload, dtype="<u2", count=k.width_px * k.height_px, offset=off + header.rgb_size)
    depth_m = (depth.astype(np.float32) * np.float32(header.depth_unit_m)).reshape(k.height_px, k.width_px)
    return CameraFrame(header.t_us, header.seq, k, rgb.reshape(k.height_px, k.width_px, 3), depth_m)


REQUEST_MAGIC = b"AGCQ"
REQUEST_VERSION = 1
CMD_START = 1
CMD_STOP = 2
REQUEST_STRUCT = struct.Struct("<4sHHfI")


@dataclass(frozen=True, slots=True)
class StreamRequest:
    """A client's START/STOP request; rate_hz 0 means the camera's configured rate."""

    command: int
    rate_hz: float


def encode_request(command: int, rate_hz: float = 0.0) -> bytes:
    """The 16 bytes of a START (1) or STOP (2) request."""
    return REQUEST_STRUCT.pack(REQUEST_MAGIC, REQUEST_VERSION, command, rate_hz, 0)


def decode_request(data: bytes) -> StreamRequest:
    """Decode 16 request bytes.

    Raises:
        FrameDecodeError: wrong magic, version or command, or a negative/NaN rate.
    """
    magic, version, command, rate_hz, _ = REQUEST_STRUCT.unpack(data)
    if magic != REQUEST_MAGIC or version != REQUEST_VERSION or command not in (CMD_START, CMD_STOP):
        msg = (
            f"camera stream request: magic/version/command must be {REQUEST_MAGIC!r}/1/1-2 "
            f"(got {magic!r}/{version}/{command})"
        )
        raise FrameDecodeError(msg)
    if not rate_hz >= 0.0:
        msg = f"camera stream request: rate_hz must be >= 0 (got {rate_hz})"
        raise FrameDecodeError(msg)
    return StreamRequest(command, float(rate_hz))
