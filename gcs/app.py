"""`aerograsp run`: asyncio wiring of link, camera and the mission core under one TaskGroup.

Wire contract
-------------
* Without `--connect`: the bundled simulator (`hil_sim.server.SimServer`) runs in-process on the
  mission's `sim:` world. The GCS binds UDP on an ephemeral 127.0.0.1 port first and the simulator
  sends there (`udpout:`); the camera stream uses an ephemeral TCP port. Lockstep is the default
  (deterministic, faster than real time); `--speed X` paces the simulator at X times real time.
* With `--connect URL`: the same code flies PX4 SITL or a real vehicle in real time; the mission's
  world frame is then the autopilot's local ENU frame.
* Lockstep loop, per control tick of `1 / vehicle.control_rate_hz` vehicle seconds: grant the next tick
  (UG_SIM_LOCKSTEP), wait for its echo and for the camera frames it announces, feed frames and the
  newest telemetry to `MissionRunner.step`, send the setpoint at once (so it applies from this tick),
  and run discrete commands (arm, mode, gripper, land) as tasks with their own ack/retry.
* Ctrl-C (SIGINT): an OperatorAbort (the vehicle lands), the log is still written; a second Ctrl-C
  stops at once. Exit codes: 0 success, 1 failed/aborted safely, 2 bad input, 3 link failure.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import datetime as dt
import logging
import math
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any

from gcs.flightlog.signals import SignalWriter
from gcs.flightlog.summary import make_summary, write_summary
from gcs.mission import events as ev
from gcs.mission.build import mpc_config
from gcs.mission.fsm import Phase
from gcs.mission.observation import Observation, PreflightReport
from gcs.mission.runner import MissionRunner
from gcs.mission.schema import Mission

__all__ = ["fly", "run_mission"]

log = logging.getLogger(__name__)
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_LINK = 0, 1, 2, 3
_POST_ABORT_S = 3.0  # keep simulating after an abort so the failsafe's safe state shows in the log


def run_mission(mission: Mission, args: argparse.Namespace) -> int:
    """Entry from `gcs.mission.commands.run_main`: returns the exit code."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        return asyncio.run(fly(mission, args))
    except KeyboardInterrupt:
        return EXIT_FAILED


def _observation(state: Any) -> Observation:
    g = state.gripper
    mode = state.mode.name if state.mode is not None else ""
    mode = {"AUTO_LAND": "LAND", "AUTO_LOITER": "HOLD"}.get(mode, mode)
    landed = None if state.landed_state == 0 else state.on_ground
    return Observation(
        t_s=state.t_s, position_m=tuple(float(v) for v in state.position_enu_m),
        velocity_m_s=tuple(float(v) for v in state.velocity_enu_m_s),
        q_wxyz=tuple(float(v) for v in state.q_enu_flu), yaw_rad=state.yaw_rad,
        yaw_rate_rad_s=float(state.body_rates_flu_rad_s[2]), armed=state.armed, mode=mode, landed=landed,
        force_n=g.force_n, force_t_s=g.t_s, beta=g.beta, gripper_state=int(g.state),
        payload_attached=g.payload_attached, payload_mass_kg=g.payload_mass_kg)


