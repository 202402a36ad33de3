"""The simulator's MAVLink face: what a PX4 autopilot says and answers on its onboard link (sans-IO).

Theory of operation
-------------------
:class:`Autopilot` sits between decoded MAVLink messages and the :class:`~hil_sim.physics.simulation.Simulation`.
It never touches sockets or clocks: the server calls

* :meth:`Autopilot.handle(msg)` for every decoded inbound message (at the present vehicle time
  ``sim.t_s``): commands (COMMAND_LONG / COMMAND_INT -> COMMAND_ACK, as PX4's Commander and
  MavlinkReceiver answer them), offboard setpoints, parameters, gripper commands, PING/TIMESYNC;
* :meth:`Autopilot.tick()` after physics steps: runs the commander, hands its setpoint to the flight
  stack, finishes gripper actions, and queues every telemetry stream that is due at its PX4 onboard
  rate (shared/reference/px4-mavlink-facts.md §1.5);
* :meth:`Autopilot.drain()` to take the queued outbound messages (the server encodes them per link).

Identity: system 1, component 1, MAV_AUTOPILOT_PX4, MAV_TYPE_HEXAROTOR, PX4 custom modes. Messages
addressed to another system (or a component other than 0/1) are ignored and counted. Every time
field carries vehicle time (``time_boot_ms``/``time_usec`` since simulator start). World ENU and body
FLU meet NED/FRD only in the autopilot's modules, through ``aerocommon.frames``: inbound setpoints in
``hil_sim.px4.setpoint_decoding``, outbound telemetry in ``hil_sim.px4.streams``.

Gripper commands (MAV_CMD_DO_GRIPPER as PX4's payload_deliverer, UG_GRIPPER_COMMAND) are answered
by ``hil_sim.px4.gripper_commands``; the telemetry builders and their schedule are
``hil_sim.px4.streams``.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from aerocommon.px4 import Px4Mode
from hil_sim.px4.commander import FORCE_MAGIC, Commander, CommanderInput
from hil_sim.px4.failsafe import FAILSAFE_PARAMS, Failsafes
from hil_sim.px4.gripper_commands import GripperCommands
from hil_sim.px4.params import PARAM_SPECS
from hil_sim.px4.realism_layer import AutopilotRealism
from hil_sim.px4.setpoint_decoding import SetpointRejected, convert_attitude_target, convert_position_target
from hil_sim.px4.streams import StreamBuilder, VehicleSnapshot, snapshot_of
from hil_sim.px4.timesync import timesync_answer
from mavlink_dialect import jamming_gripper as mav

__all__ = ["Autopilot", "AutopilotConfig", "AutopilotStats"]


class AutopilotConfig(BaseModel):
    """The autopilot emulation's settings (identity, geodetic origin, parameter overrides)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    system_id: int = Field(1, ge=1, le=250, description="MAVLink system id (MAV_SYS_ID); default 1")
    origin_lat_deg: float = Field(49.6266, ge=-90.0, le=90.0, description="latitude of the ENU origin [deg]; default Luxembourg")
    origin_lon_deg: float = Field(6.1590, ge=-180.0, le=180.0, description="longitude of the ENU origin [deg]; default Luxembourg")
    origin_alt_m: float = Field(300.0, description="altitude AMSL of the ENU origin [m]; default 300")
    params: dict[str, float] = Field(default_factory=dict, description="PX4 parameter overrides; default none")
    stream_rates_hz: dict[str, float] = Field(
        default_factory=dict, description="per-message rate overrides, e.g. {'ATTITUDE': 50}; default PX4 onboard"
    )
    battery_capacity_s: float = Field(1200.0, gt=0.0, description="armed time from 100 % to 0 % battery [s]; default 1200")

    @model_validator(mode="after")
    def _check_params(self) -> AutopilotConfig:
        known = {s.name for s in PARAM_SPECS}
        unknown = sorted(set(self.params) - known)
        if unknown:
            msg = f"autopilot.params: unknown parameter(s) {unknown} (honoured: {sorted(known)})"
            raise ValueError(msg)
        return self


@dataclass(slots=True)
class AutopilotStats:
    """Counters for what the autopilot ignored or refused (the reasons go out as STATUSTEXT)."""

    foreign_target: int = 0
    unsupported_commands: int = 0
    rejected_setpoints: int = 0
    handled: int = 0


_SEV_CRITICAL, _SEV_WARNING, _SEV_INFO = mav.MAV_SEVERITY_CRITICAL, mav.MAV_SEVERITY_WARNING, mav.MAV_SEVERITY_INFO


