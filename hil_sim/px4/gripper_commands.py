"""The autopilot's gripper commands: MAV_CMD_DO_GRIPPER (PX4 payload_deliverer) and UG_GRIPPER_COMMAND.

MAV_CMD_DO_GRIPPER is answered like PX4's payload_deliverer: ACCEPTED at once when the gripper is
already in the requested state, else IN_PROGRESS (repeated every second) then ACCEPTED when the
membrane reaches the state or PD_GRIPPER_TO has passed; CANCELLED for a running action that the
opposite action replaces; TEMPORARILY_REJECTED for a repeat of the running one; DENIED for an
invalid action; FAILED while PD_GRIPPER_EN = 0. The dialect's UG_GRIPPER_COMMAND (close, open,
tare) acts at once and is not acknowledged. Sans-IO: driven by the :class:`~hil_sim.px4.autopilot.Autopilot`
on vehicle time; it answers through an :class:`~hil_sim.px4.outbox.Outbox` and acts on the gripper model
and the load cell it is given.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from hil_sim.physics.gripper import GripperState, UgGripper
from hil_sim.px4.outbox import Outbox
from mavlink_dialect import jamming_gripper as mav

__all__ = ["RESULT_CANCELLED", "GripperCommands"]

# MAV_RESULT_CANCELLED (6) is in common.xml but not in the generated module's enum.
RESULT_CANCELLED = 6


@dataclass(slots=True)
class _GripperAction:
    close: bool
    started_s: float
    last_progress_s: float
    src: tuple[int, int]


class GripperCommands:
    """The running DO_GRIPPER action and the last gripper action (for UG_GRIPPER_STATUS).

    Args:
        out: where acks and STATUSTEXT go.
        gripper: the gripper model the commands act on.
        tare: zeroes the load cell (UG_GRIPPER_ACTION_TARE).
        params: the autopilot's parameters (PD_GRIPPER_EN, PD_GRIPPER_TO), read live.
        clock: vehicle time [s] now.
    """

    def __init__(self, out: Outbox, gripper: UgGripper, tare: Callable[[], None], params: Mapping[str, float],
                 clock: Callable[[], float]) -> None:
        self._out = out
        self._gripper = gripper
        self._tare = tare
        self._params = params
        self._clock = clock
        self._grip: _GripperAction | None = None
        self.last_action = 0  # UG_GRIPPER_ACTION_* of the last command applied (0: none yet)

    def _state(self) -> tuple[bool, GripperState]:
        g = self._gripper
        return bool(g.close_commanded), GripperState(int(g.state))

    def do_gripper(self, p: list[float], src: tuple[int, int]) -> None:
        """MAV_CMD_DO_GRIPPER with params ``p`` (param2: 0 release, 1 grab) from ``src``."""
        out, t_s = self._out, self._clock()
        cmd = mav.MAV_CMD_DO_GRIPPER
        if self._params["PD_GRIPPER_EN"] < 0.5:
            out.ack(cmd, mav.MAV_RESULT_FAILED, src)
            out.statustext("Gripper: not enabled (PD_GRIPPER_EN = 0)")
            return
        action = round(p[1]) if math.isfinite(p[1]) else -1
        if action not in (mav.GRIPPER_ACTION_GRAB, mav.GRIPPER_ACTION_RELEASE):
            out.ack(cmd, mav.MAV_RESULT_DENIED, src)
            out.statustext(f"Gripper: action {p[1]} invalid (0 release, 1 grab)")
            return
        close = action == mav.GRIPPER_ACTION_GRAB
        running = self._grip
        if running is not None and running.close == close:
            out.ack(cmd, mav.MAV_RESULT_TEMPORARILY_REJECTED, src)
            return
        if running is not None:
            out.ack(cmd, RESULT_CANCELLED, running.src)
            self._grip = None
        commanded, state = self._state()
        target = GripperState.CLOSED if close else GripperState.OPEN
        self._apply(close)
        if commanded == close and state == target:
            out.ack(cmd, mav.MAV_RESULT_ACCEPTED, src)
            return
        self._grip = _GripperAction(close, t_s, t_s, src)
        out.ack(cmd, mav.MAV_RESULT_IN_PROGRESS, src, progress=255)

    def _apply(self, close: bool) -> None:
        self._gripper.command(close)
        self.last_action = mav.UG_GRIPPER_ACTION_CLOSE if close else mav.UG_GRIPPER_ACTION_OPEN

    def ug_command(self, action: int) -> None:
        """UG_GRIPPER_COMMAND: close, open or tare the load cell."""
        if action == mav.UG_GRIPPER_ACTION_CLOSE:
            self._apply(True)
        elif action == mav.UG_GRIPPER_ACTION_OPEN:
            self._apply(False)
        elif action == mav.UG_GRIPPER_ACTION_TARE:
            self._tare()
            self.last_action = action
        else:
            self._out.statustext(f"UG_GRIPPER_COMMAND: action {action} invalid (1 close, 2 open, 3 tare)")

    def tick(self) -> None:
        """Finish (ACCEPTED) or report progress of the running DO_GRIPPER action."""
        g = self._grip
        if g is None:
            return
        out, t_s = self._out, self._clock()
        _, state = self._state()
        done = state == (GripperState.CLOSED if g.close else GripperState.OPEN)
        if done or t_s - g.started_s >= self._params["PD_GRIPPER_TO"]:
            out.ack(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_ACCEPTED, g.src)
            self._grip = None
        elif t_s - g.last_progress_s >= 1.0:
            g.last_progress_s = t_s
            out.ack(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_IN_PROGRESS, g.src, progress=255)
