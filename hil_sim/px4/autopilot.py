"""The simulator's MAVLink face: what a PX4 autopilot says and answers on its onboard link (sans-IO).

Theory of operation
-------------------
:class:`Autopilot` sits between decoded MAVLink messages and the simulated vehicle
(:func:`hil_sim.px4.vehicle.px4_simulation`: the physics flown by PX4's flight stack). It never touches
sockets or clocks: the server calls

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

Its helpers get the parts they need and an :class:`~hil_sim.px4.outbox.Outbox`, never the autopilot:
gripper commands (MAV_CMD_DO_GRIPPER as PX4's payload_deliverer, UG_GRIPPER_COMMAND) are
``hil_sim.px4.gripper_commands``, the parameter protocol ``hil_sim.px4.param_protocol``, the telemetry
builders and their schedule ``hil_sim.px4.streams``, the estimate/thrust/gripper realism
``hil_sim.px4.realism_layer``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from aerocommon.px4 import Px4Mode
from hil_sim.px4.autopilot_config import AutopilotConfig
from hil_sim.px4.commander import FORCE_MAGIC, Commander, CommanderInput, CommandOutcome
from hil_sim.px4.failsafe import FAILSAFE_PARAMS, Failsafes
from hil_sim.px4.gripper_commands import GripperCommands
from hil_sim.px4.gripper_component import SimGripperComponent
from hil_sim.px4.outbox import SEV_CRITICAL, SEV_INFO, SEV_WARNING, MessageQueue, Outgoing
from hil_sim.px4.param_protocol import ParamProtocol
from hil_sim.px4.params import PARAM_SPECS, ParamSpec
from hil_sim.px4.realism_layer import AutopilotRealism
from hil_sim.px4.setpoint_decoding import SetpointRejected, convert_attitude_target, convert_position_target
from hil_sim.px4.setpoints import Setpoint
from hil_sim.px4.snapshot import AutopilotState, VehicleSnapshot, snapshot_of
from hil_sim.px4.streams import StreamBuilder, TelemetrySources
from hil_sim.px4.timesync import timesync_answer
from hil_sim.px4.vehicle import Px4Simulation
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MAVLinkMessage

__all__ = ["Autopilot", "AutopilotConfig", "AutopilotStats"]

_Command = mav.MAVLink_command_long_message | mav.MAVLink_command_int_message
_PARAM_MESSAGES = (mav.MAVLink_param_request_list_message, mav.MAVLink_param_request_read_message,
                   mav.MAVLink_param_set_message)


@dataclass(slots=True)
class AutopilotStats:
    """Counters for what the autopilot ignored or refused (the reasons go out as STATUSTEXT)."""

    foreign_target: int = 0
    unsupported_commands: int = 0
    rejected_setpoints: int = 0
    handled: int = 0


class Autopilot:
    """PX4-like MAVLink face over a simulated vehicle (see module docstring).

    Args:
        sim: the simulation flown by PX4's flight stack (``t_s``, ``truth()``, ``flight``, gripper, load cell).
        config: identity, geodetic origin, parameter overrides.
        unix_epoch_s: UNIX time that vehicle time 0 corresponds to (SYSTEM_TIME); fixed for
            deterministic runs.
    """

    def __init__(self, sim: Px4Simulation, config: AutopilotConfig | None = None, unix_epoch_s: float = 1.7e9) -> None:
        self.sim = sim
        self.config = config or AutopilotConfig()
        self.mav = mav.MAVLink(None, srcSystem=self.config.system_id, srcComponent=1)
        self._outbox = MessageQueue(self.mav, lambda: self.t_s)
        boot = snapshot_of(sim)
        self.commander = Commander(home_m=boot.position_m)  # home at boot; re-set at arming
        self.realism = AutopilotRealism(sim, boot, seed=sim.seed)
        pilot = self.realism.cfg.pilot
        self.failsafes = Failsafes(self.commander, pilot) if pilot.enabled else None
        # Without the pilot/failsafe model (ideal) its parameters are not offered, as before issue 12.
        specs: tuple[ParamSpec, ...] = PARAM_SPECS if self.failsafes is not None else tuple(
            s for s in PARAM_SPECS if s.name not in FAILSAFE_PARAMS)
        self.state = AutopilotState(estimate=self.realism.estimate(boot), truth=boot)
        self.commander.params["MPC_THR_HOVER"] = round(float(sim.flight.hover_thrust), 4)  # the parameter file
        self.commander.params["THR_MDL_FAC"] = float(sim.flight.thr_mdl_fac)
        self.commander.params.update(sim.flight.limit_values())
        self.params = ParamProtocol(self._outbox, self.mav, self.commander, specs, sim.flight)
        unknown = sorted(set(self.realism.cfg.params) - {s.name for s in specs})
        if unknown:
            msg = f"sim.realism.params: unknown parameter(s) {unknown} (honoured: {[s.name for s in specs]})"
            raise ValueError(msg)
        for name, value in {**self.realism.cfg.params, **self.config.params}.items():
            self.params.set_checked(name, value)  # the vehicle's parameter file, then explicit overrides
        self.stats = AutopilotStats()
        self.gripper_commands = GripperCommands(self._outbox, sim.gripper, sim.tare, self.commander.params,
                                                lambda: self.t_s)
        sources = TelemetrySources(self.mav, self.config, self.commander, self.realism, self.failsafes,
                                   self.gripper_commands, self.state, sim, unix_epoch_s)
        self.streams = StreamBuilder(sources, self._outbox, self.config.stream_rates_hz)
        self.gripper_component = SimGripperComponent(
            self.config.system_id, sim, self.realism, self.gripper_commands, self._outbox,
            lambda: self.t_s) if self.config.gripper == "component" else None
        self._t_prev_tick = self.t_s

    # ---- what the server and tests read -------------------------------------------------------

    @property
    def link_intervals_s(self) -> dict[int, float]:
        """Stream intervals for the links' rate limiters: the autopilot's streams and the gripper component's."""
        if self.gripper_component is None:
            return self.streams.interval_s
        return {**self.streams.interval_s, mav.MAVLINK_MSG_ID_UG_GRIPPER_STATUS: 1.0 / 100.0}

    @property
    def t_s(self) -> float:
        return self.sim.t_s

    @property
    def snapshot(self) -> VehicleSnapshot:
        """What the autopilot's estimator believes (= truth on the ``ideal`` preset), world ENU."""
        return self.state.estimate

    @property
    def truth_snapshot(self) -> VehicleSnapshot:
        """The simulator's truth at the last tick (for logs and tests; no PX4 module reads it)."""
        return self.state.truth

    @property
    def param_specs(self) -> tuple[ParamSpec, ...]:
        """The parameters offered on the wire (the failsafe ones only with ``sim.realism.pilot``)."""
        return self.params.specs

    @property
    def armed_time_s(self) -> float:
        return self.state.armed_time_s

    def drain(self) -> list[Outgoing]:
        """Take every queued outbound message (oldest first)."""
        return self._outbox.drain()

    def statustext(self, text: str, severity: int = SEV_CRITICAL) -> None:
        """Send a STATUSTEXT, at most once per vehicle second for the same text (PX4 rate-limits too)."""
        self._outbox.statustext(text, severity)

    # ---- inbound ----------------------------------------------------------------------------

    def handle(self, msg: MAVLinkMessage) -> None:
        """Process one decoded inbound message at the present vehicle time."""
        tgt_sys = int(getattr(msg, "target_system", 0))  # a field of addressed messages only
        tgt_comp = int(getattr(msg, "target_component", 0))
        comp = self.gripper_component
        if comp is not None and tgt_sys in (0, self.config.system_id) and comp.wants(msg, tgt_comp):
            comp.handle(msg)                   # the gripper's own component (a broadcast DO_GRIPPER: both act)
            if tgt_comp != 0 or isinstance(msg, mav.MAVLink_ug_gripper_command_message):
                return
        if tgt_sys not in (0, self.config.system_id) or tgt_comp not in (0, 1):
            self.stats.foreign_target += 1
            return
        self.stats.handled += 1
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        fs = self.failsafes
        if fs is not None and isinstance(msg, mav.MAVLink_heartbeat_message) and src[0] != self.config.system_id \
                and int(msg.type) == mav.MAV_TYPE_GCS:
            fs.gcs_heartbeat(self.t_s)  # the data link is alive (COM_DL_LOSS_T counts ground stations only)
        elif fs is not None and isinstance(msg, mav.MAVLink_manual_control_message):  # a joystick is manual control
            z = (float(msg.z) - 500.0) / 500.0  # QGC: throttle 0..1000, 500 = centred in POSCTL
            fs.manual_control(self.t_s, (float(msg.x) / 1000.0, float(msg.y) / 1000.0, z, float(msg.r) / 1000.0))
        if isinstance(msg, (mav.MAVLink_command_long_message, mav.MAVLink_command_int_message)):
            self._command(msg, src)
        elif isinstance(msg, mav.MAVLink_set_position_target_local_ned_message):
            self._setpoint(lambda: convert_position_target(msg, self.state.estimate.yaw_enu_rad))
        elif isinstance(msg, mav.MAVLink_set_attitude_target_message):
            self._setpoint(lambda: convert_attitude_target(msg))
        elif isinstance(msg, _PARAM_MESSAGES):
            self.params.handle(msg)
        elif isinstance(msg, mav.MAVLink_ug_gripper_command_message) and self.config.gripper == "autopilot":
            self.gripper_commands.ug_command(int(msg.action))  # the old topology: a stock PX4 has no dialect
        elif isinstance(msg, mav.MAVLink_ping_message) and tgt_sys == 0:
            self._outbox.send(self.mav.ping_encode(int(self.t_s * 1e6), msg.seq, src[0], src[1]))
        elif isinstance(msg, mav.MAVLink_timesync_message) and (
                answer := timesync_answer(self.mav, self.t_s, msg)) is not None:
            self._outbox.send(answer)

    def _setpoint(self, convert: Callable[[], Setpoint]) -> None:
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

    def _command(self, msg: _Command, src: tuple[int, int]) -> None:
        cmd = int(msg.command)
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        if isinstance(msg, mav.MAVLink_command_int_message):
            p += [float(msg.x), float(msg.y), float(msg.z)]
        else:
            p += [msg.param5, msg.param6, msg.param7]
        t = self.t_s
        c = self.commander
        out = self._outbox
        if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            if not math.isfinite(p[0]) or round(p[0]) not in (0, 1):
                out.ack(cmd, mav.MAV_RESULT_DENIED, src)
                self.statustext(f"ARM_DISARM: param1 must be 0 or 1 (got {p[0]})")
                return
            force = math.isfinite(p[1]) and round(p[1]) == FORCE_MAGIC
            self._finish(cmd, c.arm(t, force) if round(p[0]) == 1 else c.disarm(t, force), src)
        elif cmd == mav.MAV_CMD_DO_SET_MODE:
            base = int(p[0]) if math.isfinite(p[0]) else 0
            main = int(p[1]) if math.isfinite(p[1]) else 0
            sub = int(p[2]) if math.isfinite(p[2]) else 0
            mode = Px4Mode.from_main_sub(main, sub) if base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED else None
            if mode is None:
                out.ack(cmd, mav.MAV_RESULT_TEMPORARILY_REJECTED, src)
                self.statustext(f"Mode change denied: base {base} main {main} sub {sub} unknown")
                return
            self._finish(cmd, c.set_mode(t, mode), src)
        elif cmd == mav.MAV_CMD_NAV_TAKEOFF:
            alt_rel = p[6] - self.config.origin_alt_m if math.isfinite(p[6]) else None  # param7 is AMSL
            self._finish(cmd, c.takeoff(t, alt_rel), src)
        elif cmd == mav.MAV_CMD_NAV_LAND:
            self._finish(cmd, c.land(t), src)
        elif cmd == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._finish(cmd, c.rtl(t), src)
        elif cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = self.streams.set_interval(int(p[0]) if math.isfinite(p[0]) else -1, p[1])
            out.ack(cmd, mav.MAV_RESULT_ACCEPTED if ok else mav.MAV_RESULT_UNSUPPORTED, src)
        elif cmd in (mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            msg_id = mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION if cmd != mav.MAV_CMD_REQUEST_MESSAGE else (
                int(p[0]) if math.isfinite(p[0]) else -1)
            built = self.streams.build(msg_id)
            out.ack(cmd, mav.MAV_RESULT_ACCEPTED if built is not None else mav.MAV_RESULT_UNSUPPORTED, src)
            if built is not None:
                out.send(built)
        elif cmd == mav.MAV_CMD_DO_GRIPPER:
            self.gripper_commands.do_gripper(p, src)
        else:
            self.stats.unsupported_commands += 1
            out.ack(cmd, mav.MAV_RESULT_UNSUPPORTED, src)
            self.statustext(f"Command {cmd} unsupported", SEV_WARNING)

    def _finish(self, cmd: int, outcome: CommandOutcome, src: tuple[int, int]) -> None:
        self._outbox.ack(cmd, outcome.result, src)
        if outcome.reason:
            self.statustext(outcome.reason)
        self._sync_flight()

    # ---- the tick ---------------------------------------------------------------------------

    def tick(self) -> None:
        """Run the commander on fresh state, drive the flight stack and queue due telemetry."""
        st, c, flight = self.state, self.commander, self.sim.flight
        st.truth = truth = snapshot_of(self.sim)
        st.estimate = snap = self.realism.estimate(truth)  # PX4's modules fly on EKF2's output
        self.realism.tick(snap, c.armed, c.params["MPC_THR_HOVER"])
        if c.armed:
            st.armed_time_s += max(0.0, self.t_s - self._t_prev_tick)
        self._t_prev_tick = self.t_s
        state = CommanderInput(snap.position_m, snap.velocity_m_s, snap.yaw_enu_rad, snap.tilt_rad, snap.landed)
        was_mode = c.mode
        if self.failsafes is not None:
            self.failsafes.update(self.t_s, max(0.0, 1.0 - st.armed_time_s / self.config.battery_capacity_s))
        sp = c.update(self.t_s, state)
        speed = math.sqrt(sum(v * v for v in snap.velocity_m_s))
        if self.failsafes is not None and (stick := self.failsafes.stick_setpoint(snap.yaw_enu_rad, speed)) is not None:
            sp = stick  # the pilot flies (POSCTL/ALTCTL sticks)
        for text in c.pop_events():
            self.statustext(text, SEV_CRITICAL if "Failsafe" in text else SEV_INFO)
        self._sync_flight()
        flight.set_setpoint(sp)
        if c.mode is not was_mode and c.mode is Px4Mode.AUTO_LOITER:
            flight.reset_yaw_setpoint(snap.yaw_enu_rad)
        self.gripper_commands.tick()
        self.streams.tick(self.t_s)
        if self.gripper_component is not None:
            self.gripper_component.tick()

    def _sync_flight(self) -> None:
        fl = self.sim.flight
        if self.commander.armed and not fl.armed:
            fl.arm()
        elif not self.commander.armed and fl.armed:
            fl.disarm()
