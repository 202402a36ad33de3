"""`aerograsp identify`'s watch while it flies: yield to the pilot and the autopilot, stop on a lost link, as `run` does.

Theory of operation
-------------------
`FlightGuard` wraps the flight (``async with FlightGuard(vehicle) as guard:``, in the flight's task). It
listens to the vehicle proxy's state (called as each HEARTBEAT and telemetry message is decoded) and
applies the mission runner's yield rule, `gcs.planner.yielding.mode_yield`, with `aerograsp run`'s
attribution (`gcs.flight.event_log.LinkWatch`: foreign commands, RC input, link gaps, the autopilot's
words; its STATUSTEXTs are printed as ``autopilot: ...``). The flight tells it what it commands
(`commanding`, `armed_by_us`, `landing`), so only those modes are ours. The flight ends when:
  * the vehicle leaves external control for a mode the GCS did not command, armed (pilot, another
    ground station, a failsafe); or, once the GCS asked for external control, changes to such a mode
    on the ground (the GCS then never arms) or shows armed in one;
  * it disarms in the air (before the GCS's own landing);
  * nothing arrives from the autopilot for `link_lost_s` (run's default `timeouts.link_lost_s`, 3 s).
Then, at once and in the listener itself: the setpoint stream stops and the flight task is cancelled
(a command still being retried is not re-sent); `setpoint` raises from then on, and leaving the
``async with`` raises `FlightEnded` with the planner's event (`PilotTakeover`, `GroundStationTakeover`,
`FailsafeEngaged` or `LinkLost`). The flight's clean-up checks `ended` and sends nothing: no LAND, no
re-arm, no mode.
"""

from __future__ import annotations

import asyncio
import sys
from types import TracebackType
from typing import IO

from numpy.typing import ArrayLike

from gcs.autopilot import FlightMode
from gcs.flight.event_log import EventLog, LinkWatch
from gcs.link.watchdog import LinkWatchdog
from gcs.mission.schema import Timeouts
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.fsm import abort_kind, abort_reason
from gcs.planner.phase_state import Supervision
from gcs.planner.yielding import mode_yield, takeover_event
from gcs.vehicle.proxy import Vehicle
from gcs.vehicle.state import VehicleState

__all__ = ["FlightEnded", "FlightGuard"]

_WATCHDOG_PERIOD_S = 0.1


class FlightEnded(Exception):
    """The GCS yielded (takeover, failsafe) or lost the link; it sent nothing after the event."""

    def __init__(self, event: ev.Event) -> None:
        self.event = event
        super().__init__(abort_reason(event))

    @property
    def kind(self) -> AbortKind:
        return abort_kind(self.event)

    @property
    def link_lost(self) -> bool:
        return isinstance(self.event, ev.LinkLost)


