"""STATUSTEXT assembly, sans-IO: the autopilot's words, with their severity, chunked texts joined.

MAVLink 2's STATUSTEXT carries at most 50 bytes; a longer text is sent as chunks with the same
non-zero ``id`` and ``chunk_seq`` 0, 1, ...; the last chunk is shorter than 50 bytes (NUL-terminated;
a text of exactly 50 x k bytes ends with an empty chunk). ``id`` 0 is a text of one message.
:class:`StatustextAssembler` joins chunks per (system, component, id); a text whose last chunk never
comes is given out after ``timeout_s`` with what arrived, marked incomplete, and a missing chunk shows
as "..." (QGroundControl does the same). Times are the caller's (seconds on any one clock).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mavlink_dialect.codec import dialect

__all__ = ["SEVERITY_NAMES", "StatusText", "StatustextAssembler"]

SEVERITY_NAMES = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")  # MAV_SEVERITY
_CHUNK = 50


@dataclass(frozen=True, slots=True)
class StatusText:
    """One text from a MAVLink component."""

    t_s: float
    system_id: int
    component_id: int
    severity: int  # MAV_SEVERITY: 0 EMERGENCY .. 7 DEBUG
    text: str
    complete: bool = True

    @property
    def severity_name(self) -> str:
        return SEVERITY_NAMES[self.severity] if 0 <= self.severity < len(SEVERITY_NAMES) else str(self.severity)

    def __str__(self) -> str:
        tail = "" if self.complete else " [incomplete]"
        return f"[{self.severity_name}] {self.text}{tail}"


@dataclass(slots=True)
class _Partial:
    t_first_s: float
    severity: int
    chunks: dict[int, bytes] = field(default_factory=dict)
    last_seq: int | None = None


class StatustextAssembler:
    """Joins STATUSTEXT chunks into texts. ``feed`` and ``expire`` return finished texts, oldest first."""

    def __init__(self, timeout_s: float = 1.0, max_pending: int = 32) -> None:
        self.timeout_s = timeout_s
        self.max_pending = max_pending  # a sender that never finishes its texts cannot grow this
        self._pending: dict[tuple[int, int, int], _Partial] = {}

    def feed(self, t_s: float, msg: dialect.MAVLink_statustext_message) -> list[StatusText]:
        """Take one STATUSTEXT message received at ``t_s``."""
        raw = _text_bytes(msg.text)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        text_id = int(getattr(msg, "id", 0) or 0)
        out = self.expire(t_s)
        if text_id == 0:
            out.append(StatusText(t_s, *src, int(msg.severity), _decode(raw)))
            return out
        key = (*src, text_id)
        part = self._pending.get(key)
        if part is None:
            if len(self._pending) >= self.max_pending:
                out.append(self._finish(min(self._pending, key=lambda k: self._pending[k].t_first_s), False))
            part = self._pending[key] = _Partial(t_s, int(msg.severity))
        seq = int(getattr(msg, "chunk_seq", 0) or 0)
        part.chunks[seq] = raw
        if len(raw) < _CHUNK:
            part.last_seq = seq
        if part.last_seq is not None and len(part.chunks) == part.last_seq + 1:
            out.append(self._finish(key, True))
        return out

    def expire(self, now_s: float) -> list[StatusText]:
        """Texts whose last chunk is overdue at ``now_s``, as far as they came."""
        late = [k for k, p in self._pending.items() if now_s - p.t_first_s > self.timeout_s]
        return [self._finish(k, False) for k in sorted(late, key=lambda k: self._pending[k].t_first_s)]

    def get_timer(self) -> float | None:
        """When the oldest pending text is due (None: nothing pending)."""
        return min((p.t_first_s + self.timeout_s for p in self._pending.values()), default=None)

    def _finish(self, key: tuple[int, int, int], complete: bool) -> StatusText:
        part = self._pending.pop(key)
        top = max(part.chunks) if part.last_seq is None else part.last_seq
        text = "".join(_decode(part.chunks[i]) if i in part.chunks else "..." for i in range(top + 1))
        return StatusText(part.t_first_s, key[0], key[1], part.severity, text, complete)


def _text_bytes(text: object) -> bytes:
    raw = text if isinstance(text, bytes) else str(text).encode("utf-8", errors="replace")
    return raw.split(b"\x00", 1)[0]


def _decode(raw: bytes) -> str:
    return raw.decode("utf-8", errors="replace")
