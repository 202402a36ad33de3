"""Garbage, truncated and bit-flipped input never raises out of the link and is counted."""

from __future__ import annotations

import asyncio

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcs.link import MavConnection
from gcs.link.testing import MemoryLink
from mavlink_dialect.codec import MavCodec

_SENDER = MavCodec(1, 1)
_FRAMES = [
    _SENDER.encode(_SENDER.mav.heartbeat_encode(2, 12, 129, 393216, 4)),
    _SENDER.encode(_SENDER.mav.ug_gripper_status_encode(123456, -1.96, 0.0, 0.2, 2, 1, 1)),
    _SENDER.encode(_SENDER.mav.local_position_ned_encode(1000, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3)),
    _SENDER.encode(_SENDER.mav.command_ack_encode(400, 0, 0, 0, 255, 190)),
]
_FILLER = _FRAMES[0] * 30  # enough intact frames to complete any claimed length (<= 280 bytes)

_SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _connection() -> MavConnection:
    # Not started: feed() is the reader's decode-and-dispatch step, driven by the test.
    return MavConnection(MemoryLink.pair()[0], heartbeat_rate_hz=None, peer_timeout_s=None)


def _delivered_are_intact(msgs: list) -> bool:
    return all(bytes(m.get_msgbuf()) in _FRAMES for m in msgs)


class TestLinkFuzz:
    @_SETTINGS
    @given(st.binary(min_size=1, max_size=600))
    def test_that_garbage_never_raises_and_only_intact_frames_come_out(self, garbage: bytes) -> None:
        conn = _connection()
        msgs = conn.feed(garbage) + conn.feed(_FILLER)
        assert _delivered_are_intact(msgs)
        assert msgs, "the parser must resynchronise on the intact frames after garbage"
        if not any(f in garbage for f in _FRAMES):
            assert conn.stats.bad_frames >= 1

    @_SETTINGS
    @given(st.sampled_from(_FRAMES), st.data())
    def test_that_a_truncated_frame_is_dropped_and_counted(self, frame: bytes, data: st.DataObject) -> None:
        cut = data.draw(st.integers(1, len(frame) - 1))
        conn = _connection()
        msgs = conn.feed(frame[:cut]) + conn.feed(_FILLER)
        assert _delivered_are_intact(msgs)
        assert len(msgs) <= 30, "only the filler frames may come out"
        assert conn.stats.bad_frames >= 1

    @_SETTINGS
    @given(st.sampled_from(_FRAMES), st.data())
    def test_that_a_bit_flipped_frame_is_dropped_and_counted(self, frame: bytes, data: st.DataObject) -> None:
        bit = data.draw(st.integers(0, 8 * len(frame) - 1))
        flipped = bytearray(frame)
        flipped[bit // 8] ^= 1 << (bit % 8)
        conn = _connection()
        msgs = conn.feed(bytes(flipped)) + conn.feed(_FILLER)
        assert _delivered_are_intact(msgs)
        assert bytes(flipped) not in [bytes(m.get_msgbuf()) for m in msgs]
        assert conn.stats.bad_frames >= 1
        assert conn.stats.dropped >= 1

    async def test_that_garbage_over_a_running_link_is_counted_and_the_link_keeps_working(self) -> None:
        a, b = MemoryLink.pair()
        async with MavConnection(b, heartbeat_rate_hz=None) as conn:
            a.send(b"\xfd\x09garbage\x00\xff" * 10)
            a.send(_FRAMES[1][:10])
            a.send(_FILLER)
            hb = await conn.wait_for("HEARTBEAT", timeout_s=5)
            assert hb.custom_mode == 393216
            await asyncio.sleep(0.01)
            assert conn.stats.bad_frames >= 2
            assert not conn.closed
