"""A pure MAVLink 2 codec over pymavlink's generated ``MAVLink`` class (no IO).

Theory of operation
-------------------
pymavlink's generated ``MAVLink`` object is a parser and an encoder bound to a file
object. We give it none: ``feed(data)`` pushes received bytes through its parser and
returns the decoded messages (a list, never ``None``); ``encode(msg)`` packs one message
with our system/component id and the next sequence number (the codec owns ``seq``), signs
it when a key is set, and returns the frame's bytes. The caller moves the bytes.

Malformed input never raises out of ``feed``: a frame with a bad CRC, an unknown id, a
bad signature or garbage bytes is counted in ``stats`` and dropped, and the parser resyncs
on the next magic byte. With ``require_signed`` unsigned MAVLink 2 frames and all MAVLink 1
frames are rejected (counted in ``stats.unsigned_rejected``), except PX4's whitelist
(RADIO_STATUS, ADSB_VEHICLE, COLLISION). Signatures are checked by
``mavlink_dialect.signing.VerifyingMAVLink``: the HMAC first, then the spec's replay window (a
stream's timestamp must increase; a new stream may be at most a minute old), so a forged frame
changes no state and a replayed frame is rejected (both counted as ``bad_signature``).

A frame that fails (bad CRC, bad signature) may be a truncated frame that swallowed the head of the
next one: the parser resumes one byte after the failed frame's start, so a genuine frame behind a
damaged one is still found.

Signing keys are 32 bytes (MAVLink 2 signing); ``load_signing_key`` reads one from a file
that holds either the 32 raw bytes or 64 hexadecimal characters.
"""

from __future__ import annotations

import os
import stat
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mavlink_dialect import fast_encode
from mavlink_dialect import jamming_gripper as dialect
from mavlink_dialect.fast_decode import BAD_FRAME, NOT_HANDLED, take_frame
from mavlink_dialect.signing import UNSIGNED_WHITELIST, VerifyingMAVLink, key_from_passphrase

fast_encode.install()  # the same frames as pymavlink's _pack, cheaper (issue 16)

__all__ = ["CodecStats", "MavCodec", "MAVLinkMessage", "key_from_passphrase", "load_signing_key",
           "SigningKeyError", "dialect"]

MAVLinkMessage = dialect.MAVLink_message

# Seconds from the UNIX epoch to the MAVLink signing epoch (2015-01-01 00:00:00 UTC).
_SIGNING_EPOCH_S = 1420070400
_MAGICS = (dialect.PROTOCOL_MARKER_V1, dialect.PROTOCOL_MARKER_V2)


class SigningKeyError(ValueError):
    """A signing key file is missing or not 32 bytes (raw) / 64 hex characters."""


def load_signing_key(path: str | Path, *, private: bool = True) -> bytes:
    """Read a 32-byte MAVLink 2 signing key from ``path`` (raw bytes or 64 hex characters).

    ``private``: refuse a file that its group or others may read or write (as ssh does with keys).
    """
    p = Path(path)
    try:
        with p.open("rb") as f:
            raw = f.read(1025)  # a key is 32 or 64 bytes: never read a huge file or a device whole
            mode = os.fstat(f.fileno()).st_mode
    except OSError as exc:
        msg = f"signing key file {p}: cannot read ({exc.strerror})"
        raise SigningKeyError(msg) from exc
    key = _parse_key(raw)
    if key is None:
        size = f"{len(raw)}" if len(raw) <= 1024 else "more than 1024"
        msg = f"signing key file {p}: must hold 32 raw bytes or 64 hex characters (got {size} bytes)"
        raise SigningKeyError(msg)
    if private and mode & 0o077:
        msg = (f"signing key file {p}: unsafe permissions {stat.S_IMODE(mode):04o} (group/others may read it); "
               f"run: chmod 600 {p}")
        raise SigningKeyError(msg)
    return key


def _parse_key(raw: bytes) -> bytes | None:
    if len(raw) == 32:
        return raw
    text = raw.decode("ascii", errors="replace").strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            return None
    return None


@dataclass(slots=True)
class CodecStats:
    """Counters of what the codec saw. Every dropped frame is in exactly one *_dropped-ish bucket."""

    rx_messages: int = 0
    tx_messages: int = 0
    rx_bytes: int = 0
    tx_bytes: int = 0
    bad_frames: int = 0  # bad CRC, unknown message id, unparsable bytes
    bad_signature: int = 0  # wrong key, replayed or stale timestamp
    unsigned_rejected: int = 0  # unsigned (or MAVLink 1) frame while signing is required

    @property
    def dropped(self) -> int:
        return self.bad_frames + self.bad_signature + self.unsigned_rejected


