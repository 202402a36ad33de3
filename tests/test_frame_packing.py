"""aerocommon.transport.packing: whole frames into writes under the datagram limit, order kept."""

from __future__ import annotations

from aerocommon.transport.packing import DATAGRAM_BYTES, pack_frames


def test_that_frames_pack_in_order_without_splitting_one_and_a_big_frame_goes_alone() -> None:
    frames = [bytes([k]) * n for k, n in enumerate((500, 500, 500, 280, 1500, 10))]
    writes = pack_frames(frames)
    assert b"".join(writes) == b"".join(frames)
    assert [len(w) for w in writes] == [1000, 780, 1500, 10]
    assert all(len(w) <= DATAGRAM_BYTES for w in writes if len(w) != 1500)
    assert pack_frames([]) == []
