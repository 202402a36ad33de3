"""Link loss from MAVLink sequence-number gaps, per sender."""

from __future__ import annotations

import asyncio

import pytest

from aerocommon.transport.transport import Transport
from gcs.link import MavConnection
from gcs.link.sequence import SequenceGaps
from mavlink_dialect.codec import MavCodec


class _Null(Transport):
    def send(self, data: bytes) -> None:
        pass


def test_that_gaps_count_as_lost_frames_across_the_wrap_and_per_sender() -> None:
    g = SequenceGaps()
    for seq in (250, 251, 253, 255, 2, 3):  # 252, 254, 0, 1 lost (across the 255 -> 0 wrap)
        g.update(1, 1, seq)
    for seq in (7, 8, 9):  # another component of the same system, its own numbering
        g.update(1, 100, seq)
    g.update(2, 1, 40)
    assert g.lost == {1: 4} and g.received == {1: 9, 2: 1}
    assert g.loss_fraction(1) == pytest.approx(4 / 13) and g.loss_fraction(2) == 0.0 and g.loss_fraction(9) == 0.0


def test_that_a_duplicate_or_reordered_frame_is_not_255_losses() -> None:
    g = SequenceGaps()
    for seq in (10, 11, 11, 12, 9, 13):
        g.update(1, 1, seq)
    assert g.lost.get(1, 0) == 0 and g.out_of_order == 2


def test_that_a_connection_counts_the_frames_a_sender_never_delivered() -> None:
    async def run() -> MavConnection:
        conn = MavConnection(_Null(), heartbeat_rate_hz=None, peer_timeout_s=None)
        vehicle = MavCodec(1, 1)
        frames = [vehicle.encode(vehicle.mav.heartbeat_encode(2, 12, 0, 0, 4)) for _ in range(10)]
        for k, frame in enumerate(frames):
            if k not in (3, 4, 7):  # three frames lost on the way
                conn.feed(frame)
        return conn

    conn = asyncio.run(run())
    assert conn.sequence.lost == {1: 3} and conn.sequence.received == {1: 7}
