"""The gripper as its own MAVLink component, sans-IO: commands in, status out, on its own clock.

``handle(msg, t_s)`` takes every decoded message heard on the vehicle's network and returns what to
send; ``tick(t_s)`` (call it at >= 100 Hz) returns the HEARTBEAT (1 Hz), UG_GRIPPER_STATUS (100 Hz)
and the acknowledgements of actions that finished. The contract is docs/mavlink_dialect.md.

Safety rules, all here and nowhere else:
* a command it cannot carry out is refused at once (TEMPORARILY_REJECTED with the controller lost,
  DENIED for a tare under load or with a dead cell, UNSUPPORTED for an unknown action);
* a dead load cell or controller reads NaN with a fault flag, never a plausible number;
* nothing but a command opens the gripper: losing the GCS is reported (STATUSTEXT), never acted on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aerocommon.constants import STANDARD_GRAVITY_M_S2
from gripper_node.hardware import Action, Fault, Hardware, Reading
from hil_sim.physics.gripper import GripperState, UgParams, classify_beta
from mavlink_dialect import gripper_contract as contract
from mavlink_dialect import jamming_gripper as mav

__all__ = ["GripperNode", "NodeConfig"]

Message = mav.MAVLink_message
_GCS_TYPES = (mav.MAV_TYPE_GCS, mav.MAV_TYPE_ONBOARD_CONTROLLER)
_DO_GRIPPER_ACTIONS = {mav.GRIPPER_ACTION_GRAB: Action.CLOSE, mav.GRIPPER_ACTION_RELEASE: Action.OPEN}


@dataclass(frozen=True, slots=True)
class NodeConfig:
    """system_id: the vehicle's (None: learnt from the autopilot's heartbeat; until then only
    heartbeats go out, as system 1, PX4's default MAV_SYS_ID, so that UDP peers learn our address)."""

    system_id: int | None = None
    component_id: int = contract.COMPONENT_ID
    attach_pull_n: float = 0.3        # a closed gripper pulled this hard holds a payload (hardware)
    action_timeout_s: float = contract.ACTION_TIMEOUT_S
    gcs_lost_s: float = contract.HEARTBEAT_LOST_S


@dataclass(slots=True)
class _Running:
    action: Action
    command: int                      # MAV_CMD_DO_GRIPPER or UG_COMMAND_ACK_ID
    src: tuple[int, int]
    started_s: float
    progress_s: float
    tares_before: int


