"""Whole MAVLink frames packed into writes: several frames per datagram, never one split across two."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["DATAGRAM_BYTES", "pack_frames"]

DATAGRAM_BYTES = 1200  # under a path MTU, so a remote peer gets every datagram whole


def pack_frames(frames: Iterable[bytes], limit: int = DATAGRAM_BYTES) -> list[bytes]:
    """The frames joined, in order, into writes of at most ``limit`` bytes (a larger frame goes alone)."""
    out: list[bytes] = []
    chunk: list[bytes] = []
    size = 0
    for frame in frames:
        if chunk and size + len(frame) > limit:
            out.append(b"".join(chunk))
            chunk, size = [], 0
        chunk.append(frame)
        size += len(frame)
    if chunk:
        out.append(b"".join(chunk))
    return out
