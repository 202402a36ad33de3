"""Fuzz of a signed link, both ends: forged, replayed, truncated and garbage frames among genuine traffic.

The GCS end is `MavConnection`'s codec with `--require-signing`; the simulator end is the codec
`SimSigning` builds for an untrusted link (MAV_SIGN_CFG 1). Each run interleaves genuine frames with
frames signed with wrong keys (timestamps far in the future, in the past and now, on the genuine
stream's own link/system/component), replays of earlier genuine frames, genuine frames cut short,
unsigned frames and random bytes, delivered as datagrams and as a byte stream cut at random points.
Every intact genuine frame must arrive, in order; no other frame may (PX4's unsigned whitelist aside).
"""

from __future__ import annotations

import itertools
import os
import random
import time
from collections.abc import Callable, Iterator

import pytest

from gcs.link import MavConnection
from gcs.link.testing import MemoryLink
from hil_sim.server.signing import SimSigning
from mavlink_dialect.codec import MavCodec, MAVLinkMessage, dialect, key_from_passphrase
from mavlink_dialect.signing import NEW_STREAM_WINDOW

KEY = key_from_passphrase("aerograsp fuzz")
WRONG_KEYS = [bytes(32), bytes(range(32)), key_from_passphrase("aerograsp fuzz ")]
FORGED = 1_000_000_000  # forged frames carry time_usec / param1 from here up
_YEAR_S = 365 * 86400.0


def _clock(offset_s: float = 0.0) -> Callable[[], float]:
    start, counter = time.time() + offset_s, itertools.count()
    return lambda: start + next(counter) * 1e-4


Feed = Callable[..., list[MAVLinkMessage]]


def _gcs_end() -> Feed:
    conn = MavConnection(MemoryLink.pair()[0], signing_key=KEY, require_signed=True,
                         heartbeat_rate_hz=None, peer_timeout_s=None)
    return conn.codec.feed


def _sim_end() -> Feed:
    return SimSigning(key=KEY).codec(1, trusted=False).feed


def _genuine(codec: MavCodec, i: int) -> bytes:
    if codec.system_id == 1:  # the vehicle speaks telemetry
        return codec.encode(codec.mav.ug_gripper_status_encode(i, 1.0, 0.5, 0.0, 1, 0, 0))
    return codec.encode(codec.mav.command_long_encode(1, 1, 400, 0, float(i), *[0.0] * 6))


def _marker(m: MAVLinkMessage) -> int:
    return int(m.time_usec) if m.get_type() == "UG_GRIPPER_STATUS" else int(m.param1)


def _traffic(rng: random.Random, sender: MavCodec, n: int) -> Iterator[tuple[bytes, int | None]]:
    """(bytes, the genuine marker they carry intact or None), genuine frames in order among attacks."""
    sent: list[bytes] = []
    forgers = [MavCodec(sender.system_id, sender.component_id, signing_key=k, signing_clock=_clock(dt))
               for k in WRONG_KEYS for dt in (100 * _YEAR_S, -3600.0, 0.0)]
    unsigned = MavCodec(sender.system_id, sender.component_id)
    forged = itertools.count(FORGED)
    for i in range(n):
        frame = _genuine(sender, i)
        kind = rng.random()
        if kind < 0.1:  # the genuine frame is cut short on the wire: it is lost, the next must not be
            # at least 3 bytes short, and never just before a 0xfd: a stream parser completes a frame cut
            # by one byte with the next frame's magic, and when that byte was 0xfd (1 in 256) the frame is
            # whole again and rightly accepted, the next one lost (seen once in CI, with a wall-clock seed)
            cut = rng.randrange(1, len(frame) - 2)
            yield frame[: cut - 1 if frame[cut] == 0xFD else cut], None
        else:
            yield frame, i
            sent.append(frame)  # only what arrived intact can be replayed (else it is a first delivery)
        for _ in range(rng.randrange(0, 3)):
            attack = rng.randrange(5)
            if attack == 0:
                yield _genuine(rng.choice(forgers), next(forged)), None
            elif attack == 1:
                yield (rng.choice(sent) if sent else b"\xfd"), None  # replay
            elif attack == 2:
                f = _genuine(rng.choice(forgers), next(forged))
                yield f[: rng.randrange(1, len(f))], None
            elif attack == 3:
                yield _genuine(unsigned, next(forged)), None
            else:
                yield bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40))), None
    for i in range(n, n + 8):  # the link goes on: a stream parser may still wait on a false header's length
        yield _genuine(sender, i), i


def _deliver(feed: Feed, items: list[tuple[bytes, int | None]],
             rng: random.Random, as_stream: bool) -> list[MAVLinkMessage]:
    if not as_stream:
        return [m for data, _ in items for m in feed(data, whole_frames=True)]
    blob = b"".join(data for data, _ in items)
    out: list[MAVLinkMessage] = []
    i = 0
    while i < len(blob):
        step = rng.randrange(1, 300)
        out += feed(blob[i:i + step])
        i += step
    return out


