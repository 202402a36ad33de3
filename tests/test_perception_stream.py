"""The simulator's camera stream over real TCP on 127.0.0.1, the wire codec and replay."""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest
from perception_scenes import scene, test_camera, vehicle_looking_at

from aerocommon.camera.wire import HEADER_STRUCT, FrameHeader, encode_request
from gcs.perception import (
    CameraFrame,
    CameraRecorder,
    CameraSourceError,
    FrameDecodeError,
    FrameSource,
    FrameSourceConfig,
    Intrinsics,
    ReplaySource,
    SimCameraSource,
    decode_frame,
    encode_frame,
    make_frame_source,
    parse_camera,
)
from gcs.perception.recording import read_recording
from hil_sim.server import camera_stream
from hil_sim.server.camera_stream import CMD_START, CMD_STOP, CameraStreamServer

SPEC = test_camera(width_px=80, height_px=60)


def _synthetic_frame(seq: int, t_us: int, w: int = 40, h: int = 30) -> CameraFrame:
    rng = np.random.default_rng(seq)
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    depth = rng.uniform(0.1, 10.0, (h, w)).astype(np.float32)
    depth[0, :5] = 0.0
    return CameraFrame(t_us, seq, Intrinsics.from_fov(w, h, 69.0, 42.0), rgb, depth)


def _assert_same(a: CameraFrame, b: CameraFrame) -> None:
    assert (a.t_us, a.seq, a.intrinsics) == (b.t_us, b.seq, b.intrinsics)
    assert np.array_equal(a.rgb, b.rgb)
    assert np.max(np.abs(a.depth_m - b.depth_m)) <= 0.0005 + 1e-6  # millimetre rounding
    assert np.array_equal(a.depth_m == 0, b.depth_m == 0)


async def _until(cond, what: str) -> None:  # type: ignore[no-untyped-def]
    async with asyncio.timeout(5.0):
        while not cond():
            await asyncio.sleep(0.002)


class TestWireCodec:
    def test_that_a_frame_round_trips_through_the_wire_encoding(self) -> None:
        f = _synthetic_frame(7, 123_456_789)
        data = encode_frame(f)
        header = FrameHeader.unpack(data[: HEADER_STRUCT.size])
        assert header.payload_size == len(data) - HEADER_STRUCT.size
        _assert_same(f, decode_frame(header, data[HEADER_STRUCT.size :]))

    def test_that_the_header_is_little_endian_with_the_documented_layout(self) -> None:
        data = encode_frame(_synthetic_frame(1, 0x0102030405060708))
        assert data[:4] == b"AGCF"
        assert data[8:16] == bytes([8, 7, 6, 5, 4, 3, 2, 1])
        assert int.from_bytes(data[20:22], "little") == 40 and int.from_bytes(data[22:24], "little") == 30
        assert len(data) == 72 + 40 * 30 * 5

    @pytest.mark.parametrize(
        ("offset", "value", "match"),
        [(0, b"XXXX", "magic"), (4, b"\x09\x00", "version"), (64, b"\x00\x00\x00\x00", "sizes")],
    )
    def test_that_corrupt_headers_are_rejected_naming_the_field(
        self, offset: int, value: bytes, match: str
    ) -> None:
        data = bytearray(encode_frame(_synthetic_frame(1, 1)))
        data[offset : offset + len(value)] = value
        with pytest.raises(FrameDecodeError, match=match):
            FrameHeader.unpack(bytes(data[:72]))