class _Flight:
    """One run: the connection, the optional embedded simulator and camera, the runner, the log."""

    def __init__(self, mission: Mission, args: argparse.Namespace) -> None:
        self.m = mission
        self.args = args
        self.embedded = args.connect is None
        # lockstep: the default for the embedded simulator; with --connect only on request (a bundled
        # simulator started separately with `aerograsp sim --lockstep`)
        self.lockstep = bool(getattr(args, "lockstep", False)) or (self.embedded and args.speed is None)
        stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
        self.log_dir = Path(args.log_dir) if args.log_dir is not None else Path("runs") / f"{stamp}-{mission.name}"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.signals = SignalWriter(self.log_dir / "signals.csv")
        self.srv: Any = None
        self.conn: Any = None
        self.vehicle: Any = None
        self.camera: Any = None
        self.frames: list[Any] = []
        self.frames_received = 0
        self.echo_t_us = 0
        self.echo_frames = 0
        self._echo = asyncio.Event()
        self._frame_evt = asyncio.Event()
        self.link_lost = False
        self.exit_link = False
        self.tasks: set[asyncio.Task[Any]] = set()
        self.wall_start = time.monotonic()
        cfg = mpc_config(mission)
        if self.lockstep:  # deterministic: no wall-clock cap inside the solver
            cfg = type(cfg).model_validate({**cfg.model_dump(), "solver": {**cfg.solver.model_dump(), "max_time_s": 5.0}})
        from gcs.mpc import TrajectoryMpc

        self.runner = MissionRunner(mission, mpc=TrajectoryMpc(cfg), on_row=self._on_row)
        self.contact_speed_truth: float | None = None

    # -------------------------------------------------------------------------------- logging
    def _on_row(self, row: dict[str, Any]) -> None:
        sim = self.srv.sim if self.srv is not None else None
        if sim is not None and self.m.sim.payload.enabled:
            (px, py, pz), _ = sim.payload_pose()
            row.update(payload_x_m=px, payload_y_m=py, payload_z_m=pz)
            if (self.contact_speed_truth is None and self.runner.zeta == 1 and sim.penetration_m > 0.0
                    and not sim.payload_attached):  # first touch of the payload (not the ground at home)
                self.contact_speed_truth = abs(sim.truth().velocity_m_s[2])
        self.signals.write(row)

    # -------------------------------------------------------------------------------- set-up
    async def open(self) -> None:
        from gcs.link import MavConnection
        from gcs.vehicle import Vehicle

        tlog = self.log_dir / "flight.tlog"
        if self.embedded:
            from hil_sim.server import SimServer

            self.conn = await MavConnection.open("udpin:127.0.0.1:0", tlog=tlog)
            port = self.conn.transport.local_address[1]
            from gcs.mission.build import sim_config

            self.srv = SimServer(sim_config(self.m), listen=[f"udpout:127.0.0.1:{port}"], lockstep=self.lockstep,
                                 speed=float(self.args.speed or 1.0), camera_port=0, seed=int(self.args.seed))
            await self.srv.start()
        else:
            self.conn = await MavConnection.open(self.args.connect, tlog=tlog)
        self.conn.start()
        self.conn.add_listener(self._on_lockstep, "UG_SIM_LOCKSTEP")
        self.conn.add_event_listener(self._on_link_event)
        self.vehicle = Vehicle(self.conn)
        from gcs.perception import CameraSourceError, SimCameraSource

        if self.srv is not None and self.srv.camera is not None:
            self.camera = SimCameraSource(port=self.srv.camera.port)
        elif not self.embedded and self.m.sim is not None:
            # a separately started bundled simulator: its camera stream on the default local port
            cam = SimCameraSource(connect_timeout_s=1.0)
            try:
                await cam.resume()
                self.camera = cam
            except CameraSourceError as exc:
                log.warning("no camera: %s", exc)

    def _on_lockstep(self, msg: Any) -> None:
        self.echo_t_us = max(self.echo_t_us, int(msg.time_usec))
        self.echo_frames = max(self.echo_frames, int(msg.camera_frames))
        self._echo.set()

    def _on_link_event(self, event: Any) -> None:
        from gcs.link import LinkLost

        if isinstance(event, LinkLost) and not self.lockstep:  # wall-clock monitor: real-time runs only
            self.link_lost = True

    async def close(self) -> None:
        for t in list(self.tasks):
            t.cancel()
        for t in list(self.tasks):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        if self.camera is not None:
            with contextlib.suppress(Exception):
                await self.camera.aclose()
        if self.vehicle is not None:
            with contextlib.suppress(Exception):
                await self.vehicle.aclose()
        if self.conn is not None:
            if self.lockstep:
                with contextlib.suppress(Exception):
                    self.conn.send(self.conn.mav.ug_sim_lockstep_encode(1, 1, 0, 0))
            await self.conn.aclose()
        if self.srv is not None:
            await self.srv.aclose()
        self.signals.close()

    # ------------------------------------------------------------------------------ time base
    async def advance(self, t_s: float) -> None:
        """Lockstep: grant vehicle time up to t_s and wait for the echo and its camera frames."""
        t_us = int(round(t_s * 1e6))
        for _ in range(50):  # re-send the grant if its echo got lost (UDP)
            self._echo.clear()
            self.conn.send(self.conn.mav.ug_sim_lockstep_encode(1, 1, t_us, 0))
            try:
                async with asyncio.timeout(1.0):
                    while self.echo_t_us < t_us:
                        self._echo.clear()
                        await self._echo.wait()
                break
            except TimeoutError:
                continue
        else:
            self.link_lost = True
            return
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(2.0):
                while self.camera is not None and self.camera.streaming and self.frames_received < self.echo_frames:
                    self._frame_evt.clear()
                    await self._frame_evt.wait()
        await asyncio.sleep(0)  # let the reader deliver telemetry queued with the echo

    async def camera_task(self) -> None:
        from gcs.perception import CameraSourceError

        try:
            while True:
                frame = await self.camera.read_frame()
                if frame is None:
                    return
                self.frames.append(frame)
                self.frames_received += 1
                self._frame_evt.set()
        except CameraSourceError as exc:
            log.warning("camera: %s", exc)

    # ------------------------------------------------------------------------------ commands
    def _spawn(self, coro: Any, name: str) -> None:
        async def guarded() -> None:
            from gcs.link import CommandError, LinkError

            try:
                await coro
            except CommandError as exc:
                # only a refused OFFBOARD ends the mission; other refusals are retried by the runner
                # (arming, landing) or harmless (a disarm before the land detector agrees)
                log.warning("%s refused: %s", name, exc)
                if name == "SetMode(OFFBOARD)":
                    self.runner.handle(ev.CommandRejected(self.runner.stats.mission_time_s, name, str(exc)))
            except LinkError as exc:
                log.warning("%s: %s", name, exc)

        task = asyncio.create_task(guarded(), name=name)
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)

    def execute(self, commands: list[ev.Command]) -> None:
        from aerocommon import frames
        from gcs.link.setpoints import Target, attitude_thrust_msg, velocity_enu_msg

        t_ms = int(self.vehicle.state.t_s * 1000)
        for c in commands:
            match c:
                case ev.VelocitySetpoint(velocity_m_s=v, yaw_rate_rad_s=r):
                    self.conn.send(velocity_enu_msg(self.conn.mav, Target(), t_ms, v, yaw_rate_rad_s=r))
                case ev.AttitudeThrustSetpoint(yaw_rad=yaw, thrust_normalized=thr):
                    q = frames.quat_from_yaw(yaw)
                    self.conn.send(attitude_thrust_msg(self.conn.mav, Target(), t_ms, q, min(max(thr, 0.0), 1.0)))
                case ev.Arm():
                    self._spawn(self.vehicle.arm(), "Arm")
                case ev.Disarm():
                    self._spawn(self.vehicle.disarm(), "Disarm")
                case ev.SetMode(mode=mode):
                    self._spawn(self.vehicle.set_mode(mode), f"SetMode({mode})")
                case ev.Land():
                    self._spawn(self.vehicle.land(), "Land")
                case ev.Hold():
                    self._spawn(self.vehicle.hold(), "Hold")
                case ev.GripperClose():
                    self._spawn(self.vehicle.gripper("close"), "GripperClose")
                case ev.GripperOpen():
                    self._spawn(self.vehicle.gripper("open"), "GripperOpen")

    # ---------------------------------------------------------------------------- preflight
    async def _while_advancing(self, coro: Any) -> Any:
        """Await a request; in lockstep keep granting time meanwhile (a simulator with link faults
        handles uplink messages only as vehicle time passes)."""
        if not self.lockstep:
            return await coro
        task = asyncio.ensure_future(coro)
        t = self.echo_t_us * 1e-6
        while not task.done():
            done, _ = await asyncio.wait({task}, timeout=0.02)
            if not done:
                t += 0.02
                await self.advance(t)
        return task.result()

    async def preflight(self) -> bool:
        """Link, parameters, gripper, camera. False when the link never came up (exit 3)."""
        from gcs.link import LinkError

        if self.lockstep:
            await self.advance(0.05)
        try:
            await self.vehicle.wait_connected(timeout_s=10.0)
        except LinkError:
            return False
        params: dict[str, float] = {}
        for name in ("COM_OF_LOSS_T", "MPC_THR_HOVER"):
            with contextlib.suppress(LinkError):
                params[name] = float((await self._while_advancing(self.vehicle.get_param(name))).value)
        from mavlink_dialect.codec import dialect

        for msg_id in (dialect.MAVLINK_MSG_ID_LOCAL_POSITION_NED, dialect.MAVLINK_MSG_ID_ATTITUDE_QUATERNION):
            with contextlib.suppress(Exception):  # best effort: faster pose telemetry for the force loop
                await self._while_advancing(self.vehicle.set_message_rate(msg_id, 100.0))
        camera_ok: bool | None = None
        if self.camera is not None:
            await self.camera.resume()
            t = self.vehicle.state.t_s
            for k in range(40):
                if self.frames_received:
                    break
                if self.lockstep:
                    await self.advance(t + 0.05 * (k + 1))
                else:
                    await asyncio.sleep(0.05)
            camera_ok = self.frames_received > 0
        elif self.embedded:
            camera_ok = False
        if self.lockstep:
            await self.advance(self.vehicle.state.t_s + 0.05)
        state = self.vehicle.state
        report = PreflightReport(link_ok=state.heartbeats > 0, params=params, gripper_state=int(state.gripper.state)
                                 if math.isfinite(state.gripper.t_s) else -1, camera_ok=camera_ok)
        self.runner.preflight(report, state.t_s)
        return True

    # ---------------------------------------------------------------------------------- loop
    def feed_frames(self) -> None:
        frames, self.frames = self.frames, []
        for f in frames:
            self.runner.on_frame(f)

    async def loop(self, progress: Any) -> None:
        dt_s = 1.0 / self.m.vehicle.control_rate_hz
        t_next = self.vehicle.state.t_s
        t_end: float | None = None
        last_hb, hb_t = self.vehicle.state.heartbeats, self.vehicle.state.t_s
        while True:
            t_next = round((t_next + dt_s) / dt_s) * dt_s
            if self.lockstep:
                await self.advance(t_next)
            else:
                await asyncio.sleep(dt_s / float(self.args.speed or 1.0))
            state = self.vehicle.state
            # link watchdog on vehicle time in lockstep (deterministic); the link's own monitor otherwise
            clock = self.echo_t_us * 1e-6 if self.lockstep else state.t_s
            if state.heartbeats != last_hb:
                last_hb, hb_t = state.heartbeats, clock
            silent = clock - hb_t
            if (self.link_lost or (self.lockstep and silent > self.m.timeouts.link_lost_s)) and not self.runner.done:
                self.exit_link = True
                self.runner.handle(ev.LinkLost(state.t_s, max(silent, self.m.timeouts.link_lost_s)))
            self.feed_frames()
            commands = self.runner.step(_observation(state))
            if not self.exit_link:
                self.execute(commands)
                for _ in range(3):  # let spawned command tasks send before the next grant (determinism)
                    await asyncio.sleep(0)
            progress(self.runner.phase.value, state.t_s)
            if self.runner.done:
                if not self.embedded or self.runner.phase is Phase.DONE:
                    return
                t_end = t_end if t_end is not None else clock + _POST_ABORT_S
                if clock >= t_end:
                    return
            if self.camera is not None:
                # render only while the payload can be in view: not above it (descend) or after the grasp
                want = self.runner.phase in (Phase.PREFLIGHT, Phase.APPROACH)
                if want != self.camera.streaming:
                    await (self.camera.resume() if want else self.camera.pause())

    # ------------------------------------------------------------------------------ summary
    def summary(self) -> dict[str, Any]:
        st = self.runner.stats
        st.wall_time_s = time.monotonic() - self.wall_start
        st.messages_dropped = int(self.conn.stats.dropped) if self.conn is not None else 0
        sim = self.srv.sim if self.srv is not None else None
        if sim is not None and self.m.sim.payload.enabled:
            truth_bottom = self.m.sim.payload.position_m
            st.payload_prior_error_m = math.dist(truth_bottom[:2], self.m.payload.position_m[:2])
            (px, py, _), _ = sim.payload_pose()
            if st.released_xy_m is not None:
                st.payload_final_xy_m = (px, py)
            est = self.runner.estimate_at_contact_m
            if est is not None and self.runner.perception.confirmed:
                centre = (truth_bottom[0], truth_bottom[1], truth_bottom[2] + 0.5 * self.m.sim.payload.height_m)
                st.payload_estimate_error_m = math.dist(est, centre)
            if self.contact_speed_truth is not None:
                st.contact_speed_m_s = self.contact_speed_truth
        if sim is not None:
            st.collisions = int(sim.collisions)
            if math.isfinite(sim.min_clearance_m):
                st.min_clearance_m = float(sim.min_clearance_m)
        reason = self.runner.fsm.abort_reason
        out = make_summary(st, phases=self.runner.fsm.phases(st.mission_time_s),
                           finished=self.runner.phase is Phase.DONE, aborted_reason=reason, log_dir=self.log_dir)
        out["final_mode"] = _observation(self.vehicle.state).mode if self.vehicle is not None else None
        out["armed_at_end"] = bool(self.vehicle.state.armed) if self.vehicle is not None else None
        return out


