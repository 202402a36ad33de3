"""One flight: the connection, the optional embedded simulator and camera, the planner and the log.

`Flight` owns the IO around the sans-IO planner (`SafetySupervisor` around the `MissionRunner`): it
opens the link (and starts the embedded simulator the composition root built, if any), runs the
preflight queries (`startup.py`), then the control loop on vehicle time, one-way per tick:

    await clock.tick(t)                 # lockstep grant, or one period at --speed (lockstep.py)
    inputs = feed.read()                # TickInputs from the vehicle proxy and the camera (inputs.py)
    out = supervisor.tick(inputs)       # TickOutput (gcs.planner)
    executor.execute(out.commands)      # through the Vehicle (executor.py), inside clock.sending()
    outputs.write(out)                  # signals.csv, judge, detections.csv, live view (outputs.py)

and finally summarises the run (`summary.py`). `gcs.flight.app.fly` drives it; see that module for
the wire contract.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as dt
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcs.autopilot import PX4, AutopilotProfile, ParamKey
from gcs.flight.camera import FlightCamera
from gcs.flight.embedded import EmbeddedSim, EmbeddedSimFactory, TruthJudge
from gcs.flight.event_log import FlightEvents
from gcs.flight.executor import CommandExecutor
from gcs.flight.inputs import TickFeed, observation
from gcs.flight.lockstep import FlightClock, StallWatch
from gcs.flight.options import RunOptions
from gcs.flight.outputs import FlightOutputs, TickView
from gcs.flight.preflight import FACT_TYPES, VehicleFacts
from gcs.flight.startup import VehiclePreflight
from gcs.flight.summary import EndOfFlight, LinkFacts, flight_summary
from gcs.flightlog.signals import SignalWriter
from gcs.link import LinkEvent, LinkLost, MavConnection, UdpTransport
from gcs.link.identity import identity_from_args
from gcs.link.radio import RadioWatch
from gcs.link.signing_options import link_signing_options
from gcs.link.watchdog import LinkWatchdog
from gcs.mission.schema import Mission
from gcs.mpc import TrajectoryMpc
from gcs.planner import events as ev
from gcs.planner.build import mpc_config
from gcs.planner.capacity import thrust_summary
from gcs.planner.fsm import Phase
from gcs.planner.runner import MissionRunner
from gcs.planner.supervisor import InputCheck, SafetySupervisor
from gcs.vehicle.proxy import Vehicle
from mavlink_dialect.codec import MAVLinkMessage

__all__ = ["Flight", "Progress"]

log = logging.getLogger(__name__)
Progress = Callable[[str, float], None]  # (phase, vehicle time [s])

_POST_ABORT_S = 3.0  # keep simulating after an abort so the failsafe's safe state shows in the log


class Flight:
    """One run. `embedded` builds the simulator when flying without `--connect` (composition root)."""

    def __init__(self, mission: Mission, options: RunOptions, embedded: EmbeddedSimFactory | None = None,
                 *, profile: AutopilotProfile = PX4) -> None:
        self.m = mission
        self.options = options
        self.profile = profile
        self.embedded = options.embedded
        # lockstep: the default for the embedded simulator; with --connect only on request (a bundled
        # simulator started separately with `aerograsp sim --lockstep`)
        self.lockstep = options.lockstep or (self.embedded and options.speed is None)
        self.speed = float(options.speed or 1.0)
        stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
        self.log_dir = options.log_dir if options.log_dir is not None else Path("runs") / f"{stamp}-{mission.name}"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._sim_factory = embedded
        self.sim: EmbeddedSim | None = None
        self._conn: MavConnection | None = None
        self._vehicle: Vehicle | None = None
        self._executor: CommandExecutor | None = None
        self._clock: FlightClock | None = None
        self._stall_watch: StallWatch | None = None
        self._stall_reported = False
        self.camera = FlightCamera(mission, options.camera, self.log_dir, record=options.record_camera)
        self.outputs = FlightOutputs(SignalWriter(self.log_dir / "signals.csv"), self.camera)
        self.events = FlightEvents(self.log_dir, self._link_time)  # events.jsonl: phases, commands, modes, texts
        self.exit_link = False
        self.wall_start = time.monotonic()
        cfg = mpc_config(mission)
        if self.lockstep:  # deterministic: no wall-clock cap inside the solver
            cfg = type(cfg).model_validate({**cfg.model_dump(), "solver": {**cfg.solver.model_dump(), "max_time_s": 5.0}})
        self.dry_run = options.no_grasp  # the route without the grasp: no gripper required or commanded
        self.runner = MissionRunner(mission, mpc=TrajectoryMpc(cfg), profile=profile, dry_run=self.dry_run)
        self.runner.supervision.attribute = self.events.attribute  # who took the vehicle, from the wire
        check = InputCheck(camera=mission.sim is not None or embedded is not None, load_cell=not self.dry_run)
        self.supervisor = SafetySupervisor(self.runner, check)
        self.facts = VehicleFacts()  # what preflight reads from telemetry
        self.radio = RadioWatch()  # a telemetry radio's RADIO_STATUS: saturated -> LinkSaturated (issue 24)
        self._radio_reported = False
        self._operator_hold = self._hold_sent = False  # HOLD from the live view: the autopilot holds

    @property
    def connection(self) -> MavConnection | None:
        """The link once open (the live view's health panel)."""
        return self._conn

    @property
    def vehicle(self) -> Vehicle:
        if self._vehicle is None:
            msg = "flight not open"
            raise RuntimeError(msg)
        return self._vehicle

    @property
    def clock(self) -> FlightClock:
        if self._clock is None:
            msg = "flight not open"
            raise RuntimeError(msg)
        return self._clock

    def attach_view(self, view: TickView) -> None:
        """Let a live view observe the ticks, the preflight report and the event log's records."""
        self.outputs.view = view
        self.events.log.listeners.append(view.event)

    # -------------------------------------------------------------------------------- set-up
    async def open(self) -> None:
        tlog = self.log_dir / "flight.tlog"
        signing = link_signing_options(self.options.signing_key, self.options.require_signing)
        o = self.options
        signing |= identity_from_args(o.system_id, o.component_id, onboard=o.onboard).link_options()  # type: ignore[typeddict-item]
        if self.embedded:
            if self._sim_factory is None:
                msg = "no embedded simulator to fly (give --connect URL, or run through gcs.composition)"
                raise ValueError(msg)
            # the embedded simulator got the same key (gcs.composition): signed end to end
            self._conn = conn = await MavConnection.open("udpin:127.0.0.1:0", tlog=tlog, **signing)
            transport = conn.transport
            if not isinstance(transport, UdpTransport):  # pragma: no cover - udpin: always is
                msg = f"udpin: gave a {type(transport).__name__}"
                raise TypeError(msg)
            port = transport.local_address[1]
            self.sim = self._sim_factory(send_to=f"udpout:127.0.0.1:{port}", lockstep=self.lockstep,
                                         speed=self.speed, seed=self.options.seed)
            self.outputs.judge = TruthJudge(self.sim)
            await self.sim.start()
        elif self.options.connect is not None:
            self._conn = conn = await MavConnection.open(self.options.connect, tlog=tlog, **signing)
        else:  # pragma: no cover - `embedded` is `connect is None`
            msg = "no --connect URL"
            raise ValueError(msg)
        conn.start()
        await self.events.attach(conn, forward=self.options.forward)
        self._clock = FlightClock(conn, self.camera, lambda: self.vehicle.state.t_s, lockstep=self.lockstep,
                                  speed=self.speed)
        conn.add_event_listener(self._on_link_event)
        conn.add_listener(self.facts.handle, FACT_TYPES)
        conn.add_listener(self._on_radio_status, ("RADIO_STATUS",))
        self._vehicle = Vehicle(conn, profile=self.profile)
        self._executor = CommandExecutor(self._vehicle, self._on_rejected, on_dead=self.supervisor.report_dead_task,
                                         grasp=not self.dry_run)
        await self.camera.open(conn, self.sim, embedded=self.embedded, lockstep=self.lockstep)
        if self.camera.feed is None:
            self.supervisor.check.camera = False  # no camera (`none`): nothing to go stale

    def _on_link_event(self, event: LinkEvent) -> None:
        if isinstance(event, LinkLost):  # the heartbeat monitor's view: logged; the loop's watchdog decides
            log.warning("link monitor: %s", event)

    def _on_radio_status(self, msg: MAVLinkMessage) -> None:
        conn, before = self._conn, self.radio.verdict
        if conn is not None and self.radio.handle(msg, conn.now(), conn.outbox.link_bytes) is not None and before is None:
            log.error("%s", self.radio.verdict)

    def _check_radio(self, t_s: float) -> None:
        """A saturated radio (`gcs.link.radio`) ends the flight once: LinkSaturated, abort_land, `link_lost`."""
        if self.radio.verdict is not None and not self._radio_reported and not self.supervisor.done:
            self._radio_reported = True
            self.supervisor.handle(ev.LinkSaturated(t_s, self.radio.verdict))

    def _on_rejected(self, command: ev.Command, name: str, result: str) -> None:
        self.supervisor.handle(ev.CommandRejected(self.runner.stats.mission_time_s, name, result))

    def operator(self, action: str) -> str:
        """The operator's LAND or HOLD (live view): `OperatorAbort`, as the first Ctrl-C; HOLD also stops
        the planner's setpoints and commands and asks the autopilot to hold position once, as when a
        pilot takes over. Returns what happens; raises RuntimeError once the mission is over."""
        if self.runner.done:
            msg = "the mission is already over"
            raise RuntimeError(msg)
        t = self.runner.stats.mission_time_s
        if action == "land":
            self.supervisor.handle(ev.OperatorAbort(t, "operator abort (live view LAND)"))
            return "abort: the vehicle lands"
        self.supervisor.handle(ev.OperatorAbort(t, "operator hold (live view HOLD): the autopilot holds position"))
        self._operator_hold = True
        return "hold: the GCS stopped its setpoints; the autopilot holds position"

    def _link_time(self) -> float:
        """The events' clock: the link watchdog's (vehicle time in lockstep, the loop's clock otherwise)."""
        return self._clock.link_time() if self._clock is not None else asyncio.get_running_loop().time()

    async def close(self) -> None:
        if self._stall_watch is not None:
            self._stall_watch.stop()
        if self._executor is not None:
            await self._executor.aclose()
        await self.camera.close()
        if self._vehicle is not None:
            with contextlib.suppress(Exception):
                await self._vehicle.aclose()
        await self.events.aclose(self.runner.fsm.abort_kind, self.runner.fsm.abort_reason)
        if self._conn is not None:
            if self._clock is not None:
                with contextlib.suppress(Exception):
                    self._clock.release()
            await self._conn.aclose()
        if self.sim is not None:
            await self.sim.aclose()
        self.outputs.close()

    # ---------------------------------------------------------------------------- preflight
    async def preflight(self) -> bool:
        """Link, parameters, gripper, camera. False when the link never came up (exit 3)."""
        outcome = await VehiclePreflight(self.vehicle, self.clock, self.camera, self.m, self.profile, self.facts,
                                         self.log_dir, embedded=self.embedded,
                                         target_system=self.options.target_system, dry_run=self.dry_run,
                                         radio=self.radio).run()
        if outcome is not None:  # issue 25: a slow link's round trip (the MPC predicts over it), the estimate's error
            sync, g = self.camera.timesync, self.runner.guidance
            if sync is not None and sync.estimator.ready and sync.estimator.rtt_min_s > 0.05:
                g.loop_delay_s = sync.estimator.rtt_min_s
                self.runner.controllers.low_level.set_loop_delay(sync.estimator.rtt_min_s)
            g.estimate_accuracy_m = self.facts.pos_horiz_accuracy_m or self.facts.gps_h_acc_m or 0.0
        if outcome is None:
            return False
        if self.clock.stall is not None:  # a bounded lockstep wait ran out during preflight
            self._stall_reported = True
            self.supervisor.handle(ev.ClockStalled(outcome.t_s, self.clock.stall))
            return True
        target = self.vehicle.target
        self.events.vehicle_known((target.system_id, target.component_id),
                                  outcome.report.params.get(self.profile.param_name(ParamKey.OFFBOARD_LOSS_TIMEOUT)))
        if (refusal := self.camera.refusal()) is not None:
            self.supervisor.handle(ev.PreflightFailed(outcome.t_s, refusal))
        elif outcome.problems:
            self.supervisor.handle(ev.PreflightFailed(outcome.t_s, "; ".join(outcome.problems)))
        else:
            self.runner.preflight(outcome.report, outcome.t_s)
        if self.outputs.view is not None:
            self.outputs.view.preflight(outcome.report, self.runner.phase.value)
        return True

    # ---------------------------------------------------------------------------------- loop
    async def loop(self, progress: Progress) -> None:
        vehicle, clock = self.vehicle, self.clock
        executor = self._executor
        feed = TickFeed(vehicle, self.camera)
        dt_s = 1.0 / self.m.vehicle.control_rate_hz
        t_next = vehicle.state.t_s
        t_end: float | None = None
        tracker = vehicle.tracker
        watchdog = LinkWatchdog(self.m.timeouts.link_lost_s, tracker.heard, clock.link_time())
        while True:
            t_next = round((t_next + dt_s) / dt_s) * dt_s
            await clock.tick(t_next, dt_s)
            t_s = vehicle.state.t_s
            lost = watchdog.update(tracker.heard, clock.link_time())  # anything from the autopilot
            if (clock.link_lost or lost) and not self.supervisor.done:
                self.exit_link = True
                self.supervisor.handle(ev.LinkLost(t_s, max(watchdog.silent_s, watchdog.limit_s)))
            if clock.stall is not None and not self._stall_reported:
                self._stall_reported = True
                self.supervisor.handle(ev.ClockStalled(t_s, clock.stall))
            self._check_radio(t_s)
            out = self.supervisor.tick(feed.read())  # the runner's tick, or the safe action on a fault
            self.events.phase(out.phase.value)
            if out.yielded and executor is not None:
                executor.cancel_all()  # yield at once: no retried mode request or arm still in flight
            commands = out.commands
            if self._operator_hold:  # live view HOLD: the autopilot's hold, once; the planner's commands no more
                commands, self._hold_sent = ([] if self._hold_sent else [ev.Hold()]), True
            async with clock.sending():  # lockstep: setpoint and commands leave with the next grant
                if not self.exit_link and executor is not None:
                    executor.execute(commands)
                self.outputs.write(out)
            progress(out.phase.value, t_s)
            if self.supervisor.fallback_done:
                return
            if clock.link_lost and clock.lockstep is not None:
                return  # the simulator stopped echoing: no more vehicle time will come (issue 27)
            if out.done:
                if not self.embedded or out.phase is Phase.DONE:
                    return
                t_veh = clock.lockstep.t_s if clock.lockstep is not None else t_s
                t_end = t_end if t_end is not None else t_veh + _POST_ABORT_S
                if t_veh >= t_end:
                    return
            await self.camera.want(out.wants_frames)

    def watch_stalls(self, task: asyncio.Task[Any] | None) -> None:
        """Lockstep: cancel `task` (the run) when no vehicle time is granted for `LOCKSTEP_STALL_S`."""
        if self._clock is not None and self._clock.lockstep is not None and task is not None:
            self._stall_watch = StallWatch(self._clock.lockstep, task)

    def stall_reason(self) -> str | None:
        """Why the stall watch cancelled the run (None: it did not)."""
        return self._stall_watch.reason if self._stall_watch is not None else None

    async def stalled(self, reason: str) -> None:
        """The run stalled in lockstep: `lockstep_stalled`, then (airborne) HOLD and LAND, each bounded."""
        if self._stall_watch is not None:
            self._stall_watch.stop()
        self.clock.stall = self.clock.stall or reason  # the camera's reader is gone with the run: no frame waits
        with contextlib.suppress(Exception):  # ... and a simulator streaming to nobody would block on a full socket
            await asyncio.wait_for(self.camera.stop_stream(), 2.0)
        self._stall_reported = True
        self.supervisor.handle(ev.ClockStalled(self.runner.stats.mission_time_s, reason))
        if self._vehicle is not None and self._vehicle.state.armed:
            await self.emergency(f"lockstep stalled: {reason}")
            vehicle = self._vehicle
            with contextlib.suppress(Exception):  # the landing on granted time, so the log ends on the ground
                await self.clock.wait_vehicle(lambda: not vehicle.state.armed, self.m.timeouts.land_s)

    async def emergency(self, reason: str) -> None:
        """The IO layer itself failed: record the internal error, command HOLD, then LAND where the
        obstacles allow (DESIGN.md), each with the proxy's own ack/retry; never raises."""
        self.runner.fail(self.vehicle.state.t_s, reason)
        with contextlib.suppress(Exception):
            clock = self.clock
            await clock.while_advancing(self.vehicle.hold())
            t0 = self.vehicle.state.t_s
            await clock.wait_vehicle(lambda: self.vehicle.state.t_s - t0 >= 2.0, 2.5)
            if self.runner.landing_allowed(observation(self.vehicle.state)):
                await clock.while_advancing(self.vehicle.land())

    # ------------------------------------------------------------------------------ summary
    def summary(self) -> dict[str, Any]:
        """The summary JSON (DESIGN.md): simulator truth judged into the run's statistics, then
        `gcs.flight.summary.flight_summary` of the values."""
        r = self.runner
        judge = self.outputs.judge
        if judge is not None:
            est = r.descent.estimate_at_contact_m if r.perception.confirmed else None
            judge.judge(r.stats, self.m.payload.position_m, est)
        truth = judge is not None and self.sim is not None and self.sim.truth is not None
        out = flight_summary(r.stats, r.fsm.phases(r.stats.mission_time_s), finished=r.phase is Phase.DONE,
                             abort_reason=r.fsm.abort_reason, abort_kind=r.fsm.abort_kind,
                             wall_time_s=time.monotonic() - self.wall_start, log_dir=self.log_dir,
                             metrics_source="simulator_truth" if truth else "vehicle_estimate",
                             link=self._link_facts(), end=self._end_of_flight(), camera=self.camera.summary(),
                             dry_run=self.dry_run,
                             end_known=True if self.radio.verdict is not None and not self.exit_link else None)
        out.update(thrust_summary(r.controllers, self.m))  # the vehicle as measured in flight (issue 25)
        return out

    def _link_facts(self) -> LinkFacts | None:
        conn = self._conn
        if conn is None:
            return None
        target = self._vehicle.target.system_id if self._vehicle is not None else None
        seq = conn.sequence
        return LinkFacts(messages_dropped=int(conn.stats.dropped),
                         messages_lost=seq.lost.get(target, 0) if target is not None else None,
                         downlink_loss_fraction=round(seq.loss_fraction(target), 4) if target is not None else None)

    def _end_of_flight(self) -> EndOfFlight | None:
        if self._vehicle is None:
            return None
        state, tracker = self._vehicle.state, self._vehicle.tracker
        return EndOfFlight(mode=state.mode.value, armed=bool(state.armed), estimator_resets=tracker.estimator_resets,
                           telemetry_rejected=sum(tracker.rejected.values()),
                           telemetry_last_rejection=tracker.last_rejection)