class TestSimCameraStream:
    async def test_that_frames_are_rendered_and_sent_only_while_a_client_asks(self) -> None:
        with scene() as s:
            true = s.payload((0.0, 0.0))
            cam = s.camera(SPEC)
            pos, q = vehicle_looking_at(true, 1.5, 0.0, SPEC)
            rendered: list[CameraFrame] = []
            async with CameraStreamServer(port=0) as server:
                stop = asyncio.Event()

                async def sim_loop() -> None:  # the simulator's loop, 100 steps/s of vehicle time
                    t_us = 0
                    while not stop.is_set():
                        t_us += 10_000
                        if server.wants_frames():
                            f = s.render(pos, q, t_us)
                            rendered.append(f)
                            await server.send(f)
                        await asyncio.sleep(0.001)

                loop_task = asyncio.create_task(sim_loop())
                client = SimCameraSource(port=server.port)
                assert isinstance(client, FrameSource)
                await asyncio.sleep(0.05)
                assert rendered == [] and not server.wants_frames()
                frames = []
                async for f in client:
                    frames.append(f)
                    if len(frames) == 3:
                        break
                assert [f.seq for f in frames] == [f.seq for f in rendered[:3]]
                for got, sent in zip(frames, rendered, strict=False):
                    _assert_same(got, sent)
                assert frames[0].intrinsics == cam.intrinsics
                await client.stop()
                await _until(lambda: not server.wants_frames(), "stream stopped")
                n = len(rendered)
                await asyncio.sleep(0.05)
                assert len(rendered) == n
                await client.start()
                more = await client.read_frame()
                assert more is not None and more.seq > frames[-1].seq
                await client.aclose()
                await _until(lambda: not server.wants_frames(), "client gone")
                stop.set()
                await loop_task

    async def test_that_publish_drops_old_frames_for_a_slow_client_and_thins_to_its_rate(self) -> None:
        async with CameraStreamServer(port=0, queue_frames=2) as server:
            reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
            writer.write(encode_request(CMD_START, rate_hz=10.0))
            await writer.drain()
            await _until(server.wants_frames, "client started")
            for k in range(40):  # 30 Hz in vehicle time, published without yielding: queue overflows
                server.publish(_synthetic_frame(k, k * 33_333))
            got = []
            for _ in range(2):
                header = FrameHeader.unpack(await reader.readexactly(HEADER_STRUCT.size))
                got.append(decode_frame(header, await reader.readexactly(header.payload_size)))
            assert [f.seq for f in got] == [36, 39]  # newest two of the 10 Hz subset 0, 3, 6, ...
            assert server.frames_dropped == 12
            writer.close()

    async def test_that_a_stop_withdraws_queued_frames_from_the_lockstep_count(self) -> None:
        """Issue 27: frames a STOP dropped from the queue were never sent; the lockstep echo counts
        frames sent, so a GCS waiting for the count once it streams again is not kept waiting for ever."""
        async with CameraStreamServer(port=0, queue_frames=4) as server:
            reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
            writer.write(encode_request(CMD_START, rate_hz=0.0))
            await writer.drain()
            await _until(server.wants_frames, "client started")
            big = [_synthetic_frame(k, k * 33_333, w=640, h=480) for k in range(12)]  # more than the socket holds
            sent = 0
            for f in big:
                try:
                    async with asyncio.timeout(0.5):
                        sent += await server.send(f)
                except TimeoutError:
                    break  # the queue is full: the reader reads nothing
            writer.write(encode_request(CMD_STOP, rate_hz=0.0))
            await writer.drain()
            await _until(lambda: not server.wants_frames(), "client stopped")
            assert server.frames_withdrawn > 0  # queued, dropped by the STOP, never on the wire
            assert server.frames_sent + server.frames_withdrawn <= sent
            writer.close()

    async def test_that_a_client_that_stops_reading_never_holds_the_lockstep_sender(
            self, monkeypatch: pytest.MonkeyPatch) -> None:
        monkeypatch.setattr(camera_stream, "_STALLED_CLIENT_S", 0.3)
        async with CameraStreamServer(port=0, queue_frames=2) as server:
            _, writer = await asyncio.open_connection("127.0.0.1", server.port)
            writer.write(encode_request(CMD_START, rate_hz=0.0))
            await writer.drain()
            await _until(server.wants_frames, "client started")
            async with asyncio.timeout(10.0):  # never reads: the sender gives it up instead of waiting
                results = [await server.send(_synthetic_frame(k, k * 33_333, w=640, h=480)) for k in range(40)]
            assert not server.wants_frames() and results[-1] is False
            writer.close()

    async def test_that_a_bad_request_closes_only_that_client(self) -> None:
        async with CameraStreamServer(port=0) as server:
            r1, w1 = await asyncio.open_connection("127.0.0.1", server.port)
            w1.write(b"GARBAGE-16-BYTES")
            await w1.drain()
            assert await r1.read() == b""  # closed by the server
            good = SimCameraSource(port=server.port)
            await good.start()
            await _until(server.wants_frames, "good client started")
            server.publish(_synthetic_frame(5, 1000))
            f = await good.read_frame()
            assert f is not None and f.seq == 5
            await good.aclose()

    async def test_that_connecting_to_no_server_names_host_and_port(self) -> None:
        async with CameraStreamServer(port=0) as server:
            port = server.port
        with pytest.raises(CameraSourceError, match=f"tcp:127.0.0.1:{port}"):
            await SimCameraSource(port=port, connect_timeout_s=2.0).start()


