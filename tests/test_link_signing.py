"""MAVLink 2 signing: signed accepted; unsigned rejected when required; wrong key and replay rejected."""

from __future__ import annotations

import asyncio
import itertools
import time

import pytest

from gcs.link import MavConnection, UdpTransport, open_transport
from gcs.link.testing import MemoryLink
from mavlink_dialect.codec import MavCodec, SigningKeyError

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))


def _clock():
    # Strictly increasing signing time near now (a new stream more than a minute away from
    # the receiver's own timestamp is rejected as stale).
    start, counter = time.time(), itertools.count()
    return lambda: start + next(counter) * 1e-3


def _receiver(require_signed: bool = True, key: bytes | None = KEY) -> MavConnection:
    return MavConnection(MemoryLink.pair()[0], signing_key=key, require_signed=require_signed,
                         heartbeat_rate_hz=None, peer_timeout_s=None)


def _status(codec: MavCodec, t_us: int) -> bytes:
    return codec.encode(codec.mav.ug_gripper_status_encode(t_us, 1.0, 0.5, 0.0, 1, 0, 0))


class TestSigning:
    def test_that_signed_frames_with_the_right_key_are_accepted(self) -> None:
        sender = MavCodec(1, 1, signing_key=KEY, signing_clock=_clock())
        rx = _receiver()
        frames = [_status(sender, t) for t in range(5)]
        assert all(len(f) == len(frames[0]) and f[2] & 0x01 for f in frames)  # incompat flag: signed
        msgs = [m for f in frames for m in rx.feed(f)]
        assert [m.time_usec for m in msgs] == [0, 1, 2, 3, 4]
        assert rx.stats.dropped == 0

    def test_that_unsigned_frames_are_rejected_when_signing_is_required(self) -> None:
        rx = _receiver(require_signed=True)
        unsigned = MavCodec(1, 1)
        assert rx.feed(_status(unsigned, 1)) == []
        assert rx.feed(unsigned.encode(unsigned.mav.heartbeat_encode(2, 12, 0, 0, 3), force_mavlink1=True)) == []
        assert rx.stats.unsigned_rejected == 2

    def test_that_unsigned_frames_pass_when_signing_is_not_required(self) -> None:
        rx = _receiver(require_signed=False)
        assert [m.time_usec for m in rx.feed(_status(MavCodec(1, 1), 7))] == [7]

    def test_that_a_wrong_key_is_rejected_even_when_unsigned_is_allowed(self) -> None:
        wrong = MavCodec(1, 1, signing_key=OTHER_KEY, signing_clock=_clock())
        for require in (True, False):
            rx = _receiver(require_signed=require)
            assert rx.feed(_status(wrong, 1)) == []
            assert rx.stats.bad_signature == 1

    def test_that_a_replayed_frame_is_rejected(self) -> None:
        sender = MavCodec(1, 1, signing_key=KEY, signing_clock=_clock())
        rx = _receiver()
        first, second = _status(sender, 1), _status(sender, 2)
        assert len(rx.feed(first)) == 1 and len(rx.feed(second)) == 1
        assert rx.feed(first) == [] and rx.feed(second) == []
        assert rx.stats.bad_signature == 2

    def test_that_a_stale_timestamp_from_a_new_stream_is_rejected(self) -> None:
        old = MavCodec(1, 1, signing_key=KEY, signing_clock=lambda: time.time() - 3600)
        rx = _receiver()
        assert rx.feed(_status(old, 1)) == []
        assert rx.stats.bad_signature == 1

    def test_that_a_key_file_must_hold_32_bytes(self, tmp_path) -> None:
        bad = tmp_path / "short.key"
        bad.write_bytes(b"too short")
        with pytest.raises(SigningKeyError, match="32 raw bytes"):
            asyncio.run(MavConnection.open("udpin:127.0.0.1:0", signing_key_file=bad))

    async def test_that_a_signed_udp_link_accepts_signed_and_rejects_the_rest(self, tmp_path) -> None:
        key_file = tmp_path / "link.key"
        key_file.write_text(KEY.hex())
        key_file.chmod(0o600)
        gcs = await MavConnection.open("udpin:127.0.0.1:0", signing_key_file=key_file, require_signed=True,
                                       heartbeat_rate_hz=None)
        assert isinstance(gcs.transport, UdpTransport)
        raw = await open_transport(f"udpout:127.0.0.1:{gcs.transport.local_address[1]}")
        good = MavCodec(1, 1, signing_key=KEY)
        async with gcs:
            captured = _status(good, 1)
            raw.send(captured)
            assert (await gcs.wait_for("UG_GRIPPER_STATUS", timeout_s=5)).time_usec == 1
            raw.send(_status(MavCodec(1, 1), 2))  # unsigned
            raw.send(_status(MavCodec(1, 1, signing_key=OTHER_KEY), 3))  # wrong key
            raw.send(captured)  # replay
            raw.send(_status(good, 4))  # sentinel: datagrams on loopback keep their order
            assert (await gcs.wait_for("UG_GRIPPER_STATUS", timeout_s=5)).time_usec == 4
            s = gcs.stats
            assert (s.unsigned_rejected, s.bad_signature, s.rx_messages) == (1, 2, 2)
            # and what we send is signed with our key: a strict peer accepts it
            peer = MavCodec(1, 1, signing_key=KEY, require_signed=True)
            gcs.send(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4))
            frame = await asyncio.wait_for(raw.recv(), 5)
            assert [m.get_type() for m in peer.feed(frame)] == ["HEARTBEAT"]
        await raw.aclose()
