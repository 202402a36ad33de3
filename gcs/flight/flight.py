"""One flight: the connection, the optional embedded simulator and camera, the runner and the log.

`Flight` owns the IO around the sans-IO `MissionRunner`: it opens the link (and starts the embedded
simulator the composition root built, if any), runs the preflight queries, then the control loop
on vehicle time (`LockstepClock` in lockstep, the autopilot's telemetry time otherwise), and
finally summarises the run. `gcs.flight.app.fly` drives it; see that module for the wire contract.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import datetime as dt
import json
import logging
import math
import sys
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any, TypeVar

from gcs.autopilot import PX4, AutopilotProfile
from gcs.flight.camera import FlightCamera
from gcs.flight.embedded import EmbeddedSim, EmbeddedSimFactory, TruthJudge
from gcs.flight.executor import CommandExecutor
from gcs.flight.frame_feed import FrameFeed
from gcs.flight.lockstep import LockstepClock, settle
from gcs.flight.preflight import FACT_TYPES, VEHICLE_PARAM_KEYS, VehicleFacts, anchor_offset, check_vehicle
from gcs.flight.summary import flight_summary
from gcs.flightlog.signals import SignalWriter
from gcs.link import LinkError, LinkEvent, LinkLost, LinkTimeout, MavConnection, UdpTransport
from gcs.link.signing_options import link_signing_options
from gcs.link.watchdog import LinkWatchdog
from gcs.mission.schema import Mission
from gcs.mpc import TrajectoryMpc
from gcs.planner import events as ev
from gcs.planner.build import mpc_config
from gcs.planner.fsm import Phase
from gcs.planner.observation import Observation, PreflightReport
from gcs.planner.runner import MissionRunner
from gcs.planner.supervisor import InputCheck, SafetySupervisor, StreamStamps
from gcs.vehicle.proxy import Vehicle
from gcs.vehicle.state import VehicleState
from mavlink_dialect.codec import dialect

__all__ = ["Flight", "Progress", "observation", "stream_stamps"]

log = logging.getLogger(__name__)
T = TypeVar("T")
Progress = Callable[[str, float], None]  # (phase, vehicle time [s])

_ANCHOR_SAMPLES = 20  # preflight: local positions averaged (one per 50 ms) to anchor the mission frame
_POST_ABORT_S = 3.0  # keep simulating after an abort so the failsafe's safe state shows in the log
_FRAME_WAIT_S = 30.0  # lockstep: longest wait for the frames an echo announced (a hang guard, never hit)
_REQUEST_STEP_S = 0.02  # lockstep: vehicle time granted per step while a request awaits its answer
_SETTLE_YIELDS = 6  # lockstep: loop turns after an echo, so tasks it woke (a retry, a HEARTBEAT) send first


def observation(state: VehicleState) -> Observation:
    """The runner's input from the vehicle proxy's state (ENU, SI)."""
    g = state.gripper
    p, v, q = state.position_enu_m, state.velocity_enu_m_s, state.q_enu_flu
    landed = None if state.landed_state == dialect.MAV_LANDED_STATE_UNDEFINED else state.on_ground
    return Observation(
        t_s=state.t_s, position_m=(float(p[0]), float(p[1]), float(p[2])),
        velocity_m_s=(float(v[0]), float(v[1]), float(v[2])),
        q_wxyz=(float(q[0]), float(q[1]), float(q[2]), float(q[3])), yaw_rad=state.yaw_rad,
        yaw_rate_rad_s=float(state.body_rates_flu_rad_s[2]), armed=state.armed, mode=state.mode, landed=landed,
        force_n=g.force_n, force_t_s=g.t_s, beta=g.beta, gripper_state=int(g.state),
        payload_attached=g.payload_attached, payload_mass_kg=g.payload_mass_kg)


def stream_stamps(state: VehicleState, camera_t_s: float = math.nan) -> StreamStamps:
    """The age inputs of the safety supervisor from the vehicle proxy's state."""
    return StreamStamps(position_t_s=state.position_t_s, attitude_t_s=state.attitude_t_s,
                        force_t_s=state.gripper.t_s, camera_t_s=camera_t_s)


# a test's fault injection: (observation, stamps) -> what the supervisor sees instead
FaultHook = Callable[[Observation, StreamStamps], tuple[Observation, StreamStamps]]


