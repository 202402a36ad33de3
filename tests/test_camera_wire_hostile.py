"""Corrupted or hostile camera frames: the wire decoder refuses them with a reason, the stream client
drops and counts them (real TCP on 127.0.0.1), and no header bytes crash anything but FrameDecodeError."""

from __future__ import annotations

import asyncio
import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aerocommon.camera.wire import (
    HEADER_STRUCT,
    MAX_PIXELS,
    CameraFrame,
    FrameDecodeError,
    FrameHeader,
    Intrinsics,
    decode_frame,
    encode_frame,
)
from gcs.perception import CameraSourceError
from gcs.perception.sources import MAX_CONSECUTIVE_REJECTED, SimCameraSource

W, H = 8, 6
# field index in HEADER_STRUCT (see the wire format table) -> name
FIELDS = ("magic", "version", "hsize", "t_us", "seq", "w", "h", "fx", "fy", "cx", "cy", "unit",
          "rgb_fmt", "depth_fmt", "reserved", "rgb_size", "depth_size")
CODES = ("4s", "H", "H", "Q", "I", "H", "H", "d", "d", "d", "d", "f", "B", "B", "H", "I", "I")


def _frame(seq: int = 1) -> CameraFrame:
    rng = np.random.default_rng(seq)
    return CameraFrame(1000 * seq, seq, Intrinsics.from_fov(W, H, 69.0, 42.0),
                       rng.integers(0, 256, (H, W, 3), dtype=np.uint8),
                       rng.uniform(0.1, 5.0, (H, W)).astype(np.float32))


def _with(data: bytes, **fields: object) -> bytes:
    """A valid frame's bytes with header fields replaced."""
    values = list(HEADER_STRUCT.unpack_from(data))
    for name, v in fields.items():
        values[FIELDS.index(name)] = v
    return HEADER_STRUCT.pack(*values) + data[HEADER_STRUCT.size:]


def _decode(data: bytes) -> CameraFrame:
    header = FrameHeader.unpack(data[:HEADER_STRUCT.size])
    return decode_frame(header, data[HEADER_STRUCT.size:HEADER_STRUCT.size + header.payload_size])


GOOD = encode_frame(_frame())
BAD_VALUES = {
    "magic": (dict(magic=b"XXXX"), "magic", None),
    "version": (dict(version=2), "version", None),
    "rgb size": (dict(rgb_size=W * H * 3 - 1), "sizes must match", None),
    "zero width": (dict(w=0), "sizes must match", None),
    "too many pixels": (dict(w=4097, h=4096, rgb_size=4097 * 4096 * 3, depth_size=4097 * 4096 * 2), "pixels", None),
    "fx NaN": (dict(fx=math.nan), "fx must be finite", W * H * 5),
    "fy negative": (dict(fy=-3.0), "fy must be finite and > 0", W * H * 5),
    "fx inf": (dict(fx=math.inf), "fx must be finite", W * H * 5),
    "cx off the image": (dict(cx=1e9), "cx", W * H * 5),
    "cy NaN": (dict(cy=math.nan), "cy", W * H * 5),
    "depth unit 0": (dict(unit=0.0), "depth unit", W * H * 5),
    "depth unit inf": (dict(unit=math.inf), "depth unit", W * H * 5),
    "depth unit NaN": (dict(unit=math.nan), "depth unit", W * H * 5),
}


@pytest.mark.parametrize("name", sorted(BAD_VALUES))
def test_that_a_bad_header_is_refused_with_the_reason(name: str) -> None:
    fields, reason, skip = BAD_VALUES[name]
    with pytest.raises(FrameDecodeError, match=reason) as info:
        _decode(_with(GOOD, **fields))
    assert info.value.skip == skip  # framing intact: the reader may drop just this frame


def test_that_a_valid_frame_still_decodes() -> None:
    f = _decode(GOOD)
    assert f.intrinsics == _frame().intrinsics and MAX_PIXELS >= W * H


@settings(max_examples=400, deadline=None)
@given(st.binary(min_size=HEADER_STRUCT.size, max_size=HEADER_STRUCT.size), st.binary(max_size=512))
def test_that_any_header_bytes_give_a_frame_or_frame_decode_error(head: bytes, payload: bytes) -> None:
    try:
        header = FrameHeader.unpack(head)
    except FrameDecodeError:
        return
    try:
        f = decode_frame(header, payload)
    except FrameDecodeError:
        return
    assert np.all(np.isfinite(f.depth_m)) and f.intrinsics.fx_px > 0


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(FIELDS[1:]), st.one_of(st.integers(0, 2**16 - 1), st.floats(allow_nan=True, width=32)))
def test_that_one_fuzzed_field_of_a_valid_frame_never_crashes(field: str, value: float) -> None:
    kind = struct.Struct("<" + CODES[FIELDS.index(field)])
    try:
        v = float(value) if kind.format[-1] in "df" else int(value) % (1 << (8 * kind.size))
        data = _with(GOOD, **{field: v})
    except (struct.error, OverflowError, ValueError):
        return  # not representable in that field: no such wire bytes
    try:
        f = _decode(data)
    except FrameDecodeError:
        return
    k = f.intrinsics
    assert all(math.isfinite(x) for x in (k.fx_px, k.fy_px, k.cx_px, k.cy_px)) and np.all(np.isfinite(f.depth_m))


# ------------------------------------------------------------------------------ the stream client


async def _serve(connections: list[list[bytes]]):  # type: ignore[no-untyped-def]
    """A TCP camera server: the n-th connection gets the n-th list of chunks after its START request."""
    served: list[int] = []

    async def on_client(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        chunks = connections[min(len(served), len(connections) - 1)]
        served.append(1)
        await reader.readexactly(16)  # START
        for c in chunks:
            writer.write(c)
        await writer.drain()
        try:
            await reader.read()  # until the client goes
        finally:
            writer.close()

    server = await asyncio.start_server(on_client, "127.0.0.1", 0)
    return server, server.sockets[0].getsockname()[1], served


async def test_that_a_frame_with_bad_optics_is_dropped_and_the_stream_continues() -> None:
    bad = _with(encode_frame(_frame(2)), fx=math.nan)
    server, port, served = await _serve([[encode_frame(_frame(1)), bad, encode_frame(_frame(3))]])
    async with server:
        client = SimCameraSource(port=port)
        got = [await client.read_frame(), await client.read_frame()]
        assert [f.seq for f in got if f is not None] == [1, 3]
        assert client.frames_rejected == 1 and "fx must be finite" in (client.last_rejection or "")
        assert len(served) == 1  # framing intact: no reconnection
        await client.aclose()


async def test_that_lost_framing_reconnects_and_counts() -> None:
    garbage = b"\x00" * HEADER_STRUCT.size + b"junk"
    server, port, served = await _serve([[garbage], [encode_frame(_frame(4))]])
    async with server:
        client = SimCameraSource(port=port)
        f = await client.read_frame()
        assert f is not None and f.seq == 4
        assert client.frames_rejected == 1 and "magic" in (client.last_rejection or "")
        assert len(served) == 2
        await client.aclose()


async def test_that_a_stream_of_only_garbage_ends_in_a_named_error() -> None:
    bad = _with(encode_frame(_frame(2)), unit=-1.0)
    server, port, _ = await _serve([[bad] * (MAX_CONSECUTIVE_REJECTED + 2)])
    async with server:
        client = SimCameraSource(port=port)
        with pytest.raises(CameraSourceError, match="bad frames in a row"):
            await client.read_frame()
        assert client.frames_rejected == MAX_CONSECUTIVE_REJECTED + 1
        await client.aclose()