class GripperNode:
    """The vehicle-side gripper component over a :class:`Hardware` backend."""

    def __init__(self, hardware: Hardware, config: NodeConfig | None = None,
                 params: UgParams | None = None) -> None:
        self.hw = hardware
        self.cfg = config if config is not None else NodeConfig()
        self.params = params if params is not None else UgParams()
        self.system_id = self.cfg.system_id
        self.last_action = 0
        self.attached = False
        self.mass_kg = 0.0
        self.reading = Reading(math.nan, math.nan, None, 0, Fault.CONTROLLER_LOST)
        self._state = GripperState.OPEN
        self._running: _Running | None = None
        self._next_status_s = -math.inf
        self._next_heartbeat_s = -math.inf
        self._gcs_seen_s: float | None = None
        self._gcs_lost_reported = False
        self._out: list[Message] = []

    # -- input -----------------------------------------------------------------------------
    def handle(self, msg: Message, t_s: float) -> list[Message]:
        """React to one message heard on the network; returns what to send now."""
        if isinstance(msg, mav.MAVLink_heartbeat_message):
            self._heartbeat(msg, t_s)
        elif self.system_id is None:
            pass                                           # not on a vehicle yet: stay quiet
        elif isinstance(msg, mav.MAVLink_ug_gripper_command_message):
            if self._for_me(msg.target_system, msg.target_component):
                self._ug_command(msg, t_s)
        elif isinstance(msg, mav.MAVLink_command_long_message):
            if msg.command == mav.MAV_CMD_DO_GRIPPER and self._for_me(msg.target_system, msg.target_component):
                self._do_gripper(msg, t_s)
            elif msg.target_system == self.system_id and msg.target_component == self.cfg.component_id:
                self._ack(msg.command, mav.MAV_RESULT_UNSUPPORTED, (msg.get_srcSystem(), msg.get_srcComponent()))
        return self._flush()

    def _heartbeat(self, msg: mav.MAVLink_heartbeat_message, t_s: float) -> None:
        src_sys = msg.get_srcSystem()
        if (self.system_id is None and msg.autopilot != mav.MAV_AUTOPILOT_INVALID
                and msg.type not in _GCS_TYPES):
            self.system_id = src_sys                        # the autopilot's system is the vehicle's
        if msg.type in _GCS_TYPES and src_sys != self.system_id:
            if self._gcs_lost_reported:
                self._text(mav.MAV_SEVERITY_INFO, "Gripper: GCS heard again")
            self._gcs_seen_s, self._gcs_lost_reported = t_s, False

    def _for_me(self, system: int, component: int) -> bool:
        return system == self.system_id and component in (self.cfg.component_id, 0)

    def _ug_command(self, msg: mav.MAVLink_ug_gripper_command_message, t_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        try:
            action = Action(msg.action)
        except ValueError:
            self._ack(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_UNSUPPORTED, src)
            self._text(mav.MAV_SEVERITY_WARNING, f"Gripper: action {msg.action} invalid (1 close, 2 open, 3 tare)")
            return
        self._start(action, contract.UG_COMMAND_ACK_ID, src, t_s)

    def _do_gripper(self, msg: mav.MAVLink_command_long_message, t_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        code = round(msg.param2) if math.isfinite(msg.param2) else -1
        if code == mav.GRIPPER_ACTION_HOLD:
            self._ack(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_ACCEPTED, src)  # keep the state: nothing to do
            return
        if code not in _DO_GRIPPER_ACTIONS:
            self._ack(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_DENIED, src)
            self._text(mav.MAV_SEVERITY_WARNING, f"Gripper: DO_GRIPPER action {msg.param2} invalid (0 release, 1 grab)")
            return
        self._start(_DO_GRIPPER_ACTIONS[code], mav.MAV_CMD_DO_GRIPPER, src, t_s)

    def _start(self, action: Action, command: int, src: tuple[int, int], t_s: float) -> None:
        running = self._running
        if running is not None and running.action is action:
            self._ack(command, mav.MAV_RESULT_TEMPORARILY_REJECTED, src)   # already doing it
            return
        refusal = self._refusal(action, t_s)
        if refusal is not None:
            result, why = refusal
            self._ack(command, result, src)
            self._text(mav.MAV_SEVERITY_WARNING, f"Gripper: {action.name.lower()} refused: {why}")
            return
        if running is not None:
            self._ack(running.command, contract.RESULT_CANCELLED, running.src)
            self._running = None
        failed = self.hw.request(action, t_s)
        if failed is not None:
            self._ack(command, mav.MAV_RESULT_FAILED, src)
            self._text(mav.MAV_SEVERITY_ERROR, f"Gripper: {action.name.lower()} failed: {failed}")
            return
        self.last_action = int(action)
        self._running = _Running(action, command, src, t_s, t_s, self.reading.tares)
        self._ack(command, mav.MAV_RESULT_IN_PROGRESS, src, progress=255)

    def _refusal(self, action: Action, t_s: float) -> tuple[int, str] | None:
        r = self.hw.reading(t_s)
        if r.faults & Fault.CONTROLLER_LOST:
            return mav.MAV_RESULT_TEMPORARILY_REJECTED, "gripper controller not responding"
        if action is Action.TARE and not r.force_valid:
            return mav.MAV_RESULT_DENIED, "load cell fault"
        if action is Action.TARE and self.attached:
            return mav.MAV_RESULT_DENIED, "a payload is held (a tare would zero its weight)"
        return None

    # -- time ------------------------------------------------------------------------------
    def tick(self, t_s: float) -> list[Message]:
        """Advance to ``t_s``: sample the hardware, finish actions, send what is due."""
        r = self.reading = self.hw.reading(t_s)
        if math.isfinite(r.beta):
            self._state = classify_beta(r.beta, self.params)
        self._judge_attachment(r)
        self._progress(t_s)
        self._watch_gcs(t_s)
        if t_s >= self._next_heartbeat_s:     # before the vehicle is known too: UDP peers learn our address
            self._next_heartbeat_s = t_s + 1.0 / contract.HEARTBEAT_HZ
            self._out.append(self._heartbeat_msg())
        if self.system_id is not None:
            if t_s >= self._next_status_s:
                period = 1.0 / contract.STATUS_HZ
                nxt = self._next_status_s + period
                self._next_status_s = nxt if nxt > t_s - period else t_s + period   # late: no catch-up burst
                self._out.append(self._status_msg(t_s))
        return self._flush()

    def _judge_attachment(self, r: Reading) -> None:
        if r.attached is not None:                         # the model knows
            self.attached = r.attached
        elif r.close_commanded is False or self._state is GripperState.OPEN:
            self.attached = False
        elif r.force_valid and self._state is GripperState.CLOSED:
            pull = -r.force_n
            threshold = self.cfg.attach_pull_n * (0.5 if self.attached else 1.0)   # hysteresis
            self.attached = pull > threshold
        if self.attached and r.force_valid and r.force_n < 0:
            self.mass_kg += 0.05 * (-r.force_n / STANDARD_GRAVITY_M_S2 - self.mass_kg)
        elif not self.attached:
            self.mass_kg = 0.0

    def _progress(self, t_s: float) -> None:
        g = self._running
        if g is None:
            return
        if self.reading.faults & Fault.CONTROLLER_LOST:
            self._finish(mav.MAV_RESULT_FAILED, "gripper controller lost during the action")
        elif self._done(g):
            self._finish(mav.MAV_RESULT_ACCEPTED, None)
        elif t_s - g.started_s >= self.cfg.action_timeout_s:
            self._finish(mav.MAV_RESULT_FAILED, f"{g.action.name.lower()} not done after {self.cfg.action_timeout_s:.0f} s")
        elif t_s - g.progress_s >= contract.PROGRESS_INTERVAL_S:
            g.progress_s = t_s
            self._ack(g.command, mav.MAV_RESULT_IN_PROGRESS, g.src, progress=255)

    def _done(self, g: _Running) -> bool:
        if g.action is Action.TARE:
            return self.reading.tares > g.tares_before
        return self._state is (GripperState.CLOSED if g.action is Action.CLOSE else GripperState.OPEN)

    def _finish(self, result: int, why: str | None) -> None:
        g = self._running
        assert g is not None
        self._running = None
        self._ack(g.command, result, g.src)
        if why is not None:
            self._text(mav.MAV_SEVERITY_ERROR, f"Gripper: {why}")

    def _watch_gcs(self, t_s: float) -> None:
        seen = self._gcs_seen_s
        if seen is not None and not self._gcs_lost_reported and t_s - seen > self.cfg.gcs_lost_s:
            self._gcs_lost_reported = True
            what = "holding the payload" if self.attached else f"staying {self._state.name.lower()}"
            self._text(mav.MAV_SEVERITY_WARNING, f"Gripper: GCS lost, {what}")

    # -- output ----------------------------------------------------------------------------
    @property
    def faults(self) -> Fault:
        busy = Fault.BUSY if self._running is not None else Fault.NONE
        return self.reading.faults | busy

    def _status_msg(self, t_s: float) -> Message:
        r = self.reading
        lost = bool(r.faults & Fault.CONTROLLER_LOST)
        force = r.force_n if r.force_valid else math.nan
        mass = self.mass_kg if self.attached else 0.0
        if lost or (self.attached and not r.force_valid):
            mass = math.nan
        beta = math.nan if lost else r.beta
        return mav.MAVLink_ug_gripper_status_message(
            int(t_s * 1e6), force, beta, mass, int(self._state), int(self.attached), self.last_action,
            int(self.faults))

    def _heartbeat_msg(self) -> Message:
        f = self.faults
        if f & (Fault.CONTROLLER_LOST | Fault.LOAD_CELL | Fault.ACTUATOR):
            status = mav.MAV_STATE_CRITICAL
        else:
            status = mav.MAV_STATE_ACTIVE if f & Fault.BUSY or self.attached else mav.MAV_STATE_STANDBY
        return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GRIPPER, mav.MAV_AUTOPILOT_INVALID, 0, 0, status, 3)

    def _ack(self, command: int, result: int, src: tuple[int, int], progress: int = 0) -> None:
        self._out.append(mav.MAVLink_command_ack_message(command, result, progress, 0, src[0], src[1]))

    def _text(self, severity: int, text: str) -> None:
        self._out.append(mav.MAVLink_statustext_message(severity, text[:50].encode("ascii", "replace"), 0, 0))

    def _flush(self) -> list[Message]:
        out, self._out = self._out, []
        return out
