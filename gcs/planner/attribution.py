"""Who changed the vehicle's mode, decided from what the wire shows (sans-IO: times and messages in).

When the vehicle leaves the mode the GCS commanded, the mode alone does not say who did it: PX4's
offboard-loss failsafe switches to Position, exactly as a pilot's switch does, and QGroundControl's
Hold/Return/Land buttons select the same modes as PX4's own failsafes. :class:`TakeoverEvidence` keeps
the last few seconds of evidence a GCS can actually observe and :meth:`TakeoverEvidence.attribute`
weighs it, strongest first:

1. **Another ground station** (``ground_station_takeover``): a mode-changing COMMAND_LONG/INT or
   SET_MODE to the vehicle from another (system, component) seen on the link (a shared serial or a
   router that forwards), or the vehicle's COMMAND_ACK, ACCEPTED, addressed to another station (PX4
   sends the ack to the sender; on a broadcast link or through a router we see it too).
2. **The pilot** (``pilot_takeover``): RC_CHANNELS moving (a channel changed by more than
   ``rc_threshold_us``), or the autopilot saying so in a STATUSTEXT.
3. **The offboard-loss failsafe** (``autopilot_failsafe``): a gap longer than COM_OF_LOSS_T in our own
   setpoint stream, or in what arrived from the vehicle (a link outage is both ways: our setpoints
   could not reach it either), just before the change.
4. **Another failsafe** (``autopilot_failsafe``): a STATUSTEXT that names a failsafe, or HEARTBEAT
   ``system_status`` CRITICAL/EMERGENCY.
5. **The mode alone** (as before): a manual/position mode is taken as the pilot's, any other as the
   autopilot's, and the reason says that nothing else was seen.

All times are on one clock the caller chooses (the flight's link clock: vehicle time in lockstep,
monotonic seconds in real time). The reason of each attribution says what was seen.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from aerocommon.px4 import mav_cmd_name
from mavlink_dialect.codec import dialect

__all__ = ["Attribution", "Cause", "TakeoverEvidence", "TakeoverKind"]

TakeoverKind = Literal["ground_station_takeover", "pilot_takeover", "autopilot_failsafe"]
Cause = Literal["foreign_command", "rc_input", "pilot_report", "offboard_loss", "failsafe_report", "mode_only"]

# Commands by which another station takes the vehicle (PX4 leaves OFFBOARD on each).
MODE_COMMANDS = frozenset({
    dialect.MAV_CMD_DO_SET_MODE, dialect.MAV_CMD_NAV_RETURN_TO_LAUNCH, dialect.MAV_CMD_NAV_LAND,
    dialect.MAV_CMD_NAV_LOITER_UNLIM, dialect.MAV_CMD_DO_REPOSITION, dialect.MAV_CMD_DO_PAUSE_CONTINUE,
    dialect.MAV_CMD_MISSION_START, dialect.MAV_CMD_NAV_TAKEOFF, dialect.MAV_CMD_COMPONENT_ARM_DISARM,
    dialect.MAV_CMD_DO_FLIGHTTERMINATION,
})
SET_MODE_MESSAGE = -1  # the SET_MODE message (not a MAV_CMD) in `command_seen`
_ACCEPTED = (dialect.MAV_RESULT_ACCEPTED, dialect.MAV_RESULT_IN_PROGRESS)
_CRITICAL_STATES = {dialect.MAV_STATE_CRITICAL: "CRITICAL", dialect.MAV_STATE_EMERGENCY: "EMERGENCY"}


@dataclass(frozen=True, slots=True)
class Attribution:
    kind: TakeoverKind
    cause: Cause
    reason: str  # what was seen, for the summary's aborted_reason and the event log


class TakeoverEvidence:
    """The recent evidence of who commands the vehicle.

    Args:
        own_system, own_component: our identity (our own commands and acks are not foreign).
        offboard_loss_s: PX4's COM_OF_LOSS_T [s] (the vehicle's parameter when known).
        window_s: how far back before a mode change evidence counts [s].
        rc_threshold_us: an RC channel change that is a pilot's input [us] (more than noise and trim).
    """

    def __init__(self, own_system: int, own_component: int, *, offboard_loss_s: float = 1.0,
                 window_s: float = 3.0, rc_threshold_us: int = 60) -> None:
        self.own = (own_system, own_component)
        self.offboard_loss_s = offboard_loss_s
        self.window_s = window_s
        self.rc_threshold_us = rc_threshold_us
        self._last_setpoint: float | None = None
        self._last_rx: float | None = None
        self._gaps: deque[tuple[float, float, str]] = deque(maxlen=16)  # (t_end, length, "setpoint"|"vehicle")
        self._foreign: deque[tuple[float, str]] = deque(maxlen=16)
        self._rc_stable: list[int] | None = None
        self._rc_moves: deque[tuple[float, str]] = deque(maxlen=16)
        self._texts: deque[tuple[float, str]] = deque(maxlen=32)
        self._status: deque[tuple[float, int]] = deque(maxlen=8)

    # -- evidence in ---------------------------------------------------------------------------
    def setpoint_sent(self, t_s: float) -> None:
        """One of our setpoints left for the vehicle."""
        self._gap(self._last_setpoint, t_s, "setpoint")
        self._last_setpoint = t_s

    def received(self, t_s: float) -> None:
        """Anything arrived from the vehicle."""
        self._gap(self._last_rx, t_s, "vehicle")
        self._last_rx = t_s

    def command_seen(self, t_s: float, src: tuple[int, int], command: int) -> None:
        """A COMMAND_LONG/INT (or SET_MODE: ``SET_MODE_MESSAGE``) to the vehicle from ``src``, seen on the link."""
        if src != self.own and (command in MODE_COMMANDS or command == SET_MODE_MESSAGE):
            name = "SET_MODE" if command == SET_MODE_MESSAGE else mav_cmd_name(command)
            self._foreign.append((t_s, f"{name} from system {src[0]} component {src[1]} seen on the link"))

    def ack_seen(self, t_s: float, command: int, result: int, target: tuple[int, int]) -> None:
        """The vehicle's COMMAND_ACK addressed to ``target`` (target_system, target_component)."""
        if target[0] != 0 and target != self.own and command in MODE_COMMANDS and result in _ACCEPTED:
            self._foreign.append((t_s, f"the vehicle accepted {mav_cmd_name(command)} from system {target[0]} "
                                       f"component {target[1]}"))

    def rc_channels(self, t_s: float, channels_us: Sequence[int]) -> None:
        """RC_CHANNELS (raw values [us]; 0 and 65535 are unused channels)."""
        values = [int(v) for v in channels_us]
        if self._rc_stable is None or len(self._rc_stable) != len(values):
            self._rc_stable = values
            return
        for i, (old, new) in enumerate(zip(self._rc_stable, values, strict=True)):
            if new in (0, 65535) or old in (0, 65535):
                continue
            if abs(new - old) > self.rc_threshold_us:
                self._rc_moves.append((t_s, f"RC channel {i + 1} moved {old} -> {new} us"))
                self._rc_stable[i] = new

    def statustext(self, t_s: float, text: str) -> None:
        """A (joined) STATUSTEXT from the vehicle."""
        self._texts.append((t_s, text))

    def heartbeat(self, t_s: float, system_status: int) -> None:
        if system_status in _CRITICAL_STATES:
            self._status.append((t_s, system_status))

    # -- the verdict ---------------------------------------------------------------------------
    def attribute(self, t_s: float, mode_name: str, *, manual_mode: bool) -> Attribution:
        """Who switched the vehicle to ``mode_name`` at ``t_s`` (``manual_mode``: a pilot's mode)."""
        since = t_s - self.window_s
        switched = f"switched to {mode_name}"
        if foreign := [w for t, w in self._foreign if t >= since]:
            return Attribution("ground_station_takeover", "foreign_command", f"{foreign[-1]}; the vehicle {switched}")
        if moves := [w for t, w in self._rc_moves if t >= since]:
            return Attribution("pilot_takeover", "rc_input", f"{'; '.join(moves[-3:])}; the pilot {switched}")
        texts = [text for t, text in self._texts if t >= since]
        if said := next((s for s in reversed(texts) if _pilot_text(s)), None):
            return Attribution("pilot_takeover", "pilot_report", f"the autopilot said {said!r}; {switched}")
        gap = self._longest_gap(since, t_s)
        if gap is not None:
            length, where = gap
            what = ("no setpoint left the GCS" if where == "setpoint"
                    else "nothing arrived from the vehicle (a link outage: no setpoint reached it either)")
            failsafe = next((s for s in reversed(texts) if _failsafe_text(s)), None)
            quote = f" (it said {failsafe!r})" if failsafe is not None else ""
            return Attribution("autopilot_failsafe", "offboard_loss",
                               f"{what} for {length:.1f} s > COM_OF_LOSS_T {self.offboard_loss_s:g} s; "
                               f"PX4's offboard-loss failsafe {switched}{quote}")
        if failsafe := next((s for s in reversed(texts) if _failsafe_text(s)), None):
            return Attribution("autopilot_failsafe", "failsafe_report", f"the autopilot said {failsafe!r}; {switched}")
        if status := [s for t, s in self._status if t >= since]:
            return Attribution("autopilot_failsafe", "failsafe_report",
                               f"HEARTBEAT system_status {_CRITICAL_STATES[status[-1]]}; the autopilot {switched}")
        nothing = "no foreign command, RC input, link gap or autopilot message seen"
        if manual_mode:
            return Attribution("pilot_takeover", "mode_only", f"the vehicle {switched} (a pilot's mode; {nothing})")
        return Attribution("autopilot_failsafe", "mode_only", f"the vehicle {switched} ({nothing})")

    # -- internals -----------------------------------------------------------------------------
    def _gap(self, last: float | None, t_s: float, where: str) -> None:
        if last is not None and t_s - last > self.offboard_loss_s:
            self._gaps.append((t_s, t_s - last, where))

    def _longest_gap(self, since: float, t_s: float) -> tuple[float, str] | None:
        gaps = [(length, where) for end, length, where in self._gaps if end >= since]
        for last, where in ((self._last_setpoint, "setpoint"), (self._last_rx, "vehicle")):
            if last is not None and t_s - last > self.offboard_loss_s:  # still silent at the change
                gaps.append((t_s - last, where))
        return max(gaps, default=None)


def _failsafe_text(text: str) -> bool:
    low = text.lower()
    return "failsafe" in low or ("offboard" in low and "lost" in low)


def _pilot_text(text: str) -> bool:
    low = text.lower()
    return "pilot took over" in low or "rc override" in low
