"""The fast ``_pack`` (mavlink_dialect.fast_encode) writes exactly the frames and attributes pymavlink's writes."""

from __future__ import annotations

import random
from typing import Any

from mavlink_samples import random_message as _random_message

from mavlink_dialect import fast_encode
from mavlink_dialect.codec import MavCodec, dialect


def _packed(msg: Any, original: bool, **codec_args: Any) -> tuple[bytes, dict[str, Any], dict[str, Any]]:
    codec = MavCodec(7, 42, **codec_args, signing_clock=lambda: 1.7e9)
    codec.mav.seq = 200
    if original:
        buf = bytes(fast_encode._ORIGINAL(msg, codec.mav, msg.crc_extra, _payload(msg)))
    else:
        buf = codec.encode(msg)
    attrs = {k: v for k, v in vars(msg).items() if k != "_header"}
    return buf, attrs, dict(vars(msg._header))


def _payload(msg: Any) -> bytes:
    """The payload the message's generated pack() hands to _pack (captured, not recomputed)."""
    seen: list[bytes] = []

    def capture(self: Any, mav: Any, crc_extra: int, payload: bytes, force_mavlink1: bool = False) -> bytes:
        seen.append(payload)
        return b""

    dialect.MAVLink_message._pack = capture  # type: ignore[method-assign]
    try:
        msg.pack(MavCodec(7, 42).mav)
    finally:
        fast_encode.install()
    return seen[0]


class TestFastEncode:
    def test_that_every_message_type_packs_as_pymavlink_packs_it(self) -> None:
        rng = random.Random(3)
        for cls in sorted(dialect.mavlink_map.values(), key=lambda c: c.id):
            for zero in (False, True):
                msg = _random_message(cls, rng, zero)
                assert _packed(msg, original=True) == _packed(msg, original=False), cls.msgname

    def test_that_signed_and_mavlink1_frames_keep_pymavlink_s_pack(self) -> None:
        msg = dialect.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3)
        signed = MavCodec(1, 1, signing_key=bytes(32)).encode(msg)
        assert signed[2] & dialect.MAVLINK_IFLAG_SIGNED and len(signed) == 12 + 9 + 13
        v1 = MavCodec(1, 1).encode(msg, force_mavlink1=True)
        assert v1[0] == dialect.PROTOCOL_MARKER_V1
        [back] = MavCodec(255, 190).feed(v1)
        assert back.get_type() == "HEARTBEAT" and back.custom_mode == 0
