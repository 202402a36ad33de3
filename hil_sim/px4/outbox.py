"""Where the autopilot and its helpers put what they send: an :class:`Outbox` (sans-IO).

The helpers (gripper commands, telemetry streams, parameter protocol) get an :class:`Outbox`, never the
autopilot. :class:`MessageQueue` is the autopilot's: it queues :class:`Outgoing` messages until the
server drains and encodes them, marks periodic stream emissions (a link's rate limiter may decimate
those, never a reply), answers COMMAND_ACKs and sends STATUSTEXT as PX4 does (at most once per vehicle
second for the same text, MAVLink 2 chunks beyond 50 bytes).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol

from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MAVLinkMessage

__all__ = ["SEV_CRITICAL", "SEV_INFO", "SEV_WARNING", "MessageQueue", "Outbox", "Outgoing"]

SEV_CRITICAL, SEV_WARNING, SEV_INFO = mav.MAV_SEVERITY_CRITICAL, mav.MAV_SEVERITY_WARNING, mav.MAV_SEVERITY_INFO


class Outbox(Protocol):
    """What the autopilot's helpers send on."""

    def send(self, msg: MAVLinkMessage, *, stream: bool = False) -> None:
        """Queue a message; ``stream``: a periodic stream emission (the link's rate limiter may drop it)."""

    def ack(self, command: int, result: int, src: tuple[int, int], progress: int = 0) -> None:
        """Queue a COMMAND_ACK for ``command`` to the sender ``src`` (system, component)."""

    def statustext(self, text: str, severity: int = SEV_CRITICAL) -> None:
        """Send a STATUSTEXT (rate-limited per text)."""


class Outgoing(NamedTuple):  # a tuple: built for every message on the 100 Hz path
    """One queued message and whether it is a stream emission (else a reply, always sent)."""

    msg: MAVLinkMessage
    stream: bool = False


class MessageQueue:
    """The autopilot's :class:`Outbox`: messages queue until :meth:`drain`.

    Args:
        encoder: the autopilot's pymavlink encoder (its system and component id).
        clock: vehicle time [s] now (the STATUSTEXT rate limit runs on it).
    """

    def __init__(self, encoder: mav.MAVLink, clock: Callable[[], float]) -> None:
        self._mav = encoder
        self._clock = clock
        self._out: list[Outgoing] = []
        self._text_last: dict[str, float] = {}
        self._text_id = 0

    def send(self, msg: MAVLinkMessage, *, stream: bool = False) -> None:
        self._out.append(Outgoing(msg, stream))

    def drain(self) -> list[Outgoing]:
        """Take every queued message (oldest first)."""
        out, self._out = self._out, []
        return out

    def ack(self, command: int, result: int, src: tuple[int, int], progress: int = 0) -> None:
        self.send(self._mav.command_ack_encode(command, result, progress, 0, src[0], src[1]))

    def statustext(self, text: str, severity: int = SEV_CRITICAL) -> None:
        """Send a STATUSTEXT, at most once per vehicle second for the same text (PX4 rate-limits too)."""
        t_s = self._clock()
        last = self._text_last.get(text)
        if last is not None and t_s - last < 1.0:
            return
        self._text_last[text] = t_s
        raw = text.encode()
        if len(raw) <= 50:
            self.send(self._mav.statustext_encode(severity, raw))
            return
        # MAVLink 2 chunked STATUSTEXT: same id, chunk_seq 0.., the last chunk shorter than 50 bytes.
        self._text_id = self._text_id % 65535 + 1
        chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)]
        if len(chunks[-1]) == 50:
            chunks.append(b"")
        for seq, chunk in enumerate(chunks):
            self.send(self._mav.statustext_encode(severity, chunk, self._text_id, seq))