class Autopilot:
    """PX4-like MAVLink face over a Simulation (see module docstring).

    Args:
        sim: the simulation (``t_s``, ``truth()``, ``flight``, gripper hooks).
        config: identity, geodetic origin, parameter overrides.
        unix_epoch_s: UNIX time that vehicle time 0 corresponds to (SYSTEM_TIME); fixed for
            deterministic runs.
    """

    def __init__(self, sim: Any, config: AutopilotConfig | None = None, unix_epoch_s: float = 1.7e9) -> None:
        self.sim = sim
        self.config = config or AutopilotConfig()
        self.mav = mav.MAVLink(None, srcSystem=self.config.system_id, srcComponent=1)
        self._snap: VehicleSnapshot = snapshot_of(sim)
        self.commander = Commander(home_m=self._snap.position_m)  # home at boot; re-set at arming
        self.realism = AutopilotRealism(sim, self._snap, seed=int(getattr(sim, "seed", 0)))
        pilot = self.realism.cfg.pilot
        self.failsafes = Failsafes(self.commander, pilot) if pilot.enabled else None
        # Without the pilot/failsafe model (ideal) its parameters are not offered, as before issue 12.
        self.param_specs = PARAM_SPECS if self.failsafes is not None else tuple(
            s for s in PARAM_SPECS if s.name not in FAILSAFE_PARAMS)
        self._truth_snap = self._snap
        self._snap = self.realism.estimate(self._snap)
        hover = getattr(sim.flight, "hover_thrust", None)
        if hover is not None:
            self.commander.params["MPC_THR_HOVER"] = round(float(hover), 4)
        unknown = sorted(set(self.realism.cfg.params) - {s.name for s in self.param_specs})
        if unknown:
            msg = f"sim.realism.params: unknown parameter(s) {unknown} (honoured: {[s.name for s in self.param_specs]})"
            raise ValueError(msg)
        for name, value in {**self.realism.cfg.params, **self.config.params}.items():
            self._set_param_checked(name, value)  # the vehicle's parameter file, then explicit overrides
        self.stats = AutopilotStats()
        self._out: list[Any] = []
        self._text_last: dict[str, float] = {}
        self._text_id = 0
        self.gripper_commands = GripperCommands(self)
        self.streams = StreamBuilder(self, self.config.stream_rates_hz)
        self._unix_epoch_s = unix_epoch_s
        self.armed_time_s = 0.0
        self._t_prev_tick = self.t_s

    # ---- helpers ----------------------------------------------------------------------------

    @property
    def t_s(self) -> float:
        return float(self.sim.t_s)

    @property
    def snapshot(self) -> VehicleSnapshot:
        """What the autopilot's estimator believes (= truth on the ``ideal`` preset), world ENU."""
        return self._snap

    @property
    def truth_snapshot(self) -> VehicleSnapshot:
        """The simulator's truth at the last tick (commander and flight stack fly on it)."""
        return self._truth_snap

    def send(self, msg: Any) -> None:
        """Queue an outbound message."""
        self._out.append(msg)

    def drain(self) -> list[Any]:
        """Take every queued outbound message (oldest first)."""
        out, self._out = self._out, []
        return out

    def statustext(self, text: str, severity: int = _SEV_CRITICAL) -> None:
        """Send a STATUSTEXT, at most once per vehicle second for the same text (PX4 rate-limits too)."""
        last = self._text_last.get(text)
        if last is not None and self.t_s - last < 1.0:
            return
        self._text_last[text] = self.t_s
        raw = text.encode()
        if len(raw) <= 50:
            self.send(self.mav.statustext_encode(severity, raw))
            return
        # MAVLink 2 chunked STATUSTEXT: same id, chunk_seq 0.., the last chunk shorter than 50 bytes.
        self._text_id = self._text_id % 65535 + 1
        chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)]
        if len(chunks[-1]) == 50:
            chunks.append(b"")
        for seq, chunk in enumerate(chunks):
            self.send(self.mav.statustext_encode(severity, chunk, self._text_id, seq))

    def ack(self, command: int, result: int, src: tuple[int, int], progress: int = 0) -> None:
        """Queue a COMMAND_ACK for ``command`` to the sender ``src`` (system, component)."""
        self.send(self.mav.command_ack_encode(command, result, progress, 0, src[0], src[1]))

    # ---- inbound ----------------------------------------------------------------------------

    def handle(self, msg: Any) -> None:
        """Process one decoded inbound message at the present vehicle time."""
        tgt_sys = getattr(msg, "target_system", 0)
        tgt_comp = getattr(msg, "target_component", 0)
        if tgt_sys not in (0, self.config.system_id) or tgt_comp not in (0, 1):
            self.stats.foreign_target += 1
            return
        self.stats.handled += 1
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        fs = self.failsafes
        if fs is not None and kind == "HEARTBEAT" and src[0] != self.config.system_id:
            fs.gcs_heartbeat(self.t_s)  # the data link is alive (COM_DL_LOSS_T)
        elif fs is not None and kind == "MANUAL_CONTROL":  # a joystick is manual control as PX4 sees it
            z = (float(msg.z) - 500.0) / 500.0  # QGC: throttle 0..1000, 500 = centred in POSCTL
            fs.manual_control(self.t_s, (float(msg.x) / 1000.0, float(msg.y) / 1000.0, z, float(msg.r) / 1000.0))
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(msg, src)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._setpoint(lambda: convert_position_target(msg, self._snap.yaw_enu_rad))
        elif kind == "SET_ATTITUDE_TARGET":
            self._setpoint(lambda: convert_attitude_target(msg))
        elif kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            self._param(msg)
        elif kind == "UG_GRIPPER_COMMAND":
            self.gripper_commands.ug_command(int(msg.action))
        elif kind == "PING" and tgt_sys == 0:
            self.send(self.mav.ping_encode(int(self.t_s * 1e6), msg.seq, src[0], src[1]))
        elif kind == "TIMESYNC" and (answer := timesync_answer(self.mav, self.t_s, msg)) is not None:
            self.send(answer)

    def _setpoint(self, convert: Any) -> None:
        try:
            sp = convert()
        except SetpointRejected as exc:
            self.stats.rejected_setpoints += 1
            self.statustext(str(exc))
            return
        sp = self.realism.world_setpoint(sp)
        self.commander.offboard_setpoint(self.t_s, sp)
        if self.commander.mode is Px4Mode.OFFBOARD and self.commander.armed:
            self.sim.flight.set_setpoint(sp)  # at once, not at the next tick (PX4 publishes it right away)

    def _command(self, msg: Any, src: tuple[int, int]) -> None:
        cmd = int(msg.command)
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        if msg.get_type() == "COMMAND_INT":
            p += [float(msg.x), float(msg.y), float(msg.z)]
        else:
            p += [msg.param5, msg.param6, msg.param7]
        t = self.t_s
        c = self.commander
        if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            if not math.isfinite(p[0]) or round(p[0]) not in (0, 1):
                self.ack(cmd, mav.MAV_RESULT_DENIED, src)
                self.statustext(f"ARM_DISARM: param1 must be 0 or 1 (got {p[0]})")
                return
            force = math.isfinite(p[1]) and round(p[1]) == FORCE_MAGIC
            out = c.arm(t, force) if round(p[0]) == 1 else c.disarm(t, force)
            self._finish(cmd, out, src)
        elif cmd == mav.MAV_CMD_DO_SET_MODE:
            base = int(p[0]) if math.isfinite(p[0]) else 0
            main = int(p[1]) if math.isfinite(p[1]) else 0
            sub = int(p[2]) if math.isfinite(p[2]) else 0
            mode = Px4Mode.from_main_sub(main, sub) if base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED else None
            if mode is None:
                self.ack(cmd, mav.MAV_RESULT_TEMPORARILY_REJECTED, src)
                self.statustext(f"Mode change denied: base {base} main {main} sub {sub} unknown")
                return
            self._finish(cmd, c.set_mode(t, mode), src)
        elif cmd == mav.MAV_CMD_NAV_TAKEOFF:
            alt_rel = None
            if math.isfinite(p[6]):
                alt_rel = p[6] - self.config.origin_alt_m  # param7 is AMSL
            self._finish(cmd, c.takeoff(t, alt_rel), src)
        elif cmd == mav.MAV_CMD_NAV_LAND:
            self._finish(cmd, c.land(t), src)
        elif cmd == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._finish(cmd, c.rtl(t), src)
        elif cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = self.streams.set_interval(int(p[0]) if math.isfinite(p[0]) else -1, p[1])
            self.ack(cmd, mav.MAV_RESULT_ACCEPTED if ok else mav.MAV_RESULT_UNSUPPORTED, src)
        elif cmd in (mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            msg_id = mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION if cmd != mav.MAV_CMD_REQUEST_MESSAGE else (
                int(p[0]) if math.isfinite(p[0]) else -1)
            built = self.streams.build(msg_id)
            self.ack(cmd, mav.MAV_RESULT_ACCEPTED if built is not None else mav.MAV_RESULT_UNSUPPORTED, src)
            if built is not None:
                self.send(built)
        elif cmd == mav.MAV_CMD_DO_GRIPPER:
            self.gripper_commands.do_gripper(p, src)
        else:
            self.stats.unsupported_commands += 1
            self.ack(cmd, mav.MAV_RESULT_UNSUPPORTED, src)
            self.statustext(f"Command {cmd} unsupported", _SEV_WARNING)

    def _finish(self, cmd: int, outcome: Any, src: tuple[int, int]) -> None:
        self.ack(cmd, outcome.result, src)
        if outcome.reason:
            self.statustext(outcome.reason)
        self._sync_flight()

    # ---- parameters -------------------------------------------------------------------------

    def _set_param_checked(self, name: str, value: float) -> float:
        if name == "MPC_THR_HOVER":
            v = self.commander.set_param(name, value)
            if hasattr(self.sim.flight, "hover_thrust"):
                self.sim.flight.hover_thrust = v
            return v
        return self.commander.set_param(name, value)

    def param_value_msg(self, index: int) -> Any:
        spec = self.param_specs[index]
        v = self.commander.params[spec.name]
        if spec.kind == "i":  # PX4 encodes integers bytewise in the float's bits
            wire = struct.unpack("<f", struct.pack("<i", int(v)))[0]
            ptype = mav.MAV_PARAM_TYPE_INT32
        else:
            wire, ptype = v, mav.MAV_PARAM_TYPE_REAL32
        return self.mav.param_value_encode(spec.name.encode(), wire, ptype, len(self.param_specs), index)

    def _param(self, msg: Any) -> None:
        names = [s.name for s in self.param_specs]
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            for i in range(len(self.param_specs)):
                self.send(self.param_value_msg(i))
            return
        pid = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
        pid = pid.rstrip("\x00")
        if kind == "PARAM_REQUEST_READ":
            idx = int(msg.param_index)
            if idx < 0:
                idx = names.index(pid) if pid in names else -1
            if 0 <= idx < len(names):
                self.send(self.param_value_msg(idx))
            else:
                self.statustext(f"Param {pid!r} (index {msg.param_index}) unknown", _SEV_WARNING)
            return
        if pid not in names:
            self.statustext(f"Param {pid!r} unknown", _SEV_WARNING)
            return
        spec = self.param_specs[names.index(pid)]
        value = float(msg.param_value)
        if spec.kind == "i" and msg.param_type != mav.MAV_PARAM_TYPE_REAL32:
            value = float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
        try:
            self._set_param_checked(pid, value)
        except ValueError as exc:
            self.statustext(f"Param set refused: {exc}")
        self.send(self.param_value_msg(names.index(pid)))

    # ---- the tick ---------------------------------------------------------------------------

    def tick(self) -> None:
        """Run the commander on fresh state, drive the flight stack and queue due telemetry."""
        self._truth_snap = snap = snapshot_of(self.sim)
        self._snap = self.realism.estimate(snap)
        hover = self.realism.tick(snap, self.commander.armed)
        if hover is not None:
            self.commander.params["MPC_THR_HOVER"] = hover  # PX4's HTE output, not the truth
        if self.commander.armed:
            self.armed_time_s += max(0.0, self.t_s - self._t_prev_tick)
        self._t_prev_tick = self.t_s
        state = CommanderInput(snap.position_m, snap.velocity_m_s, snap.yaw_enu_rad, snap.tilt_rad, snap.landed)
        was_mode = self.commander.mode
        if self.failsafes is not None:
            self.failsafes.update(self.t_s, max(0.0, 1.0 - self.armed_time_s / self.config.battery_capacity_s))
        sp = self.commander.update(self.t_s, state)
        speed = math.sqrt(sum(v * v for v in snap.velocity_m_s))
        if self.failsafes is not None and (stick := self.failsafes.stick_setpoint(snap.yaw_enu_rad, speed)) is not None:
            sp = stick  # the pilot flies (POSCTL/ALTCTL sticks)
        for text in self.commander.pop_events():
            self.statustext(text, _SEV_CRITICAL if "Failsafe" in text else _SEV_INFO)
        self._sync_flight()
        self.sim.flight.set_setpoint(sp)
        if self.commander.mode is not was_mode and self.commander.mode is Px4Mode.AUTO_LOITER:
            self.sim.flight.reset_yaw_setpoint(snap.yaw_enu_rad)
        self.gripper_commands.tick()
        self.streams.tick(self.t_s)

    def _sync_flight(self) -> None:
        fl = self.sim.flight
        if self.commander.armed and not fl.armed:
            fl.arm()
        elif not self.commander.armed and fl.armed:
            fl.disarm()

    # ---- for the stream builders ------------------------------------------------------------

    @property
    def last_gripper_action(self) -> int:
        return self.gripper_commands.last_action

    @property
    def unix_epoch_s(self) -> float:
        return self._unix_epoch_s