class MavCodec:
    """MAVLink 2 encoder/decoder for the aerograsp dialect (common.xml + jamming gripper).

    Args:
        system_id: our MAVLink system id (1..255).
        component_id: our component id.
        signing_key: 32-byte key; when given, outgoing frames are signed and incoming
            signed frames are verified.
        require_signed: reject incoming frames that are not signed with ``signing_key``.
        link_id: the signing link id of our outgoing frames.
        signing_clock: seconds since the UNIX epoch for signing timestamps (defaults to
            ``time.time``; the timestamp only has to increase, tests pass their own).
    """

    def __init__(
        self,
        system_id: int,
        component_id: int,
        *,
        signing_key: bytes | None = None,
        require_signed: bool = False,
        link_id: int = 0,
        signing_clock: Callable[[], float] = time.time,
    ) -> None:
        if not 1 <= system_id <= 255 or not 0 <= component_id <= 255:
            msg = f"system_id must be 1..255 and component_id 0..255 (got {system_id}, {component_id})"
            raise ValueError(msg)
        if require_signed and signing_key is None:
            msg = "require_signed needs a signing_key"
            raise ValueError(msg)
        self.mav = VerifyingMAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True
        self.stats = CodecStats()
        self._require_signed = require_signed
        self._signing_clock = signing_clock
        self.mav.signing.link_id = link_id
        if signing_key is not None:
            self.set_signing(signing_key, require_signed=require_signed)

    def set_signing(self, key: bytes | None, *, require_signed: bool = False) -> None:
        """Sign (and verify) with ``key`` from now on; None turns signing off (``aerograsp signing setup``)."""
        signing = self.mav.signing
        if key is None:
            if require_signed:
                msg = "require_signed needs a signing_key"
                raise ValueError(msg)
            signing.secret_key, signing.sign_outgoing, signing.allow_unsigned_callback = None, False, None
            self._require_signed = False
            return
        if len(key) != 32:
            msg = f"signing key must be 32 bytes (got {len(key)})"
            raise SigningKeyError(msg)
        signing.secret_key, signing.sign_outgoing = key, True
        signing.allow_unsigned_callback = self._allow_unsigned
        self._require_signed = require_signed
        self._resync_signing_timestamp()

    @property
    def system_id(self) -> int:
        return self.mav.srcSystem

    @property
    def component_id(self) -> int:
        return self.mav.srcComponent

    @property
    def signing(self) -> bool:
        return self.mav.signing.sign_outgoing

    def _allow_unsigned(self, _mav: object, msg_id: int) -> bool:
        return not self._require_signed or msg_id in UNSIGNED_WHITELIST

    def _resync_signing_timestamp(self) -> None:
        # Signing timestamps are in 10 us units since 2015; they must never go backwards.
        now = int((self._signing_clock() - _SIGNING_EPOCH_S) * 100_000)
        self.mav.signing.timestamp = max(self.mav.signing.timestamp, now)

    def encode(self, msg: MAVLinkMessage, *, force_mavlink1: bool = False) -> bytes:
        """Pack ``msg`` with our ids and the next sequence number; sign it if a key is set."""
        if self.mav.signing.sign_outgoing:
            self._resync_signing_timestamp()
        buf = msg.pack(self.mav, force_mavlink1=force_mavlink1)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.mav.total_packets_sent += 1
        self.mav.total_bytes_sent += len(buf)
        self.stats.tx_messages += 1
        self.stats.tx_bytes += len(buf)
        return bytes(buf)

    def feed(self, data: bytes, *, whole_frames: bool = False) -> list[MAVLinkMessage]:
        """Parse received bytes; return every complete, valid message (possibly none).

        Never raises on malformed input: bad frames are counted in ``stats`` and dropped.
        A partial frame stays buffered until the rest arrives, unless ``whole_frames`` (a UDP
        datagram holds whole frames only): then a partial frame at the end is damage, dropped, and
        what follows its first byte is searched for frames before the next datagram comes.
        """
        self.stats.rx_bytes += len(data)
        out: list[MAVLinkMessage] = []
        mav = self.mav
        mav.buf.extend(data)
        while True:
            while self._take_one(out):
                pass
            if not whole_frames or mav.buf_len() == 0:
                return out
            self.stats.bad_frames += 1  # a frame cut short (or a false magic byte) at the datagram's end
            self._resync(mav.buf, mav.buf_index)

    def _take_one(self, out: list[MAVLinkMessage]) -> bool:
        """Parse at most one frame at the head of the buffer into ``out``; False when more bytes are needed."""
        mav = self.mav
        signing = mav.signing
        buf, start = mav.buf, mav.buf_index  # parse_char may free the buffer: keep it for a resync
        fast = take_frame(mav)  # an unsigned MAVLink 2 frame, without pymavlink's per-byte layers
        if fast is BAD_FRAME:
            self.stats.bad_frames += 1
            self._resync(buf, start)
            return True
        if fast is not NOT_HANDLED:
            self.stats.rx_messages += 1
            out.append(fast)
            return True
        if len(buf) - start >= 3 and buf[start] == dialect.PROTOCOL_MARKER_V2 and buf[start + 2] & ~1:
            # unknown incompat flags: not a frame (pymavlink would wait for its whole length first)
            self.stats.bad_frames += 1
            self._resync(buf, start)
            return True
        bad_sig, rejected = signing.badsig_count, signing.reject_count
        try:
            msg = mav.parse_char(b"")
        except Exception:  # noqa: BLE001 - robust parsing should absorb all; be safe anyway
            self.stats.bad_frames += 1
            self._resync(buf, start)
            return True
        if msg is None:
            return False
        if signing.badsig_count != bad_sig:
            # Wrong key or replayed timestamp. pymavlink even lets such a frame through
            # as "unsigned" when unsigned frames are allowed: never acceptable here.
            self.stats.bad_signature += 1
            self._resync(buf, start)
        elif signing.reject_count != rejected:
            self.stats.unsigned_rejected += 1
        elif msg.get_type() == "BAD_DATA" or isinstance(msg, dialect.MAVLink_unknown):
            # An unknown id cannot be CRC-checked (no crc_extra): treat it as garbage.
            self.stats.bad_frames += 1
            if buf[start] in _MAGICS:  # a failed frame, not a run of garbage before a magic byte
                self._resync(buf, start)
        else:
            self.stats.rx_messages += 1
            out.append(msg)
        return True

    def _resync(self, buf: bytearray, start: int) -> None:
        """Resume parsing one byte after a failed frame's start (it may have swallowed a genuine frame)."""
        mav = self.mav
        mav.buf = bytearray(buf[start + 1 :])  # feed appends nothing while parsing: this is all that is left
        mav.buf_index = 0
        mav.expected_length = dialect.HEADER_LEN_V1 + 2