def _progress_printer(lockstep: bool) -> tuple[Any, Any]:
    """A progress callback (rich on a TTY, nothing when piped) and a stopper."""
    if not sys.stdout.isatty():
        return (lambda phase, t_s: None), (lambda: None)
    from rich.live import Live
    from rich.text import Text

    live = Live(Text(""), refresh_per_second=4, transient=True)
    live.start()
    t0 = time.monotonic()

    def update(phase: str, t_s: float) -> None:
        wall = time.monotonic() - t0
        rtf = t_s / wall if wall > 0 else 0.0
        live.update(Text(f"phase {phase:<10}  vehicle time {t_s:7.1f} s  real-time factor {rtf:5.2f}"
                         f"{'  (lockstep)' if lockstep else ''}"))

    return update, live.stop


async def fly(mission: Mission, args: argparse.Namespace) -> int:
    """Fly the mission; write tlog, signals.csv, summary.json, plots; return the exit code."""
    flight = _Flight(mission, args)
    shutil.copy(args.mission, flight.log_dir / "mission.yaml")
    loop = asyncio.get_running_loop()
    interrupts = 0
    main = asyncio.current_task()

    def on_sigint() -> None:
        nonlocal interrupts
        interrupts += 1
        if interrupts == 1:
            flight.runner.handle(ev.OperatorAbort(flight.runner.stats.mission_time_s, "operator abort (Ctrl-C)"))
        elif main is not None:
            main.cancel()

    with contextlib.suppress(NotImplementedError, RuntimeError):
        loop.add_signal_handler(signal.SIGINT, on_sigint)
    progress, stop_progress = _progress_printer(flight.lockstep)
    link_ok = True
    try:
        await flight.open()
        async with asyncio.TaskGroup() as tg:
            cam = tg.create_task(flight.camera_task()) if flight.camera is not None else None
            link_ok = await flight.preflight()
            if link_ok:
                await flight.loop(progress)
            if cam is not None:
                cam.cancel()
    except asyncio.CancelledError:
        flight.runner.handle(ev.OperatorAbort(flight.runner.stats.mission_time_s, "operator abort (second Ctrl-C)"))
    finally:
        stop_progress()
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.remove_signal_handler(signal.SIGINT)
        try:
            summary = flight.summary()
        except Exception as exc:
            log.exception("summary failed")
            summary = make_summary(flight.runner.stats, phases=flight.runner.fsm.phases(flight.runner.stats.mission_time_s),
                                   finished=False, aborted_reason=f"internal error while summarising: {exc}",
                                   log_dir=flight.log_dir)
        if not link_ok:
            summary["aborted_reason"] = "link failure: no heartbeat from the vehicle within 10 s"
        await flight.close()
        write_summary(flight.log_dir / "summary.json", summary)
        if args.summary is not None:
            write_summary(Path(args.summary), summary)
    if not args.no_plots:
        from gcs.flightlog.plots import draw_all

        draw_all(flight.log_dir)
    print(f"{'mission succeeded' if summary['success'] else 'mission failed'}: "
          f"{summary['aborted_reason'] or ''} log {flight.log_dir}", file=sys.stderr if not summary["success"] else sys.stdout)
    if not link_ok or flight.exit_link:
        return EXIT_LINK
    return EXIT_OK if summary["success"] else EXIT_FAILED
