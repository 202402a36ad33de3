"""The simulated jamming gripper as a MAVLink component of its own, beside the autopilot (sans-IO).

As on a real vehicle (docs/mavlink_dialect.md, docs/hardware.md): component 158 on the vehicle's
system, HEARTBEAT ``MAV_TYPE_GRIPPER``/``MAV_AUTOPILOT_INVALID`` at 1 Hz, UG_GRIPPER_STATUS at 100 Hz,
UG_GRIPPER_COMMAND and MAV_CMD_DO_GRIPPER addressed to it answered with COMMAND_ACK (IN_PROGRESS,
then ACCEPTED when the membrane reaches the state or the tare is done, FAILED after the time-out;
TEMPORARILY_REJECTED for a repeat, CANCELLED for a replaced action, DENIED/UNSUPPORTED for a bad one).
One physical gripper: the autopilot's DO_GRIPPER (PX4's payload deliverer on a servo output) acts
on it too, and ``last_action`` is shared. Its messages are queued on the autopilot's outbox (:class:`~hil_sim.px4.outbox.Outbox`) tagged with ``_src_component``: the server encodes
them as this component (own sequence numbers) on the same links. Vehicle time throughout.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from hil_sim.physics.gripper import GripperState, classify_beta
from hil_sim.px4.gripper_commands import GripperCommands
from hil_sim.px4.outbox import Outbox
from hil_sim.px4.realism_layer import AutopilotRealism
from hil_sim.px4.vehicle import Px4Simulation
from mavlink_dialect import gripper_contract as contract
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MAVLinkMessage

__all__ = ["SimGripperComponent"]

_UG_ACTIONS = (mav.UG_GRIPPER_ACTION_CLOSE, mav.UG_GRIPPER_ACTION_OPEN, mav.UG_GRIPPER_ACTION_TARE)
_DO_GRIPPER = {mav.GRIPPER_ACTION_GRAB: mav.UG_GRIPPER_ACTION_CLOSE,
               mav.GRIPPER_ACTION_RELEASE: mav.UG_GRIPPER_ACTION_OPEN}


@dataclass(slots=True)
class _Running:
    action: int
    command: int
    src: tuple[int, int]
    started_s: float
    progress_s: float


class SimGripperComponent:
    """The gripper's own MAVLink face over the simulation's gripper.

    Args:
        system_id: the vehicle's system id.
        sim: the simulation (gripper, load cell, tare, vehicle time).
        realism: what the gripper itself knows of beta and attachment (``gripper_wire``).
        commands: the autopilot's gripper commands (one physical gripper: ``last_action`` is shared).
        out: where its messages are queued (tagged ``_src_component`` for the server's encoder).
        clock: vehicle time [s].
    """

    def __init__(self, system_id: int, sim: Px4Simulation, realism: AutopilotRealism, commands: GripperCommands,
                 out: Outbox, clock: Callable[[], float], component_id: int = contract.COMPONENT_ID) -> None:
        self.sim, self.realism, self.commands, self.out, self.clock = sim, realism, commands, out, clock
        self.component_id = component_id
        self.mav = mav.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._running: _Running | None = None
        self._next_hb_s = 0.0
        self._next_status_s = 0.0

    # -- inbound ---------------------------------------------------------------------------
    def wants(self, msg: MAVLinkMessage, target_component: int) -> bool:
        """Addressed to this component, or a broadcast gripper command."""
        if target_component == self.component_id:
            return True
        return target_component == 0 and (isinstance(msg, mav.MAVLink_ug_gripper_command_message) or (
            isinstance(msg, mav.MAVLink_command_long_message) and msg.command == mav.MAV_CMD_DO_GRIPPER))

    def handle(self, msg: MAVLinkMessage) -> None:
        """A message addressed to this component (the autopilot routes by target component)."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if isinstance(msg, mav.MAVLink_ug_gripper_command_message):
            if msg.action not in _UG_ACTIONS:
                self._ack(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_UNSUPPORTED, src)
                return
            self._start(int(msg.action), contract.UG_COMMAND_ACK_ID, src)
        elif isinstance(msg, mav.MAVLink_command_long_message) and msg.command == mav.MAV_CMD_DO_GRIPPER:
            code = round(msg.param2) if math.isfinite(msg.param2) else -1
            if code == mav.GRIPPER_ACTION_HOLD:
                self._ack(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_ACCEPTED, src)
            elif code not in _DO_GRIPPER:
                self._ack(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_DENIED, src)
            else:
                self._start(_DO_GRIPPER[code], mav.MAV_CMD_DO_GRIPPER, src)
        elif isinstance(msg, mav.MAVLink_command_long_message):
            self._ack(msg.command, mav.MAV_RESULT_UNSUPPORTED, src)

    def _start(self, action: int, command: int, src: tuple[int, int]) -> None:
        running = self._running
        if running is not None and running.action == action:
            self._ack(command, mav.MAV_RESULT_TEMPORARILY_REJECTED, src)
            return
        if action == mav.UG_GRIPPER_ACTION_TARE and self.sim.payload_attached:
            self._ack(command, mav.MAV_RESULT_DENIED, src)
            return
        if running is not None:
            self._ack(running.command, contract.RESULT_CANCELLED, running.src)
            self._running = None
        sim = self.sim
        if action == mav.UG_GRIPPER_ACTION_TARE:
            sim.tare()
            self.commands.last_action = action
            self._ack(command, mav.MAV_RESULT_ACCEPTED, src)
            return
        sim.gripper_command(action == mav.UG_GRIPPER_ACTION_CLOSE)
        self.commands.last_action = action
        t = self.clock()
        self._running = _Running(action, command, src, t, t)
        self._ack(command, mav.MAV_RESULT_IN_PROGRESS, src, progress=255)

    # -- time ------------------------------------------------------------------------------
    @property
    def last_action(self) -> int:
        """The last action applied to the gripper, by this component or by the autopilot's DO_GRIPPER."""
        return self.commands.last_action

    def tick(self) -> None:
        """Finish actions and queue the heartbeat and status that are due (autopilot tick rate)."""
        t = self.clock()
        self._progress(t)
        if t >= self._next_hb_s:
            self._next_hb_s = t + 1.0 / contract.HEARTBEAT_HZ
            status = mav.MAV_STATE_ACTIVE if self._running is not None else mav.MAV_STATE_STANDBY
            self._send(self.mav.heartbeat_encode(mav.MAV_TYPE_GRIPPER, mav.MAV_AUTOPILOT_INVALID, 0, 0, status))
        if t >= self._next_status_s - 1e-9:
            period = 1.0 / contract.STATUS_HZ
            nxt = self._next_status_s + period
            self._next_status_s = nxt if nxt > t - period else t + period
            self._send(self._status(), stream=True)  # a stream: the link's rate limiter may decimate it

    def _progress(self, t: float) -> None:
        g = self._running
        if g is None:
            return
        target = GripperState.CLOSED if g.action == mav.UG_GRIPPER_ACTION_CLOSE else GripperState.OPEN
        if GripperState(int(self.sim.gripper.state)) == target:
            self._running = None
            self._ack(g.command, mav.MAV_RESULT_ACCEPTED, g.src)
        elif t - g.started_s >= contract.ACTION_TIMEOUT_S:
            self._running = None
            self._ack(g.command, mav.MAV_RESULT_FAILED, g.src)
        elif t - g.progress_s >= contract.PROGRESS_INTERVAL_S:
            g.progress_s = t
            self._ack(g.command, mav.MAV_RESULT_IN_PROGRESS, g.src, progress=255)

    def _status(self) -> MAVLinkMessage:
        sim = self.sim
        g = sim.gripper
        force = float(sim.load_cell_n())
        beta, attached = self.realism.gripper_wire(force, float(g.beta), bool(sim.payload_attached))
        mass = max(0.0, -force / sim.config.physics.gravity_m_s2) if attached else 0.0
        busy = mav.UG_GRIPPER_FLAGS_BUSY if self._running is not None else 0
        return self.mav.ug_gripper_status_encode(
            round(sim.load_cell_sample_t_s * 1e6), force, beta, mass,
            int(classify_beta(beta, g.params)), int(attached), self.commands.last_action, busy)

    # -- output ----------------------------------------------------------------------------
    def _send(self, msg: MAVLinkMessage, *, stream: bool = False) -> None:
        setattr(msg, "_src_component", self.component_id)  # noqa: B010 - a tag pymavlink has no field for: the server encodes it as this component
        self.out.send(msg, stream=stream)

    def _ack(self, command: int, result: int, src: tuple[int, int], progress: int = 0) -> None:
        self._send(self.mav.command_ack_encode(command, result, progress, 0, src[0], src[1]))
