"""The line protocol to the gripper's microcontroller (docs/hardware.md), sans-IO.

ASCII lines ``$BODY*HH\\n``, ``HH`` the XOR of BODY's bytes in hex (as NMEA), 115200 8N1.

Host to MCU: ``$C`` close (pump on, vent valve shut), ``$O`` open (pump off, vent), ``$T`` tare,
``$P`` keep-alive ping (every 0.5 s; the firmware only reports it, it never vents on silence).
MCU to host: ``$S,<ms>,<force_n|nan>,<beta>,<valve>,<flags>`` at 100 Hz (``valve`` 1 = jamming,
``flags`` the UG_GRIPPER_FLAGS the MCU knows: load cell, actuator, busy), ``$A,<C|O|T|P>`` a
command taken (for T: the tare is done), ``$E,<C|O|T|?>,<reason>`` a command refused.

:class:`McuLink` implements :class:`~gripper_node.hardware.Hardware`: ``feed`` takes the bytes read
from the port, ``take_output`` gives those to write. A line with a bad checksum, unknown type or bad
fields is counted and dropped; no valid ``$S`` for ``lost_after_s`` marks the controller lost (all
readings NaN, commands refused).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gripper_node.hardware import Action, Fault, Reading

__all__ = ["McuLink", "McuStats", "checksum", "frame"]

_LETTER = {Action.CLOSE: "C", Action.OPEN: "O", Action.TARE: "T"}
_MCU_FLAGS = Fault.LOAD_CELL | Fault.ACTUATOR | Fault.BUSY
_MAX_LINE = 120


def checksum(body: str) -> str:
    """Two hex digits: XOR of the body's bytes."""
    x = 0
    for b in body.encode("ascii"):
        x ^= b
    return f"{x:02X}"


def frame(body: str) -> bytes:
    """One protocol line for ``body``."""
    return f"${body}*{checksum(body)}\n".encode("ascii")


@dataclass(slots=True)
class McuStats:
    lines: int = 0
    bad_lines: int = 0      # checksum, syntax or values wrong: dropped
    refusals: int = 0       # $E lines
    last_refusal: str = ""


class McuLink:
    """The host end of the MCU line protocol."""

    def __init__(self, *, lost_after_s: float = 0.3, ping_every_s: float = 0.5) -> None:
        self.stats = McuStats()
        self._lost_after_s = lost_after_s
        self._ping_every_s = ping_every_s
        self._buf = bytearray()
        self._out = bytearray()
        self._last_sample_s: float | None = None
        self._last_ping_s = -math.inf
        self._force_n = math.nan
        self._beta = math.nan
        self._valve: bool | None = None
        self._flags = Fault.NONE
        self.tares = 0

    # -- Hardware ------------------------------------------------------------------------
    def request(self, action: Action, t_s: float) -> str | None:
        if self._lost(t_s):
            return "gripper controller not responding"
        self._out += frame(_LETTER[action])
        return None

    def reading(self, t_s: float) -> Reading:
        if self._lost(t_s):
            return Reading(math.nan, math.nan, self._valve, self.tares, Fault.CONTROLLER_LOST | self._flags)
        force = self._force_n if not self._flags & Fault.LOAD_CELL else math.nan
        return Reading(force, self._beta, self._valve, self.tares, self._flags)

    # -- bytes ---------------------------------------------------------------------------
    def take_output(self, t_s: float) -> bytes:
        """Bytes to write to the port now (commands, and a ping when one is due)."""
        if t_s - self._last_ping_s >= self._ping_every_s:
            self._last_ping_s = t_s
            self._out += frame("P")
        out, self._out = bytes(self._out), bytearray()
        return out

    def feed(self, data: bytes, t_s: float) -> None:
        """Bytes read from the port at ``t_s``."""
        self._buf += data
        while True:
            end = self._buf.find(b"\n")
            if end < 0:
                if len(self._buf) > _MAX_LINE:          # no newline in sight: garbage, resync
                    self._buf.clear()
                    self.stats.bad_lines += 1
                return
            raw = bytes(self._buf[:end]).strip()
            del self._buf[:end + 1]
            if raw:
                self._line(raw, t_s)

    def _line(self, raw: bytes, t_s: float) -> None:
        self.stats.lines += 1
        body = _checked_body(raw)
        if body is None or not self._apply(body.split(","), t_s):
            self.stats.bad_lines += 1

    def _apply(self, f: list[str], t_s: float) -> bool:
        kind = f[0]
        if kind == "S" and len(f) == 6:
            return self._sample(f, t_s)
        if kind == "A" and len(f) == 2 and f[1] in ("C", "O", "T", "P"):
            if f[1] == "T":
                self.tares += 1
            return True
        if kind == "E" and len(f) >= 2:
            self.stats.refusals += 1
            self.stats.last_refusal = ",".join(f[1:])
            return True
        return False

    def _sample(self, f: list[str], t_s: float) -> bool:
        try:
            force, beta, valve, flags = float(f[2]), float(f[3]), int(f[4]), int(f[5])
            int(f[1])
        except ValueError:
            return False
        if not (0.0 <= beta <= 1.0) or valve not in (0, 1) or flags < 0 or math.isinf(force):
            return False
        self._flags = Fault(flags) & _MCU_FLAGS
        if math.isnan(force):
            self._flags |= Fault.LOAD_CELL          # a NaN force is a dead cell, whatever the flags say
        self._force_n, self._beta, self._valve = force, beta, bool(valve)
        self._last_sample_s = t_s
        return True

    def _lost(self, t_s: float) -> bool:
        return self._last_sample_s is None or t_s - self._last_sample_s > self._lost_after_s


def _checked_body(raw: bytes) -> str | None:
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        return None
    if not text.startswith("$") or len(text) < 4 or text[-3] != "*":
        return None
    body = text[1:-3]
    return body if checksum(body) == text[-2:].upper() else None
