"""Carry out the planner's commands on the vehicle: setpoints at once, the rest as tasks.

Every command goes through the `Vehicle` proxy (one setpoint path). Setpoints go out immediately
(they apply from this tick). Discrete commands (arm, mode, gripper, land) run as tasks with the
vehicle proxy's own ack/retry, so the control loop never blocks on them. What a refusal means is
decided by the command's type: only a refused switch to external control (`SetMode(EXTERNAL)`)
ends the mission; the planner retries the others (arming, landing) or they are harmless (a disarm
before the land detector agrees). `execute` matches every member of the `Command` union; a new
member without a case is a type error (`assert_never`). A dry run (`grasp=False`, `--no-grasp`) never
sends a gripper command (UG_GRIPPER_COMMAND, MAV_CMD_DO_GRIPPER): its planner emits none, and one that
reached here would be dropped and logged.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable, Coroutine
from typing import Any, assert_never

from aerocommon import frames
from gcs.autopilot import FlightMode
from gcs.link import CommandError, LinkError
from gcs.planner import events as ev
from gcs.vehicle.proxy import Vehicle

__all__ = ["CommandExecutor", "Rejected"]

log = logging.getLogger(__name__)

Rejected = Callable[[ev.Command, str, str], None]  # hears (command, its name, the refusal) of a fatal refusal


def _name(c: ev.Command) -> str:
    return f"SetMode({c.mode})" if isinstance(c, ev.SetMode) else type(c).__name__


class CommandExecutor:
    """Sends setpoints and spawns discrete commands; `on_rejected` hears a fatal refusal."""

    def __init__(self, vehicle: Vehicle, on_rejected: Rejected,
                 on_dead: Callable[[str, BaseException], None] | None = None, *, grasp: bool = True) -> None:
        self._vehicle = vehicle
        self._grasp = grasp  # False: a dry run, no gripper command leaves
        self._on_rejected = on_rejected
        self._on_dead = on_dead  # hears a command task that died of an unexpected exception
        self.tasks: set[asyncio.Task[None]] = set()

    def _fatal_if_refused(self, c: ev.Command) -> bool:
        return isinstance(c, ev.SetMode) and self._vehicle.profile.parse_mode(c.mode) is FlightMode.EXTERNAL

    def _spawn(self, c: ev.Command, coro: Coroutine[Any, Any, None]) -> None:
        name = _name(c)

        async def guarded() -> None:
            try:
                await coro
            except CommandError as exc:
                log.warning("%s refused: %s", name, exc)
                if self._fatal_if_refused(c):
                    self._on_rejected(c, name, str(exc))
            except LinkError as exc:
                log.warning("%s: %s", name, exc)
            except Exception as exc:  # a bug, not a refusal: the safety supervisor decides
                log.exception("%s failed", name)
                if self._on_dead is not None:
                    self._on_dead(name, exc)

        task = asyncio.create_task(guarded(), name=name)
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)

    def execute(self, commands: list[ev.Command]) -> None:
        """Carry out one tick's commands, in order."""
        vehicle = self._vehicle
        for c in commands:
            if not self._grasp and isinstance(c, ev.GripperClose | ev.GripperOpen | ev.GripperTare):
                log.error("dry run: %s dropped (no gripper command is sent with --no-grasp)", _name(c))
                continue
            match c:
                case ev.VelocitySetpoint(velocity_m_s=v, yaw_rate_rad_s=r):
                    vehicle.send_velocity_setpoint(v, r)
                case ev.AttitudeThrustSetpoint(yaw_rad=yaw, thrust_normalized=thr, roll_rad=roll, pitch_rad=pitch):
                    w, x, y, z = (float(q) for q in frames.quat_from_euler(roll, pitch, yaw))
                    vehicle.send_attitude_setpoint((w, x, y, z), min(max(thr, 0.0), 1.0))
                case ev.Arm():
                    self._spawn(c, vehicle.arm())
                case ev.Disarm():
                    self._spawn(c, vehicle.disarm())
                case ev.SetMode(mode=mode):
                    self._spawn(c, vehicle.set_mode(mode))
                case ev.Land():
                    self._spawn(c, vehicle.land())
                case ev.Hold():
                    self._spawn(c, vehicle.hold())
                case ev.GripperClose():
                    self._spawn(c, vehicle.gripper("close"))
                case ev.GripperOpen():
                    self._spawn(c, vehicle.gripper("open"))
                case ev.GripperTare():
                    self._spawn(c, vehicle.gripper("tare"))
                case _:
                    assert_never(c)

    def cancel_all(self) -> None:
        """Stop every command still in flight (retries included): the GCS yields control."""
        for t in list(self.tasks):
            t.cancel()

    async def aclose(self) -> None:
        """Cancel the commands still in flight and wait for them to end."""
        for t in list(self.tasks):
            t.cancel()
        for t in list(self.tasks):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