class FlightGuard:
    """The yield and link-loss watch of one identify flight (module doc).

    Args:
        vehicle: the proxy, targeting the autopilot (after `Vehicle.discover`).
        offboard_loss_s: the vehicle's offboard-loss timeout (the attribution's link-gap rule).
        link_lost_s: silence from the autopilot that is a lost link [s].
        console: where the autopilot's STATUSTEXTs are printed (None: not printed).
    """

    def __init__(self, vehicle: Vehicle, *, offboard_loss_s: float = 1.0,
                 link_lost_s: float = Timeouts().link_lost_s, console: IO[str] | None = sys.stderr) -> None:
        self.vehicle = vehicle
        self.clock = vehicle.conn.now
        target = (vehicle.target.system_id, vehicle.target.component_id)
        self.link = LinkWatch(vehicle.conn, EventLog(None, self.clock), vehicle=target, clock=self.clock,
                              console=console, offboard_loss_s=offboard_loss_s)
        self.sv = Supervision()
        self.sv.attribute = lambda name, manual: self.link.evidence.attribute(self.clock(), name, manual_mode=manual)
        self.ended: ev.Event | None = None
        self._landing = self._armed_by_us = False
        self._watchdog = LinkWatchdog(link_lost_s, vehicle.tracker.heard, self.clock())
        self._task: asyncio.Task[object] | None = None
        self._cancelled = False  # the guard cancelled the flight's task (it uncancels it on the way out)
        self._dog: asyncio.Task[None] | None = None
        self._remove = lambda: None

    async def __aenter__(self) -> FlightGuard:
        self._task = asyncio.current_task()
        self.link.attach()
        self._remove = self.vehicle.add_state_listener(self._on_state)
        self._dog = asyncio.create_task(self._watch_link(), name="identify-link-watch")
        self._on_state(self.vehicle.state)
        return self

    async def __aexit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                        tb: TracebackType | None) -> None:
        self._remove()
        self.link.detach()
        if self._dog is not None:
            self._dog.cancel()  # not awaited: nothing here may await, or our own cancel would land in it
        if self.ended is not None:
            if self._cancelled and kind is not None and issubclass(kind, asyncio.CancelledError) \
                    and self._task is not None:
                self._task.uncancel()  # our own cancel: it becomes FlightEnded
            raise FlightEnded(self.ended) from None

    # -- what the flight does --------------------------------------------------------------------
    def commanding(self, mode: FlightMode) -> None:
        """The GCS is about to request `mode` (a change to it is not a takeover)."""
        self.sv.commanded_modes.add(mode)
        self.sv.in_control = True
        if mode == FlightMode.LAND:
            self._landing = True  # the disarm after our landing is expected

    def armed_by_us(self) -> None:
        """The GCS armed the vehicle: from now on an armed vehicle in a mode the GCS did not command is a takeover."""
        self.sv.in_control = True
        self._armed_by_us = True
        self._on_state(self.vehicle.state)

    def check(self) -> None:
        """Raise `FlightEnded` once the flight has ended (before sending anything)."""
        if self.ended is not None:
            raise FlightEnded(self.ended)

    def setpoint(self, velocity_flu_m_s: ArrayLike, yaw_rate_rad_s: float = 0.0) -> None:
        """Stream a body velocity through the proxy, unless the flight has ended."""
        self.check()
        self.vehicle.set_velocity_body(velocity_flu_m_s, yaw_rate_rad_s)

    # -- the watch -------------------------------------------------------------------------------
    def _on_state(self, state: VehicleState) -> None:
        if self.ended is not None:
            return
        t, sv, mode = self.clock(), self.sv, state.mode
        previous = sv.last_mode
        event = mode_yield(sv, t, mode, state.armed)  # the runner's rule: armed, in control, not commanded
        ours = mode in sv.commanded_modes or mode is FlightMode.UNKNOWN
        if event is None and not ours and sv.in_control and not self._armed_by_us and mode != previous \
                and previous is not FlightMode.UNKNOWN:
            event = takeover_event(sv, t, mode)  # on the ground after our mode request: never arm after it
        if event is None and not ours and self._armed_by_us and state.armed:
            event = takeover_event(sv, t, mode)  # changed before the HEARTBEAT showed it armed: not ours either
        if event is None and self._armed_by_us and not state.armed and not self._landing:
            event = ev.FailsafeEngaged(t, "DISARMED")  # disarmed in the air: crash, kill switch, failsafe
        sv.armed_seen = sv.armed_seen or state.armed
        if event is not None:
            self._end(event)

    async def _watch_link(self) -> None:
        tracker = self.vehicle.tracker
        while self.ended is None:
            if self._watchdog.update(tracker.heard, self.clock()) or self.vehicle.conn.closed:
                self._end(ev.LinkLost(self.clock(), max(self._watchdog.silent_s, self._watchdog.limit_s)))
                return
            await asyncio.sleep(_WATCHDOG_PERIOD_S)

    def _end(self, event: ev.Event) -> None:
        """Stop sending now; cancel the flight where it waits (a retried command is not re-sent)."""
        if self.ended is not None:
            return
        self.ended = event
        self.vehicle.stop_setpoints()
        task = self._task
        if task is not None and not task.done() and task is not asyncio.current_task():
            task.cancel()  # from the link's callback or the watchdog; in the flight's own task `check` raises
            self._cancelled = True
