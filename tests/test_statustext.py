"""STATUSTEXT assembly: single texts, chunked texts joined by id/chunk_seq, lost chunks, interleaved senders."""

from __future__ import annotations

from gcs.link.statustext import StatustextAssembler
from mavlink_dialect.codec import MavCodec, dialect

CRIT = dialect.MAV_SEVERITY_CRITICAL


def _frames(codec: MavCodec, text: str, text_id: int, severity: int = CRIT) -> list[bytes]:
    raw = text.encode()
    if text_id == 0:
        return [codec.encode(codec.mav.statustext_encode(severity, raw, 0, 0))]
    chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)]
    if len(chunks[-1]) == 50:
        chunks.append(b"")
    return [codec.encode(codec.mav.statustext_encode(severity, c, text_id, i)) for i, c in enumerate(chunks)]


def _feed(asm: StatustextAssembler, rx: MavCodec, frames: list[bytes], t_s: float = 0.0) -> list[str]:
    return [str(s) for f in frames for m in rx.feed(f) for s in asm.feed(t_s, m)]


def test_that_a_single_text_comes_out_with_its_severity() -> None:
    tx, rx, asm = MavCodec(1, 1), MavCodec(245, 190), StatustextAssembler()
    out = [s for f in _frames(tx, "Arming denied: vehicle not landed", 0) for m in rx.feed(f) for s in asm.feed(3.0, m)]
    assert [(s.text, s.severity_name, s.t_s, s.system_id, s.complete) for s in out] == [
        ("Arming denied: vehicle not landed", "CRITICAL", 3.0, 1, True)]


def test_that_chunks_are_joined_and_a_multiple_of_fifty_ends_with_an_empty_chunk() -> None:
    tx, rx, asm = MavCodec(1, 1), MavCodec(245, 190), StatustextAssembler()
    long = "Failsafe: offboard control lost, no manual control, switching to Land mode now; " * 2
    assert _feed(asm, rx, _frames(tx, long, 5)) == [f"[CRITICAL] {long}"]
    exact = "y" * 100
    frames = _frames(tx, exact, 6)
    assert len(frames) == 3
    assert _feed(asm, rx, frames[:2]) == []
    assert _feed(asm, rx, frames[2:]) == [f"[CRITICAL] {exact}"]


def test_that_two_senders_interleave_and_a_lost_chunk_is_given_out_late_and_marked() -> None:
    a, b, rx, asm = MavCodec(1, 1), MavCodec(1, 25), MavCodec(245, 190), StatustextAssembler(timeout_s=1.0)
    fa, fb = _frames(a, "A" * 120, 9), _frames(b, "B" * 70, 9)
    assert _feed(asm, rx, [fa[0], fb[0], fa[2]], 0.0) == []  # fa[1] lost
    assert _feed(asm, rx, [fb[1]], 0.2) == [f"[CRITICAL] {'B' * 70}"]
    assert asm.get_timer() == 1.0
    late = asm.expire(1.5)
    assert [(s.text, s.complete) for s in late] == [("A" * 50 + "..." + "A" * 20, False)]
    assert asm.get_timer() is None


def test_that_a_sender_that_never_finishes_cannot_grow_the_table() -> None:
    tx, rx, asm = MavCodec(1, 1), MavCodec(245, 190), StatustextAssembler(max_pending=4)
    out = _feed(asm, rx, [_frames(tx, "z" * 60, i)[0] for i in range(1, 11)])
    assert len(out) == 6 and all(s.endswith("[incomplete]") for s in out)
    assert len(asm._pending) == 4
