"""A fast path through pymavlink's decoder for the frames that dominate a link: unsigned MAVLink 2.

pymavlink's ``MAVLink.parse_char`` walks a frame through several Python layers (prefix checks,
header unpacking twice, a per-message generic reorder that sums list slices for every array field,
``MAVLink_bad_data`` on the way out); at 100 Hz telemetry each way that was a sixth of a lockstep
mission's wall time (issue 16). :func:`take_frame` does the same work for one complete unsigned
MAVLink 2 frame at the head of the parser's buffer with a per-message plan computed once, and
returns exactly what ``parse_char`` would have returned (the same message class, fields,
``_header``, ``_msgbuf``, ``_payload``, ``_crc``; pymavlink's counters moved the same way).
Everything else (MAVLink 1, signed frames, any frame while a signing key is set, garbage, a partial
frame) is left to pymavlink: :func:`take_frame` returns ``NOT_HANDLED`` and the caller asks
``parse_char``. ``tests/test_fast_decode.py`` holds the two paths equal on every message type.
"""

from __future__ import annotations

import enum
import struct
from typing import Any, Final

from mavlink_dialect import jamming_gripper as dialect

__all__ = ["BAD_FRAME", "NOT_HANDLED", "Skipped", "take_frame"]


class Skipped(enum.Enum):
    """What `take_frame` returns instead of a message."""

    NOT_HANDLED = "not a frame for this path: let pymavlink parse it"
    BAD_FRAME = "a complete frame that pymavlink would return as BAD_DATA / unknown"


NOT_HANDLED: Final = Skipped.NOT_HANDLED
BAD_FRAME: Final = Skipped.BAD_FRAME

_V2 = dialect.PROTOCOL_MARKER_V2
_HDR = dialect.HEADER_LEN_V2
_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_mcrf4xx = dialect.mcrf4xx


class _Plan:
    """How one message type's unpacked tuple becomes its constructor's arguments (pymavlink's decode)."""

    __slots__ = ("cls", "unpack", "size", "crc_extra", "picks", "has_bytes")

    def __init__(self, cls: Any) -> None:
        self.cls = cls
        self.unpack = cls.unpacker.unpack
        self.size = cls.unpacker.size
        self.crc_extra = bytes((cls.crc_extra,))
        orders, lengths = cls.orders, cls.lengths
        # (start, length) into the unpacked tuple per constructor argument; pymavlink recomputes this
        # (sum(len_map[:order])) for every message with an array field
        if sum(lengths) == len(lengths):  # no arrays: a plain reorder
            self.picks: tuple[tuple[int, int], ...] = tuple((o, 1) for o in orders)
        else:
            self.picks = tuple((sum(lengths[:o]), lengths[o]) for o in orders)
        fmt = cls.unpacker.format
        self.has_bytes = "s" in fmt or "c" in fmt  # char fields: unpacked as bytes, NUL-stripped

    def build(self, t: tuple[Any, ...]) -> list[Any]:
        args: list[Any] = []
        for tip, n in self.picks:
            field = t[tip]
            if n == 1 or isinstance(field, bytes):
                args.append(field)
            else:
                args.append(list(t[tip:tip + n]))
        if self.has_bytes:
            for i, elem in enumerate(args):
                if isinstance(elem, bytes):
                    args[i] = elem.rstrip(b"\x00")
        return args


_PLANS: dict[int, _Plan] = {}


def _plan(msg_id: int) -> _Plan | None:
    plan = _PLANS.get(msg_id)
    if plan is None:
        cls = dialect.mavlink_map.get(msg_id)
        if cls is None:
            return None
        plan = _PLANS[msg_id] = _Plan(cls)
    return plan


def _crc16(data: bytes) -> int:
    if _mcrf4xx is not None:
        return int(_mcrf4xx(data, 0xFFFF))
    return int(dialect.x25crc(data).crc)


def take_frame(mav: dialect.MAVLink) -> dialect.MAVLink_message | Skipped:
    """Decode the unsigned MAVLink 2 frame at the head of ``mav``'s buffer (a ``dialect.MAVLink``).

    Returns the message, ``BAD_FRAME`` (bad CRC or unknown id: consumed and counted as pymavlink
    counts it) or ``NOT_HANDLED`` (nothing consumed).
    """
    buf, i = mav.buf, mav.buf_index
    avail = len(buf) - i
    if avail < _HDR + 2 or buf[i] != _V2 or buf[i + 2] != 0 or mav.signing.secret_key is not None:
        return NOT_HANDLED
    mlen = buf[i + 1]
    end = i + _HDR + mlen + 2
    if end > len(buf):
        return NOT_HANDLED  # partial: pymavlink keeps its own state for the wait
    msgbuf = buf[i:end]
    mav.buf_index = end
    mav.expected_length = _HDR + 2
    if end == len(buf):  # parse_char frees an emptied buffer
        mav.buf = bytearray()
        mav.buf_index = 0
    _, _, incompat, compat, seq, src_sys, src_comp, id_lo, id_hi = _HEADER.unpack_from(msgbuf)
    msg_id = id_lo | (id_hi << 16)
    plan = _plan(msg_id)
    crc = _CRC.unpack_from(msgbuf, _HDR + mlen)[0]
    if plan is None or (crc != _crc16(bytes(msgbuf[1:_HDR + mlen]) + plan.crc_extra) and not dialect.MAVLINK_IGNORE_CRC):
        if plan is not None:  # pymavlink: MAVLink_bad_data (an error); an unknown id is not one
            mav.total_receive_errors += 1
        mav.total_packets_received += 1
        return BAD_FRAME
    payload = bytes(msgbuf[_HDR:_HDR + mlen])
    size = plan.size
    if mlen < size:  # MAVLink 2 strips trailing zero bytes
        payload += bytes(size - mlen)
    try:
        m: dialect.MAVLink_message = plan.cls(*plan.build(plan.unpack(payload[:size])))
    except Exception:  # noqa: BLE001 - pymavlink turns a failed constructor into BAD_DATA too
        mav.total_receive_errors += 1
        mav.total_packets_received += 1
        return BAD_FRAME
    m._signed = False
    m._msgbuf = msgbuf
    m._payload = msgbuf[6:-2]  # sic: pymavlink's offset (the MAVLink 1 header length)
    m._crc = crc
    m._header = dialect.MAVLink_header(msg_id, incompat, compat, mlen, seq, src_sys, src_comp)
    mav.total_packets_received += 1
    return m