class TestReplay:
    async def test_that_recorded_frames_replay_identically(self, tmp_path: Path) -> None:
        frames = [_synthetic_frame(k, 1_000_000 + k * 66_667) for k in range(5)]
        frames = [decode_frame(FrameHeader.unpack(encode_frame(f)[:72]), encode_frame(f)[72:]) for f in frames]
        with CameraRecorder(tmp_path / "camera") as rec:
            for f in frames:
                rec.write(f, t_source_us=f.t_us + 5)
        src = ReplaySource(tmp_path)  # a log directory: its camera/ recording
        replayed = [f async for f in src]
        await src.aclose()
        assert len(replayed) == 5
        for a, b in zip(frames, replayed, strict=True):  # wire frames (whole millimetres): bit-identical
            assert (a.t_us, a.seq, a.intrinsics) == (b.t_us, b.seq, b.intrinsics)
            assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth_m, b.depth_m)
        assert [r.t_source_us for r in read_recording(tmp_path)] == [f.t_us + 5 for f in frames]

    async def test_that_a_replay_is_a_frame_source_that_pauses_on_stop(self, tmp_path: Path) -> None:
        with CameraRecorder(tmp_path / "rec") as rec:
            for k in range(3):
                rec.write(_synthetic_frame(k, 1000 * k))
        src = make_frame_source(parse_camera(f"replay:{tmp_path / 'rec'}"))
        assert isinstance(src, ReplaySource) and isinstance(src, FrameSource) and src.time_base == "vehicle"
        await src.start()
        first = await src.read_frame()
        await src.stop()
        assert first is not None and first.seq == 0 and not src.streaming
        with pytest.raises(TimeoutError):  # stopped: the next frame waits for start()
            await asyncio.wait_for(src.read_frame(), 0.05)
        await src.start()
        rest = [await src.read_frame(), await src.read_frame(), await src.read_frame()]
        await src.aclose()
        assert [f.seq for f in rest if f is not None] == [1, 2] and rest[-1] is None

    def test_that_the_factory_builds_each_source_or_names_what_is_missing(self, tmp_path: Path) -> None:
        sim = make_frame_source(FrameSourceConfig(kind="sim", port=6123))
        assert isinstance(sim, SimCameraSource) and isinstance(sim, FrameSource) and not sim.streaming
        with pytest.raises(CameraSourceError, match="no recording given"):
            make_frame_source(FrameSourceConfig(kind="replay"))
        with pytest.raises(CameraSourceError, match="no recording"):
            make_frame_source(parse_camera(f"replay:{tmp_path / 'nope'}"))
        with pytest.raises(CameraSourceError, match="none"):
            make_frame_source(parse_camera("none"))

    def test_that_camera_texts_parse_or_list_the_forms(self) -> None:
        assert parse_camera("sim").kind == "sim" and parse_camera("none").kind == "none"
        rs = parse_camera("realsense:123456789012")
        assert (rs.kind, rs.serial) == ("realsense", "123456789012") and parse_camera("realsense").serial is None
        rp = parse_camera("replay:runs/x")
        assert rp.kind == "replay" and rp.path == Path("runs/x")
        for bad in ("webcam", "replay:", "sim:1", "", "realsense:", "realsense:no spaces"):
            with pytest.raises(ValueError, match=r"sim, none, realsense\[:SERIAL\] or replay:DIR"):
                parse_camera(bad)
