"""MAVLink 2 signature checking that a forged frame cannot poison, PX4's unsigned whitelist, passphrase keys.

pymavlink's ``MAVLink.check_signature`` stores a stream's timestamp *before* it compares the HMAC, so
one frame signed with a wrong key and a far-future timestamp makes every later genuine frame of that
(link id, system, component) stream look replayed: a single forged frame cuts a signed link, and it
also grows the stream table without bound. :class:`VerifyingMAVLink` overrides that one method:

1. the 6-byte signature (SHA-256 over key + frame without the signature, truncated) is compared first,
   in constant time; a mismatch changes no state;
2. then the replay window of the MAVLink signing spec: a known stream's timestamp must increase; a new
   stream is accepted unless its timestamp is more than one minute (6,000,000 x 10 us) behind ours;
3. only then is the stream's timestamp stored and ours raised to it (the spec: our next frames must
   not be older than anything we accepted).

``UNSIGNED_WHITELIST`` is PX4's ``unsigned_messages`` (mavlink_sign_control.cpp): RADIO_STATUS,
ADSB_VEHICLE and COLLISION are accepted unsigned even where signing is required (radios and ADS-B
receivers do not sign). ``key_from_passphrase`` is MAVProxy's ``signing setup PASSPHRASE``: the key is
the SHA-256 of the passphrase's UTF-8 bytes, so both tools derive the same key.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
from typing import Final

from mavlink_dialect import jamming_gripper as dialect

__all__ = ["NEW_STREAM_WINDOW", "UNSIGNED_WHITELIST", "VerifyingMAVLink", "key_from_passphrase"]

# PX4 accepts these unsigned even when signing is required (main; newer PX4 adds HEARTBEAT).
UNSIGNED_WHITELIST: Final = frozenset({
    dialect.MAVLINK_MSG_ID_RADIO_STATUS,
    dialect.MAVLINK_MSG_ID_ADSB_VEHICLE,
    dialect.MAVLINK_MSG_ID_COLLISION,
})
NEW_STREAM_WINDOW: Final = 6_000_000  # 1 minute in the signing timestamp's 10 us units (the spec)
_SIG_LEN: Final = 6
_BLOCK_LEN: Final = dialect.MAVLINK_SIGNATURE_BLOCK_LEN  # link id (1) + timestamp (6) + signature (6)
_TIMESTAMP = struct.Struct("<IH")


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte signing key MAVProxy derives from a passphrase (SHA-256 of its UTF-8 bytes)."""
    if not passphrase:
        msg = "signing passphrase must not be empty"
        raise ValueError(msg)
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


class VerifyingMAVLink(dialect.MAVLink):
    """pymavlink's ``MAVLink`` with a signature check that verifies the HMAC before it stores anything."""

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:  # noqa: N803
        signing = self.signing
        key = signing.secret_key
        if key is None or len(msgbuf) < dialect.HEADER_LEN_V2 + 2 + _BLOCK_LEN:
            return False
        digest = hashlib.sha256(key + bytes(msgbuf[:-_SIG_LEN])).digest()[:_SIG_LEN]
        if not hmac.compare_digest(digest, bytes(msgbuf[-_SIG_LEN:])):
            return False  # wrong key or a damaged frame: no state may change
        link_id = msgbuf[-_BLOCK_LEN]
        low, high = _TIMESTAMP.unpack(bytes(msgbuf[-12:-_SIG_LEN]))
        timestamp = low + (high << 32)
        stream = (link_id, srcSystem, srcComponent)
        last = signing.stream_timestamps.get(stream)
        if last is not None:
            if timestamp <= last:
                return False  # a replay (or a reordered frame) of a known stream
        elif timestamp + NEW_STREAM_WINDOW < signing.timestamp:
            return False  # a new stream more than a minute old: a recording played back
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        return True