@pytest.mark.parametrize("as_stream", [False, True], ids=["datagrams", "stream"])
@pytest.mark.parametrize("end", ["gcs", "sim"])
@pytest.mark.parametrize("seed", range(int(os.environ.get("FUZZ_SEEDS", "4"))))  # FUZZ_SEEDS=50: longer
def test_that_no_genuine_frame_is_lost_and_no_forged_one_accepted(end: str, as_stream: bool, seed: int) -> None:
    rng = random.Random(seed * 2 + as_stream)
    sender = (MavCodec(1, 1, signing_key=KEY, signing_clock=_clock()) if end == "gcs"
              else MavCodec(245, 190, signing_key=KEY, signing_clock=_clock()))
    feed = _gcs_end() if end == "gcs" else _sim_end()
    items = list(_traffic(rng, sender, 300))
    got = [_marker(m) for m in _deliver(feed, items, rng, as_stream)]
    expected = [g for _, g in items if g is not None]
    assert [g for g in got if g >= FORGED] == []  # 0 forged accepted
    assert got == expected  # 0 genuine lost, none duplicated, in order
    assert len(expected) > 200


@pytest.mark.parametrize("future_s", [60.0, 100 * _YEAR_S])
def test_that_a_forged_future_timestamp_does_not_cut_the_stream(future_s: float) -> None:
    # pymavlink's own check stores the forged timestamp before the HMAC: every later genuine frame
    # of the stream then looks like a replay
    vehicle = MavCodec(1, 1, signing_key=KEY, signing_clock=_clock())
    forger = MavCodec(1, 1, signing_key=WRONG_KEYS[1], signing_clock=_clock(future_s))
    rx = MavCodec(245, 190, signing_key=KEY, require_signed=True)
    # datagrams: on a byte stream a 0xfd inside the rejected frame's random signature may start a false
    # header whose length swallows the next frames (the parser's resync; 1.7 % of runs, seen in CI), which
    # is the stream's own hazard, not the timestamp's this test is about
    assert [m.time_usec for m in rx.feed(_genuine(vehicle, 0), whole_frames=True)] == [0]
    assert rx.feed(_genuine(forger, FORGED), whole_frames=True) == []
    assert [m.time_usec for m in rx.feed(_genuine(vehicle, 1) + _genuine(vehicle, 2), whole_frames=True)] == [1, 2]
    assert rx.stats.bad_signature == 1
    assert len(rx.mav.signing.stream_timestamps) == 1  # a forged frame adds no stream


def test_that_a_new_stream_more_than_a_minute_old_is_rejected_and_a_recent_one_accepted() -> None:
    rx = MavCodec(245, 190, signing_key=KEY, require_signed=True)
    now_ts = rx.mav.signing.timestamp
    old = MavCodec(1, 1, signing_key=KEY, signing_clock=_clock(-(NEW_STREAM_WINDOW / 100_000 + 5)))
    recent = MavCodec(1, 2, signing_key=KEY, signing_clock=_clock(-30.0))
    assert rx.feed(_genuine(old, 0), whole_frames=True) == []
    assert [m.time_usec for m in rx.feed(_genuine(recent, 7), whole_frames=True)] == [7]
    assert rx.mav.signing.timestamp >= now_ts


def test_that_px4s_unsigned_whitelist_passes_when_signing_is_required() -> None:
    rx = MavCodec(245, 190, signing_key=KEY, require_signed=True)
    radio = MavCodec(51, 68)  # a SiK radio does not sign
    frames = [radio.encode(radio.mav.radio_status_encode(200, 190, 80, 70, 60, 0, 0)),
              radio.encode(radio.mav.adsb_vehicle_encode(1, 0, 0, 0, 0, 0, 0, 0, b"X", 0, 0, 0, 0)),
              radio.encode(radio.mav.collision_encode(0, 1, 1, 0, 0.0, 0.0, 0.0)),
              radio.encode(radio.mav.heartbeat_encode(2, 12, 0, 0, 3))]
    assert [m.get_type() for f in frames for m in rx.feed(f)] == ["RADIO_STATUS", "ADSB_VEHICLE", "COLLISION"]
    assert rx.stats.unsigned_rejected == 1
    # a whitelisted id with a wrong signature is still forged, not "unsigned"
    forger = MavCodec(51, 68, signing_key=WRONG_KEYS[0], signing_clock=_clock())
    assert rx.feed(forger.encode(forger.mav.radio_status_encode(1, 1, 1, 1, 1, 0, 0))) == []
    assert rx.stats.bad_signature == 1


def test_that_a_passphrase_key_is_mavproxys_sha256() -> None:
    import hashlib

    assert key_from_passphrase("secret") == hashlib.sha256(b"secret").digest()
    assert len(key_from_passphrase("ünïcode")) == 32
    with pytest.raises(ValueError, match="empty"):
        key_from_passphrase("")


def test_that_every_frame_type_of_the_stock_parser_still_decodes() -> None:
    # the verifying class changes only the signature check: an unsigned link decodes as before
    tx, rx = MavCodec(1, 1), MavCodec(245, 190)
    frames = [tx.encode(tx.mav.heartbeat_encode(2, 12, 0, 0, 3)),
              tx.encode(tx.mav.statustext_encode(dialect.MAV_SEVERITY_CRITICAL, b"Arming denied", 0, 0))]
    assert [m.get_type() for m in rx.feed(b"".join(frames))] == ["HEARTBEAT", "STATUSTEXT"]
