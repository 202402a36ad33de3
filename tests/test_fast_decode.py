"""The codec's fast decode path returns exactly what pymavlink's parser returns (mavlink_dialect.fast_decode)."""

from __future__ import annotations

import random
from typing import Any

import pytest
from mavlink_samples import random_message as _random_message

from mavlink_dialect import codec as codec_module
from mavlink_dialect import fast_decode
from mavlink_dialect.codec import MavCodec, dialect


def _slow(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(codec_module, "take_frame", lambda mav: fast_decode.NOT_HANDLED)


def _same(a: Any, b: Any) -> None:
    assert type(a) is type(b)
    va, vb = dict(vars(a)), dict(vars(b))
    ha, hb = vars(va.pop("_header")), vars(vb.pop("_header"))
    assert ha == hb
    assert va == vb


def _stream(seed: int) -> bytes:
    rng = random.Random(seed)
    enc = MavCodec(1, 1)
    out = bytearray()
    for cls in sorted(dialect.mavlink_map.values(), key=lambda c: c.id):
        for zero in (False, True):
            out += enc.encode(_random_message(cls, rng, zero))
    return bytes(out)


def _decode_all(data: bytes, chunks: list[int]) -> tuple[list[Any], Any, tuple[int, int, int]]:
    dec = MavCodec(255, 190)
    msgs: list[Any] = []
    at = 0
    for n in chunks:
        msgs += dec.feed(data[at:at + n])
        at += n
    msgs += dec.feed(data[at:])
    mav = dec.mav
    return msgs, dec.stats, (mav.total_packets_received, mav.total_receive_errors, len(mav.buf) - mav.buf_index)


class TestFastDecode:
    def test_that_every_message_type_decodes_as_pymavlink_decodes_it(self, monkeypatch: pytest.MonkeyPatch) -> None:
        data = _stream(0)
        fast, fast_stats, fast_counts = _decode_all(data, [])
        _slow(monkeypatch)
        slow, slow_stats, slow_counts = _decode_all(data, [])
        assert len(fast) == len(slow) == 2 * len(dialect.mavlink_map)
        for a, b in zip(fast, slow, strict=True):
            _same(a, b)
        assert fast_stats == slow_stats and fast_counts == slow_counts

    def test_that_split_chunks_garbage_bad_crcs_and_unknown_ids_are_handled_alike(
            self, monkeypatch: pytest.MonkeyPatch) -> None:
        rng = random.Random(1)
        frames = [MavCodec(1, 1).encode(_random_message(cls, rng)) for cls in
                  (dialect.MAVLink_attitude_quaternion_message, dialect.MAVLink_local_position_ned_message,
                   dialect.MAVLink_param_value_message, dialect.MAVLink_heartbeat_message)]
        bad_crc = bytearray(frames[0])
        bad_crc[-1] ^= 0xFF
        unknown = bytearray(frames[1])
        unknown[7:10] = bytes((0xAB, 0xCD, 0x0E))  # an id no dialect defines
        mav1 = MavCodec(1, 1).encode(_random_message(dialect.MAVLink_heartbeat_message, rng), force_mavlink1=True)
        data = b"".join([b"\x00\x01garbage", frames[0], bytes(bad_crc), frames[1], bytes(unknown), mav1, frames[2],
                         b"\xfd\x05", frames[3], frames[0], frames[0][:7]])
        chunks = [rng.randint(1, 40) for _ in range(20)]
        fast, fast_stats, fast_counts = _decode_all(data, chunks)
        _slow(monkeypatch)
        slow, slow_stats, slow_counts = _decode_all(data, chunks)
        assert [m.get_type() for m in fast] == [m.get_type() for m in slow]
        for a, b in zip(fast, slow, strict=True):
            _same(a, b)
        assert fast_stats == slow_stats and fast_counts == slow_counts
        assert fast_stats.bad_frames >= 2

    def test_that_signed_links_take_pymavlink_s_path(self) -> None:
        key = bytes(range(32))
        frame = MavCodec(1, 1, signing_key=key).encode(dialect.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3))
        dec = MavCodec(255, 190, signing_key=key, require_signed=True)
        dec.mav.buf.extend(frame)
        assert fast_decode.take_frame(dec.mav) is fast_decode.NOT_HANDLED
        dec.mav.buf = bytearray()
        assert [m.get_type() for m in dec.feed(frame)] == ["HEARTBEAT"] and dec.mav.signing.goodsig_count == 1
