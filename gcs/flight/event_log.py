"""The per-flight event log (``events.jsonl`` beside signals.csv) and the link watch that fills it.

One JSON object per line, in the order things happened: ``{"t_s": <the flight's clock>, "wall_s": <UNIX>,
"kind": ..., ...}``. Kinds:

* ``phase`` (``name``): the planner entered a phase (written by the flight);
* ``command`` (``command``, ``result``, ``reason``): our COMMAND_LONG and the vehicle's ack to it; a
  denied command's ``reason`` is the autopilot's STATUSTEXT that came with the denial, if any;
* ``mode`` (``mode``, ``previous``, ``by``, ``cause``, ``reason``): the autopilot's mode changed; ``by`` is
  ``gcs`` for a mode we commanded, else the attribution (gcs.planner.attribution) of who did it;
* ``statustext`` (``severity``, ``text``, ``system_id``, ``component_id``, ``complete``): the autopilot's words;
* ``foreign`` (``what``): a command from another ground station seen on the link, or an ack to one;
* ``abort`` and anything else the flight writes with :meth:`EventLog.write`.

:class:`LinkWatch` listens on a MavConnection (STATUSTEXT, COMMAND_ACK, HEARTBEAT, RC_CHANNELS,
COMMAND_LONG/INT and SET_MODE from others) and on what we send (setpoints, commands): it prints each
STATUSTEXT on the console, logs the events above and feeds the takeover evidence. :attr:`EventLog.listeners`
get each record as it is written (the live view's feed: gcs.view.live).
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from aerocommon.px4 import Px4Mode, decode_px4_mode, mav_cmd_name, mav_result_name
from gcs.link.connection import MavConnection
from gcs.link.forward import Forwarder
from gcs.link.statustext import StatusText, StatustextAssembler
from gcs.planner.attribution import SET_MODE_MESSAGE, Attribution, TakeoverEvidence
from mavlink_dialect.codec import MAVLinkMessage, dialect

__all__ = ["EVENT_LOG_NAME", "EventLog", "FlightEvents", "LinkWatch"]

EVENT_LOG_NAME = "events.jsonl"
_SETPOINTS = ("SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_GLOBAL_INT")
_FOREIGN_TYPES = ("COMMAND_LONG", "COMMAND_INT", "SET_MODE")
_REASON_WAIT_S = 0.5  # how long a denial's STATUSTEXT may trail or lead its ack
_COMMAND_MODES = {
    dialect.MAV_CMD_NAV_TAKEOFF: frozenset({Px4Mode.AUTO_TAKEOFF, Px4Mode.AUTO_LOITER}),
    dialect.MAV_CMD_NAV_LAND: frozenset({Px4Mode.AUTO_LAND}),
    dialect.MAV_CMD_NAV_RETURN_TO_LAUNCH: frozenset({Px4Mode.AUTO_RTL, Px4Mode.AUTO_LAND}),
    dialect.MAV_CMD_NAV_LOITER_UNLIM: frozenset({Px4Mode.AUTO_LOITER}),
}
_PILOT_MODES = frozenset({Px4Mode.MANUAL, Px4Mode.ALTCTL, Px4Mode.POSCTL, Px4Mode.ACRO, Px4Mode.STABILIZED})


class EventLog:
    """Appends events to a JSON-lines file, flushed per line (a crash keeps what happened before it).

    ``listeners`` are called with each record after it is written (O(1) each: the live view's feed).
    """

    def __init__(self, path: Path | None, clock: Callable[[], float]) -> None:
        self.path = path
        self._clock = clock
        self._f: IO[str] | None = path.open("a", encoding="utf-8") if path is not None else None
        self.count = 0
        self.listeners: list[Callable[[dict[str, Any]], None]] = []

    def write(self, kind: str, **fields: Any) -> dict[str, Any]:  # noqa: ANN401 - JSON rows
        row: dict[str, Any] = {"t_s": round(self._clock(), 4), "wall_s": round(time.time(), 3), "kind": kind, **fields}
        if self._f is not None:
            self._f.write(json.dumps(row, default=str) + "\n")
            self._f.flush()
        self.count += 1
        for listener in self.listeners:
            listener(row)
        return row

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None


class LinkWatch:
    """Watches one vehicle on a connection: the autopilot's words, acks, mode changes, foreign commands.

    Args:
        conn: the connection (our identity is its codec's ids).
        log: where events go.
        vehicle: (system, component) of the autopilot.
        clock: the flight's clock [s] (the time base of evidence and events).
        console: where STATUSTEXT is printed (None: not printed).
        offboard_loss_s: the vehicle's COM_OF_LOSS_T [s].
    """

    def __init__(self, conn: MavConnection, log: EventLog, *, vehicle: tuple[int, int] = (1, 1),
                 clock: Callable[[], float], console: IO[str] | None = sys.stderr,
                 offboard_loss_s: float = 1.0) -> None:
        self.conn, self.log, self.vehicle, self.clock, self.console = conn, log, vehicle, clock, console
        self.own = (conn.codec.system_id, conn.codec.component_id)
        self.evidence = TakeoverEvidence(*self.own, offboard_loss_s=offboard_loss_s)
        self.texts: deque[StatusText] = deque(maxlen=64)
        self.mode: Px4Mode | None = None
        self.commanded: frozenset[Px4Mode] = frozenset()  # where our last command leads (a change there is ours)
        self._asm = StatustextAssembler()
        self._removers: list[Callable[[], None]] = []
        self._denied: tuple[float, dict[str, Any]] | None = None  # a denial waiting for its STATUSTEXT

    def attach(self) -> LinkWatch:
        add = self.conn.add_listener
        self._removers = [add(self._on_vehicle_message), add(self.on_foreign, _FOREIGN_TYPES)]
        self.conn.outbox.observers.append(self._on_sent)
        return self

    def detach(self) -> None:
        for remove in self._removers:
            remove()
        self._removers = []
        if self._on_sent in self.conn.outbox.observers:
            self.conn.outbox.observers.remove(self._on_sent)
        for text in self._asm.expire(float("inf")):
            self._text(text)
        self._flush_denial(None)

    def denial_reason(self, since_s: float) -> str | None:
        """The autopilot's latest WARNING-or-worse text since ``since_s`` (why a command was denied)."""
        return next((s.text for s in reversed(self.texts)
                     if s.t_s >= since_s and s.severity <= dialect.MAV_SEVERITY_WARNING), None)

    def attribute(self, mode: Px4Mode) -> Attribution:
        """Who switched the vehicle to ``mode`` (now), from the evidence so far."""
        return self.evidence.attribute(self.clock(), mode.name, manual_mode=mode in _PILOT_MODES)

    # -- listeners ------------------------------------------------------------------------------
    def _on_vehicle_message(self, msg: MAVLinkMessage) -> None:
        if (msg.get_srcSystem(), msg.get_srcComponent()) != self.vehicle:
            return
        t = self.clock()
        self.evidence.received(t)
        if self._denied is not None and t - self._denied[0] > _REASON_WAIT_S:
            self._flush_denial(None)
        if isinstance(msg, dialect.MAVLink_statustext_message):
            for text in self._asm.feed(t, msg):
                self._text(text)
        elif isinstance(msg, dialect.MAVLink_command_ack_message):
            self._ack(t, msg)
        elif isinstance(msg, dialect.MAVLink_heartbeat_message):
            self.evidence.heartbeat(t, int(msg.system_status))
            self._heartbeat(decode_px4_mode(int(msg.custom_mode)),
                            armed=bool(int(msg.base_mode) & dialect.MAV_MODE_FLAG_SAFETY_ARMED))
        elif isinstance(msg, dialect.MAVLink_rc_channels_message):
            count = min(int(msg.chancount), 18)
            self.evidence.rc_channels(t, [int(getattr(msg, f"chan{i}_raw")) for i in range(1, 1 + count)])

    def on_foreign(self, msg: MAVLinkMessage) -> None:
        """A command to the vehicle from another station (seen on the link, or relayed by `--forward`)."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if (msg.get_type() not in _FOREIGN_TYPES or src == self.own or src[0] == self.vehicle[0]
                or getattr(msg, "target_system", 0) not in (0, self.vehicle[0])):
            return
        command = SET_MODE_MESSAGE if msg.get_type() == "SET_MODE" else int(getattr(msg, "command", -2))
        self.evidence.command_seen(self.clock(), src, command)
        name = "SET_MODE" if command == SET_MODE_MESSAGE else mav_cmd_name(command)
        self.log.write("foreign", what=f"{name} from system {src[0]} component {src[1]}")

    def _on_sent(self, msg: MAVLinkMessage) -> None:
        kind = msg.get_type()
        if kind in _SETPOINTS:
            self.evidence.setpoint_sent(self.clock())
        elif isinstance(msg, dialect.MAVLink_command_long_message):
            self._expect(msg)

    def _expect(self, msg: dialect.MAVLink_command_long_message) -> None:
        """The modes our command leads to (a change to one of them is ours, not a takeover)."""
        command = int(msg.command)
        if command == dialect.MAV_CMD_DO_SET_MODE:
            mode = Px4Mode.from_main_sub(int(msg.param2), int(msg.param3))
            self.commanded = frozenset({mode}) if mode is not None else self.commanded
        elif command in _COMMAND_MODES:
            self.commanded = _COMMAND_MODES[command]

    # -- events ---------------------------------------------------------------------------------
    def _text(self, text: StatusText) -> None:
        self.texts.append(text)
        self.evidence.statustext(text.t_s, text.text)
        self.log.write("statustext", severity=text.severity_name, text=text.text, system_id=text.system_id,
                       component_id=text.component_id, complete=text.complete)
        if self.console is not None:
            print(f"autopilot: {text}", file=self.console, flush=True)
        if self._denied is not None and text.severity <= dialect.MAV_SEVERITY_WARNING:
            self._flush_denial(text.text)

    def _ack(self, t: float, msg: dialect.MAVLink_command_ack_message) -> None:
        target = (int(msg.target_system), int(msg.target_component))
        command, result = int(msg.command), int(msg.result)
        if target[0] in (0, self.own[0]) and target[1] in (0, self.own[1]):
            if result == dialect.MAV_RESULT_IN_PROGRESS:
                return
            self._flush_denial(None)
            row: dict[str, Any] = {"command": mav_cmd_name(command), "result": mav_result_name(result), "reason": None}
            if result == dialect.MAV_RESULT_ACCEPTED:
                self.log.write("command", **row)
            elif (reason := self.denial_reason(t - _REASON_WAIT_S)) is not None:
                self.log.write("command", **{**row, "reason": reason})
            else:
                self._denied = (t, row)  # PX4 may say why just after the ack
            return
        self.evidence.ack_seen(t, command, result, target)
        self.log.write("foreign", what=f"ack {mav_result_name(result)} of {mav_cmd_name(command)} "
                                       f"to system {target[0]} component {target[1]}")

    def _flush_denial(self, reason: str | None) -> None:
        if self._denied is not None:
            row, self._denied = self._denied[1], None
            self.log.write("command", **{**row, "reason": reason})

    def _heartbeat(self, mode: Px4Mode | None, *, armed: bool = True) -> None:
        if mode is None or mode == self.mode:
            return
        previous, self.mode = self.mode, mode
        if previous is None or mode in self.commanded:
            self.log.write("mode", mode=mode.name, previous=previous and previous.name, by="gcs" if previous else None)
            return
        if not armed:  # disarmed (e.g. PX4's AUTO_LAND -> AUTO_LOITER after auto-disarm): nobody took anything
            self.log.write("mode", mode=mode.name, previous=previous.name, by="autopilot", cause="disarmed",
                           reason="the autopilot changed mode while disarmed")
            return
        a = self.attribute(mode)
        self.log.write("mode", mode=mode.name, previous=previous.name, by=a.kind, cause=a.cause, reason=a.reason)


class FlightEvents:
    """One flight's event log, its link watch and the optional `--forward` relay (gcs.flight.flight's part)."""

    def __init__(self, log_dir: Path, clock: Callable[[], float]) -> None:
        self.log = EventLog(log_dir / EVENT_LOG_NAME, clock)
        self.clock = clock
        self.watch: LinkWatch | None = None
        self.forward: Forwarder | None = None
        self._phase: str | None = None

    async def attach(self, conn: MavConnection, target: tuple[int, int] = (1, 1), *, forward: str | None = None,
                     console: IO[str] | None = sys.stderr) -> LinkWatch:
        """Watch ``conn`` for the vehicle ``target``; relay to ``forward`` (raises TransportError)."""
        self.watch = LinkWatch(conn, self.log, vehicle=target, clock=self.clock, console=console).attach()
        if forward is not None:
            self.forward = await Forwarder.open(conn, forward, observer=self.watch.on_foreign)
            self.log.write("forward", url=forward)
        return self.watch

    def vehicle_known(self, target: tuple[int, int], offboard_loss_s: float | None) -> None:
        """Preflight found the autopilot (and maybe its COM_OF_LOSS_T)."""
        if self.watch is not None:
            self.watch.vehicle = target
            if offboard_loss_s is not None and math.isfinite(offboard_loss_s) and offboard_loss_s > 0:
                self.watch.evidence.offboard_loss_s = offboard_loss_s

    def attribute(self, mode_name: str, manual_mode: bool) -> Attribution | None:
        """Who switched the vehicle to ``mode_name`` now (the runner's takeover watch asks)."""
        if self.watch is None:
            return None
        return self.watch.evidence.attribute(self.clock(), mode_name, manual_mode=manual_mode)

    def phase(self, name: str) -> None:
        if name != self._phase:
            self._phase = name
            self.log.write("phase", name=name)

    async def aclose(self, abort_kind: str | None = None, reason: str | None = None) -> None:
        if self.forward is not None:
            await self.forward.aclose()
        if self.watch is not None:
            self.watch.detach()
        if abort_kind is not None:
            self.log.write("abort", abort_kind=abort_kind, reason=reason)
        self.log.close()
