"""A cheaper ``MAVLink_message._pack`` for unsigned MAVLink 2 frames (the generated module stays as mavgen wrote it).

pymavlink's ``_pack`` strips a payload's trailing zero bytes one Python comparison at a time (the
telemetry's unused array fields are 16+ zero bytes), builds the header through an object and a
float comparison, and sums the CRC through a class; at 100 Hz telemetry that was most of the
simulator's encode time (issue 16). :func:`install` replaces ``_pack`` on the generated base class
with :func:`_pack_v2`, which produces the same frame and sets the same ``_payload``, ``_header``,
``_msgbuf`` and ``_crc``; signed frames and MAVLink 1 go to pymavlink's own ``_pack``.
``tests/test_fast_encode.py`` holds the two equal on every message type.
"""

from __future__ import annotations

import struct
from typing import Any

from mavlink_dialect import jamming_gripper as dialect

__all__ = ["install"]

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_V2 = float(dialect.WIRE_PROTOCOL_VERSION) == 2.0
_ORIGINAL = dialect.MAVLink_message._pack
_mcrf4xx = dialect.mcrf4xx


def _crc16(data: bytes) -> int:
    if _mcrf4xx is not None:
        return int(_mcrf4xx(data, 0xFFFF))
    return int(dialect.x25crc(data).crc)


def _pack_v2(self: Any, mav: Any, crc_extra: int, payload: bytes, force_mavlink1: bool = False) -> bytes:
    if force_mavlink1 or not _V2 or mav.signing.sign_outgoing:
        return bytes(_ORIGINAL(self, mav, crc_extra, payload, force_mavlink1=force_mavlink1))
    # MAVLink 2 strips trailing zero bytes, but keeps one byte of an all-zero payload
    body = payload.rstrip(b"\x00") or payload[:1]
    msg_id = self._header.msgId
    mlen = len(body)
    self._payload = body
    self._header = dialect.MAVLink_header(msg_id, incompat_flags=0, compat_flags=0, mlen=mlen, seq=mav.seq,
                                          srcSystem=mav.srcSystem, srcComponent=mav.srcComponent)
    frame = _HEADER.pack(dialect.PROTOCOL_MARKER_V2, mlen, 0, 0, mav.seq, mav.srcSystem, mav.srcComponent,
                         msg_id & 0xFFFF, msg_id >> 16) + body
    crc = _crc16(frame[1:] + bytes((crc_extra,)))
    self._crc = crc
    frame += _CRC.pack(crc)
    self._msgbuf = bytearray(frame)
    return frame


def install() -> None:
    """Use :func:`_pack_v2` for every message of the generated dialect (idempotent)."""
    dialect.MAVLink_message._pack = _pack_v2  # type: ignore[method-assign]