class Flight:
    """One run. `embedded` builds the simulator when flying without `--connect` (composition root)."""

    def __init__(self, mission: Mission, args: argparse.Namespace, embedded: EmbeddedSimFactory | None = None,
                 *, profile: AutopilotProfile = PX4) -> None:
        self.m = mission
        self.args = args
        self.profile = profile
        self.embedded = args.connect is None
        # lockstep: the default for the embedded simulator; with --connect only on request (a bundled
        # simulator started separately with `aerograsp sim --lockstep`)
        self.lockstep = bool(getattr(args, "lockstep", False)) or (self.embedded and args.speed is None)
        self.speed = float(args.speed or 1.0)
        stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
        self.log_dir = Path(args.log_dir) if args.log_dir is not None else Path("runs") / f"{stamp}-{mission.name}"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.signals = SignalWriter(self.log_dir / "signals.csv")
        self._sim_factory = embedded
        self.sim: EmbeddedSim | None = None
        self.judge: TruthJudge | None = None  # simulator truth, for the summary only
        self._conn: MavConnection | None = None
        self._vehicle: Vehicle | None = None
        self._executor: CommandExecutor | None = None
        self.clock: LockstepClock | None = None  # set in lockstep
        self.feed: FrameFeed | None = None  # set with a camera
        self.camera = FlightCamera(mission, args, self.log_dir)  # source, TIMESYNC, recording
        self.link_lost = False
        self.exit_link = False
        self.wall_start = time.monotonic()
        cfg = mpc_config(mission)
        if self.lockstep:  # deterministic: no wall-clock cap inside the solver
            cfg = type(cfg).model_validate({**cfg.model_dump(), "solver": {**cfg.solver.model_dump(), "max_time_s": 5.0}})
        self.runner = MissionRunner(mission, mpc=TrajectoryMpc(cfg), on_row=self._on_row)
        self.supervisor = SafetySupervisor(self.runner, InputCheck(camera=mission.sim is not None or embedded is not None))
        self.fault_hook: FaultHook | None = None
        self.facts = VehicleFacts()  # what preflight reads from telemetry
        self.camera_t_s = math.nan  # vehicle time by which the newest camera frame had arrived
        self._frames_seen = 0
        self.view: Any = None  # gcs.view.live.LiveView with --view (set by gcs.view.live.attach)
        self.operator_hold = self.hold_sent = False  # HOLD from the live view: stop commanding, the autopilot holds

    @property
    def conn(self) -> MavConnection:
        if self._conn is None:
            msg = "flight not open"
            raise RuntimeError(msg)
        return self._conn

    @property
    def conn_if_open(self) -> MavConnection | None:
        return self._conn

    @property
    def vehicle_if_open(self) -> Vehicle | None:
        return self._vehicle

    @property
    def vehicle(self) -> Vehicle:
        if self._vehicle is None:
            msg = "flight not open"
            raise RuntimeError(msg)
        return self._vehicle

    def _on_row(self, row: dict[str, Any]) -> None:
        if self.judge is not None:
            self.judge.on_row(row, force_mode=self.runner.zeta == 1)
        self.signals.write(row)
        if self.view is not None:
            self.view.row(row, self.runner.fsm.abort_reason)

    # -------------------------------------------------------------------------------- set-up
    async def open(self) -> None:
        tlog = self.log_dir / "flight.tlog"
        if self.embedded:
            if self._sim_factory is None:
                msg = "no embedded simulator to fly (give --connect URL, or run through gcs.composition)"
                raise ValueError(msg)
            # the embedded simulator got the same key (gcs.composition): signed end to end
            self._conn = conn = await MavConnection.open("udpin:127.0.0.1:0", tlog=tlog, **link_signing_options(self.args))
            transport = conn.transport
            if not isinstance(transport, UdpTransport):  # pragma: no cover - udpin: always is
                msg = f"udpin: gave a {type(transport).__name__}"
                raise TypeError(msg)
            port = transport.local_address[1]
            self.sim = self._sim_factory(send_to=f"udpout:127.0.0.1:{port}", lockstep=self.lockstep,
                                         speed=self.speed, seed=int(self.args.seed))
            self.judge = TruthJudge(self.sim)
            await self.sim.start()
        else:
            self._conn = conn = await MavConnection.open(self.args.connect, tlog=tlog, **link_signing_options(self.args))
        conn.start()
        if self.lockstep:
            self.clock = LockstepClock(conn)
        conn.add_event_listener(self._on_link_event)
        conn.add_listener(self.facts.handle, FACT_TYPES)
        self._vehicle = Vehicle(conn, profile=self.profile)
        self._executor = CommandExecutor(conn, self._vehicle, self._on_rejected,
                                         on_dead=self.supervisor.report_dead_task)
        await self._open_camera()

    async def _open_camera(self) -> None:
        await self.camera.open(self.conn, self.sim, embedded=self.embedded, lockstep=self.lockstep)
        self.feed = self.camera.feed
        check = getattr(getattr(self, "supervisor", None), "check", None)
        if check is not None and self.feed is None:
            check.camera = False  # no camera (`none`): nothing to go stale

    def _on_link_event(self, event: LinkEvent) -> None:
        if isinstance(event, LinkLost):  # the heartbeat monitor's view: logged; the loop's watchdog decides
            log.warning("link monitor: %s", event)

    def _link_clock(self) -> float:
        """The link watchdog's clock [s]: echoed vehicle time in lockstep, the loop's wall clock otherwise."""
        return self.clock.t_s if self.clock is not None else asyncio.get_running_loop().time()

    def _on_rejected(self, command: ev.Command, name: str, result: str) -> None:
        self.runner.handle(ev.CommandRejected(self.runner.stats.mission_time_s, name, result))

    async def close(self) -> None:
        if self._executor is not None:
            await self._executor.aclose()
        await self.camera.close()
        if self._vehicle is not None:
            with contextlib.suppress(Exception):
                await self._vehicle.aclose()
        if self._conn is not None:
            if self.clock is not None:
                with contextlib.suppress(Exception):
                    self.clock.release()
            await self._conn.aclose()
        if self.sim is not None:
            await self.sim.aclose()
        self.signals.close()

    # ------------------------------------------------------------------------------ time base
    async def advance(self, t_s: float) -> None:
        """Lockstep: grant vehicle time up to t_s and wait for the echo and its camera frames."""
        if self.clock is None:
            msg = "advance() needs the lockstep clock"
            raise RuntimeError(msg)
        self.camera.poll()  # TIMESYNC on vehicle time in lockstep (deterministic)
        if not await self.clock.grant(t_s):
            self.link_lost = True
            return
        if self.feed is not None:
            await self.feed.wait_for(self.clock.echo_frames, _FRAME_WAIT_S)
        # Telemetry queued with the echo is dispatched; what it woke (an answer's waiter, a vehicle-time
        # time-out and its retry, our HEARTBEAT) runs now, a fixed number of turns, never by wall time.
        await settle(_SETTLE_YIELDS)

    async def _while_advancing(self, request: Awaitable[T]) -> T:
        """Await a request; in lockstep grant time in fixed steps meanwhile (its time-outs and retries
        count vehicle time; a simulator with link faults handles uplink messages only as time passes).

        The answer is taken only after a grant's echo, never as soon as it happens to arrive: the
        number of grants before it is used is then the same on any machine (determinism).
        """
        if self.clock is None:
            return await request
        task = asyncio.ensure_future(request)
        await settle(_SETTLE_YIELDS)  # let it send
        t = self.clock.t_s
        while True:
            t += _REQUEST_STEP_S
            await self.advance(t)
            if task.done():
                return task.result()
            if self.link_lost:
                task.cancel()
                with contextlib.suppress(BaseException):
                    await task
                msg = "link lost (no lockstep echo) while waiting for an answer"
                raise LinkTimeout(msg)

    # ---------------------------------------------------------------------------- preflight
    async def preflight(self) -> bool:
        """Link, parameters, gripper, camera. False when the link never came up (exit 3)."""
        vehicle = self.vehicle
        if self.lockstep:
            await self.advance(0.05)
        try:  # the autopilot: the first HEARTBEAT with an autopilot type, or --target-system
            sysid, compid = await self._while_advancing(
                vehicle.discover(timeout_s=10.0, target_system=getattr(self.args, "target_system", None)))
        except LinkError:
            return False
        log.info("flying system %d component %d", sysid, compid)
        params: dict[str, float] = {}
        for name in (self.profile.param_name(k) for k in self.profile.preflight_params):
            with contextlib.suppress(LinkError):
                params[name] = float((await self._while_advancing(vehicle.get_param(name))).value)
        for msg_id, hz in ((dialect.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 100.0),
                           (dialect.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 100.0),
                           # ATTITUDE_QUATERNION at 100 Hz says what ATTITUDE does; the GCS flies on local
                           # position (GLOBAL_POSITION_INT stays in the log at 5 Hz): fewer messages a tick
                           (dialect.MAVLINK_MSG_ID_ATTITUDE, 0.0), (dialect.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 5.0)):
            with contextlib.suppress(Exception):  # best effort: faster pose telemetry for the force loop
                await self._while_advancing(vehicle.set_message_rate(msg_id, hz))
        camera_ok = await self.camera.preflight(self.advance if self.lockstep else None, vehicle.state.t_s,
                                                embedded=self.embedded)
        if self.lockstep:
            await self.advance(vehicle.state.t_s + 0.05)
        problems = await self._check_vehicle(params)
        state = vehicle.state
        report = PreflightReport(link_ok=state.heartbeats > 0, params=params, gripper_state=int(state.gripper.state)
                                 if math.isfinite(state.gripper.t_s) else -1, camera_ok=camera_ok)
        if (refusal := self.camera.refusal()) is not None:
            self.runner.handle(ev.PreflightFailed(state.t_s, refusal))
        elif problems:
            self.runner.handle(ev.PreflightFailed(state.t_s, "; ".join(problems)))
        else:
            self.runner.preflight(report, state.t_s)
        if self.view is not None:
            self.view.preflight(report, self.runner.phase.value)
        return True

    async def _wait_vehicle(self, ready: Callable[[], bool], timeout_s: float) -> None:
        """Let telemetry arrive (vehicle time in lockstep, wall time otherwise) until `ready()`."""
        t0 = self.vehicle.state.t_s
        for k in range(int(timeout_s / 0.05)):
            if ready():
                return
            if self.lockstep:
                await self.advance(t0 + 0.05 * (k + 1))
            else:
                await asyncio.sleep(0.05)

    async def _check_vehicle(self, params: dict[str, float]) -> list[str]:
        """Read the vehicle (failsafe actions, RC, estimator, battery), anchor the mission frame; print
        and log it all (LOG_DIR/preflight.json); return the problems that refuse the flight."""
        vehicle = self.vehicle
        for key in VEHICLE_PARAM_KEYS:
            with contextlib.suppress(LinkError, KeyError):
                name = self.profile.param_name(key)
                params[name] = float((await self._while_advancing(vehicle.get_param(name))).value)
        facts = self.facts
        await self._wait_vehicle(lambda: "SYS_STATUS" in facts.types or "ESTIMATOR_STATUS" in facts.types, 2.0)
        geodetic = self.m.frame.origin != "home"
        if geodetic:
            await self._wait_vehicle(lambda: vehicle.state.gps_origin is not None, 3.0)
        problems, lines = check_vehicle(facts, params, self.profile, datalink_action_required=not self.embedded)
        samples: list[tuple[float, float, float]] = []

        def sampled() -> bool:  # PX4's estimate is noisy per sample (EKF2: ~2 cm): anchor on a 1 s mean
            p = vehicle.state.local_position_enu_m
            if all(math.isfinite(float(c)) for c in p) and (not samples or vehicle.state.t_s > sample_t[0]):
                samples.append((float(p[0]), float(p[1]), float(p[2])))
                sample_t[0] = vehicle.state.t_s
            return len(samples) >= _ANCHOR_SAMPLES

        sample_t = [-math.inf]
        await self._wait_vehicle(sampled, 2.0)
        p0 = vehicle.state.local_position_enu_m
        local = (tuple(sum(c) / len(samples) for c in zip(*samples, strict=True)) if samples
                 else (float(p0[0]), float(p0[1]), float(p0[2])))
        anchor = anchor_offset(self.m, (local[0], local[1], local[2]), vehicle.state.gps_origin)
        if anchor.line:
            lines.append(anchor.line)
        if anchor.problem is not None:
            problems.append(anchor.problem)
        elif anchor.offset_enu_m is not None:
            vehicle.tracker.anchor(anchor.offset_enu_m)  # the one ENU boundary: from now on mission frame
        for line in lines:
            print(f"preflight: {line}", file=sys.stderr)
        for problem in problems:
            print(f"preflight REFUSED: {problem}", file=sys.stderr)
        record = {"target": [vehicle.target.system_id, vehicle.target.component_id],
                  "params": params, "facts": facts.as_dict(), "frame_offset_enu_m": anchor.offset_enu_m,
                  "gps_origin": vehicle.state.gps_origin, "lines": lines, "problems": problems}
        (self.log_dir / "preflight.json").write_text(json.dumps(record, indent=2, default=str) + "\n", encoding="utf-8")
        return problems

    # ---------------------------------------------------------------------------------- loop
    async def loop(self, progress: Progress) -> None:
        vehicle = self.vehicle
        dt_s = 1.0 / self.m.vehicle.control_rate_hz
        t_next = vehicle.state.t_s
        t_end: float | None = None
        tracker = vehicle.tracker
        watchdog = LinkWatchdog(self.m.timeouts.link_lost_s, tracker.heard, self._link_clock())
        while True:
            t_next = round((t_next + dt_s) / dt_s) * dt_s
            if self.lockstep:
                await self.advance(t_next)
            else:
                await asyncio.sleep(dt_s / self.speed)
            state = vehicle.state
            lost = watchdog.update(tracker.heard, self._link_clock())  # anything from the autopilot
            if (self.link_lost or lost) and not self.runner.done:
                self.exit_link = True
                self.runner.handle(ev.LinkLost(state.t_s, max(watchdog.silent_s, watchdog.limit_s)))
            try:
                self.camera.on_frames(self.runner, self.view)
            except Exception as exc:  # perception failing is an internal error like any other
                self.supervisor.report_dead_task("perception", exc)
            if self.feed is not None and self.feed.received != self._frames_seen:
                self._frames_seen, self.camera_t_s = self.feed.received, state.t_s  # a frame arrived by now
            pose = observation(state)
            self.camera.on_pose(self.runner, pose.t_s, pose.position_m, pose.q_wxyz)
            stamps = stream_stamps(state, self.camera_t_s)
            if self.fault_hook is not None:
                pose, stamps = self.fault_hook(pose, stamps)
            commands = self.supervisor.tick(pose, stamps)  # the runner's tick, or the safe action on a fault
            if self.runner.done and self.runner.fsm.abort_kind in ("pilot_takeover", "autopilot_failsafe") \
                    and self._executor is not None:
                self._executor.cancel_all()  # yield at once: no retried mode request or arm still in flight
            if self.operator_hold:  # live view HOLD: the autopilot's hold, once; the runner's commands no more
                commands, self.hold_sent = ([] if self.hold_sent else [ev.Hold()]), True
            if not self.exit_link and self._executor is not None:
                if self.clock is not None:
                    self.conn.hold_sends()  # setpoint and commands leave with the next grant, one datagram
                self._executor.execute(commands)
                await settle(3)  # let spawned command tasks send before the next grant (determinism)
            progress(self.runner.phase.value, state.t_s)
            if self.supervisor.fallback_done:
                return
            if self.runner.done:
                if not self.embedded or self.runner.phase is Phase.DONE:
                    return
                t_veh = self.clock.t_s if self.clock is not None else state.t_s
                t_end = t_end if t_end is not None else t_veh + _POST_ABORT_S
                if t_veh >= t_end:
                    return
            if self.feed is not None:
                # render only while the payload can be in view: not above it (descend, but for the look
                # hover beside it before the final descent) or after the grasp
                want = (self.runner.phase in (Phase.PREFLIGHT, Phase.APPROACH)
                        or (self.runner.phase is Phase.DESCEND and self.runner.look is not None))
                source = self.feed.source
                if want != source.streaming:
                    await (source.start() if want else source.stop())

    async def emergency(self, reason: str) -> None:
        """The IO layer itself failed: record the internal error, command HOLD, then LAND where the
        obstacles allow (DESIGN.md), each with the proxy's own ack/retry; never raises."""
        self.runner.fail(self.vehicle.state.t_s, reason)
        with contextlib.suppress(Exception):
            await self._while_advancing(self.vehicle.hold())
            t0 = self.vehicle.state.t_s
            await self._wait_vehicle(lambda: self.vehicle.state.t_s - t0 >= 2.0, 2.5)
            if self.runner.landing_allowed(observation(self.vehicle.state)):
                await self._while_advancing(self.vehicle.land())

    # ------------------------------------------------------------------------------ summary
    def summary(self) -> dict[str, Any]:
        """The summary JSON (DESIGN.md): `gcs.flight.summary`."""
        return flight_summary(self)
