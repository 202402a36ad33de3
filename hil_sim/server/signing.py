"""MAVLink 2 signing on the simulator's links, as PX4 does it with MAV_SIGN_CFG.

PX4 (``mavlink_sign_control.cpp``): MAV_SIGN_CFG 0 = signing off; 1 = signed traffic required on
every link except USB; 2 = required everywhere. A frame that is unsigned, signed with another key,
or replayed (its 48-bit timestamp not newer than the last one of its (link id, system, component)
stream) is dropped before any handler sees it; the key is provisioned with SETUP_SIGNING over a
trusted link. Here the serial pty stands for USB; `SimSigning` builds each link's codec
(`mavlink_dialect.codec.MavCodec` does the verification) and:

* counts what each link rejected (`rejected`), and says so once per second per link with a
  STATUSTEXT ("Signing: rejected 3 unsigned, 1 bad signature/replayed on udp ...");
* accepts SETUP_SIGNING only from a trusted link (the pty; any link while signing is off, as on a
  fresh PX4), installs the new key on every link (an all-zero key turns signing off, as in PX4),
  and confirms with a STATUSTEXT.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec, load_signing_key

__all__ = ["SIGN_ALWAYS", "SIGN_NON_USB", "SIGN_OFF", "SimSigning", "signing_from_args", "signing_from_options"]

SIGN_OFF, SIGN_NON_USB, SIGN_ALWAYS = 0, 1, 2  # MAV_SIGN_CFG values
_REPORT_EVERY_S = 1.0  # wall time between STATUSTEXTs about rejected frames, per link


class _Link(Protocol):
    name: str
    codec: MavCodec
    trusted: bool  # the serial pty stands for USB


@dataclass(slots=True)
class _Seen:
    unsigned: int = 0
    bad: int = 0
    pending_unsigned: int = 0
    pending_bad: int = 0
    reported_at: float = -1e9


@dataclass
class SimSigning:
    """Signing policy of the simulator's links.

    Args:
        key: the 32-byte secret (None: signing off until SETUP_SIGNING provisions one).
        mode: MAV_SIGN_CFG (SIGN_OFF, SIGN_NON_USB, SIGN_ALWAYS); with a key and SIGN_OFF, frames
            are signed and signed input verified, but unsigned input is still accepted.
    """

    key: bytes | None = None
    mode: int = SIGN_NON_USB
    clock: Callable[[], float] = time.monotonic
    rejected_unsigned: int = 0  # totals over every link and every key
    rejected_bad_signature: int = 0
    _seen: dict[int, _Seen] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.key is not None and len(self.key) != 32:
            msg = f"signing key must be 32 bytes (got {len(self.key)})"
            raise ValueError(msg)
        if self.mode not in (SIGN_OFF, SIGN_NON_USB, SIGN_ALWAYS):
            msg = f"MAV_SIGN_CFG must be 0, 1 or 2 (got {self.mode})"
            raise ValueError(msg)

    @property
    def active(self) -> bool:
        return self.key is not None and any(self.key)

    def codec(self, system_id: int, *, trusted: bool = False) -> MavCodec:
        """A codec for one link: signs and verifies with the key; unsigned input refused per `mode`."""
        if not self.active:
            return MavCodec(system_id, 1)
        require = self.mode == SIGN_ALWAYS or (self.mode == SIGN_NON_USB and not trusted)
        return MavCodec(system_id, 1, signing_key=self.key, require_signed=require)

    @property
    def rejected(self) -> int:
        return self.rejected_unsigned + self.rejected_bad_signature

    def after_feed(self, link: _Link, statustext: Callable[[str], None]) -> None:
        """Count what `link`'s codec rejected since the last call; report it (rate-limited)."""
        s = link.codec.stats
        seen = self._seen.setdefault(id(link.codec), _Seen())
        new_unsigned, new_bad = s.unsigned_rejected - seen.unsigned, s.bad_signature - seen.bad
        seen.unsigned, seen.bad = s.unsigned_rejected, s.bad_signature
        self.rejected_unsigned += new_unsigned
        self.rejected_bad_signature += new_bad
        seen.pending_unsigned += new_unsigned
        seen.pending_bad += new_bad
        now = self.clock()
        if seen.pending_unsigned + seen.pending_bad == 0 or now - seen.reported_at < _REPORT_EVERY_S:
            return  # counted; said once the period is over
        statustext(f"Signing: rejected {seen.pending_unsigned} unsigned, {seen.pending_bad} bad sig/replay")
        seen.pending_unsigned = seen.pending_bad = 0
        seen.reported_at = now

    def setup_signing(self, msg: mav.MAVLink_setup_signing_message, link: _Link, links: Sequence[_Link],
                      system_id: int, statustext: Callable[[str], None]) -> bool:
        """Handle SETUP_SIGNING from `link`; True when the new key was installed on every link."""
        if msg.target_system not in (0, system_id):
            return False
        if self.active and not link.trusted:
            statustext("Signing: SETUP_SIGNING refused (untrusted link)")
            return False
        key = bytes(msg.secret_key)
        self.key = key if any(key) else None
        for other in links:
            old = other.codec
            self._carry(old)
            other.codec = self.codec(system_id, trusted=other.trusted)
            if self.active:
                # the sender's initial timestamp: nothing older is accepted (replays of earlier traffic)
                other.codec.mav.signing.timestamp = max(other.codec.mav.signing.timestamp,
                                                        int(msg.initial_timestamp))
        statustext("Signing: key installed" if self.active else "Signing: disabled")
        return True

    def _carry(self, old: MavCodec) -> None:
        """Keep the totals of a codec that is replaced (its counters go with it)."""
        seen = self._seen.pop(id(old), _Seen())
        self.rejected_unsigned += max(old.stats.unsigned_rejected - seen.unsigned, 0)
        self.rejected_bad_signature += max(old.stats.bad_signature - seen.bad, 0)


def signing_from_options(key_path: Path | None, require: bool) -> SimSigning:
    """`--signing-key FILE [--require-signing]`: MAV_SIGN_CFG 1 with a key (signed traffic required except
    on the serial pty, which stands for USB), 2 with ``require``; no key: off until SETUP_SIGNING
    provisions one. Raises `SigningKeyError` (bad or unsafe key file)."""
    key = None if key_path is None else load_signing_key(key_path)
    return SimSigning(key=key, mode=SIGN_ALWAYS if require else SIGN_NON_USB)


def signing_from_args(args: argparse.Namespace) -> SimSigning:
    """`signing_from_options` of a parsed `aerograsp sim` / `aerograsp run` namespace (its ``signing_key``
    and ``require_signing``, absent ones meaning no key / not required)."""
    ns = vars(args)
    key_path = ns.get("signing_key")
    return signing_from_options(None if key_path is None else Path(key_path), bool(ns.get("require_signing", False)))
