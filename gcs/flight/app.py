"""`aerograsp run`: asyncio wiring of link, camera and the mission core under one TaskGroup.

The parts: `gcs.flight.flight.Flight` (one run's IO around the planner and its one-way tick),
`gcs.flight.lockstep` (the flight's clock), `gcs.flight.inputs` / `gcs.flight.outputs` (a tick's
inputs and its observers), `gcs.flight.executor` (planner commands -> vehicle), `gcs.flight.startup`
(preflight's queries), `gcs.flight.frame_feed` (the camera task over a `FrameSource`),
`gcs.flight.embedded` (what the GCS needs from an embedded simulator, as protocols),
`gcs.flight.summary` (the summary). This module runs them and writes the outputs.

Wire contract
-------------
* Without `--connect`: the bundled simulator runs in-process on the mission's `sim:` world; the
  composition root (`gcs.composition`) builds it and passes the factory in as `embedded`, so this
  module does not import the simulator. The GCS binds UDP on an ephemeral 127.0.0.1 port first and
  the simulator sends there (`udpout:`); the camera stream uses an ephemeral TCP port. Lockstep is the
  default (deterministic, faster than real time); `--speed X` paces the simulator at X times real time.
* With `--connect URL`: the same code flies PX4 SITL or a real vehicle in real time; the mission's
  world frame is then the autopilot's local ENU frame.
* Lockstep loop, per control tick of `1 / vehicle.control_rate_hz` vehicle seconds: grant the next tick
  (UG_SIM_LOCKSTEP), wait for its echo and for the camera frames it announces, feed frames and the
  newest telemetry to the planner, send the setpoint with the next grant (so it applies from this
  tick), and run discrete commands (arm, mode, gripper, land) as tasks with their own ack/retry.
* Ctrl-C (SIGINT): an OperatorAbort (the vehicle lands), the log is still written; a second Ctrl-C
  stops at once. Exit codes (`aerocommon.constants.ExitCode`): 0 success, 1 failed/aborted safely,
  2 bad input, 3 link failure.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import shutil
import signal
import sys
import time
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

from aerocommon.constants import ExitCode
from gcs.autopilot import PX4, AutopilotProfile
from gcs.flight.embedded import EmbeddedSimFactory
from gcs.flight.flight import Flight, Progress
from gcs.flight.options import RunOptions
from gcs.flightlog.summary import make_summary, write_summary
from gcs.link.errors import LinkError
from gcs.link.identity import IdentityError, identity_from_args
from gcs.mission.schema import Mission
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind

__all__ = ["fly", "run_mission"]

log = logging.getLogger(__name__)


def run_mission(mission: Mission, options: RunOptions, embedded: EmbeddedSimFactory | None = None, *,
                profile: AutopilotProfile = PX4, view_solids: list[dict[str, Any]] | None = None) -> int:
    """Entry from the composition root (`gcs.composition.run_main`): returns the exit code."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        return asyncio.run(fly(mission, options, embedded, profile=profile, view_solids=view_solids))
    except KeyboardInterrupt:
        return ExitCode.FAILED


def _progress_printer(lockstep: bool) -> tuple[Progress, Callable[[], None]]:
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


async def _supervised(name: str, coro: Coroutine[Any, Any, None], flight: Flight) -> None:
    """A background task that dies is a fault for the safety supervisor, not a torn-down TaskGroup."""
    try:
        await coro
    except asyncio.CancelledError:
        raise
    except Exception as exc:
        log.exception("task %s died", name)
        flight.supervisor.report_dead_task(name, exc)


def _abort(flight: Flight, reason: str) -> None:
    flight.supervisor.handle(ev.OperatorAbort(flight.runner.stats.mission_time_s, reason))


def _on_sigint(flight: Flight) -> Callable[[], None]:
    """SIGINT: the first is an operator abort (the vehicle lands), a second cancels the run at once."""
    interrupts = 0
    main = asyncio.current_task()

    def on_sigint() -> None:
        nonlocal interrupts
        interrupts += 1
        if interrupts == 1:
            _abort(flight, "operator abort (Ctrl-C)")
        elif main is not None:
            main.cancel()

    return on_sigint


async def _run(flight: Flight, progress: Progress) -> bool:
    """Open, preflight and fly under one TaskGroup (the camera feed beside the loop). False: no link."""
    await flight.open()
    flight.watch_stalls(asyncio.current_task())  # lockstep: a wait that grants no time ends the run (issue 27)
    link_ok = True
    async with asyncio.TaskGroup() as tg:
        feed = flight.camera.feed
        cam = tg.create_task(_supervised("camera feed", feed.run(), flight)) if feed is not None else None
        link_ok = await flight.preflight()
        if link_ok:
            try:
                await flight.loop(progress)
            except Exception as exc:  # outside the supervised tick (IO layer): still the safe action
                log.exception("control loop failed")
                await flight.emergency(f"{type(exc).__name__} in the control loop: {exc}")
        if cam is not None:
            cam.cancel()
    return link_ok


def _summary(flight: Flight, link_ok: bool, link_error: str | None = None) -> dict[str, Any]:
    """The flight's summary; never raises (a summary that fails is an internal error of its own)."""
    try:
        summary = flight.summary()
    except Exception as exc:
        log.exception("summary failed")
        r = flight.runner
        summary = make_summary(r.stats, phases=r.fsm.phases(r.stats.mission_time_s), finished=False,
                               aborted_reason=f"internal error while summarising: {exc}", log_dir=flight.log_dir,
                               abort_kind=AbortKind.INTERNAL_ERROR)
        summary["dry_run"] = flight.dry_run
    if not link_ok:
        summary["aborted_reason"] = link_error or "link failure: no heartbeat from the vehicle within 10 s"
        summary["abort_kind"] = AbortKind.LINK_LOST
        flight.events.log.write("abort", abort_kind=AbortKind.LINK_LOST, reason=summary["aborted_reason"])
    return summary


async def fly(mission: Mission, options: RunOptions, embedded: EmbeddedSimFactory | None = None, *,
              profile: AutopilotProfile = PX4, view_solids: list[dict[str, Any]] | None = None) -> int:
    """Fly the mission; write tlog, signals.csv, summary.json, plots; return the exit code.

    `embedded` builds the simulator when `options.connect` is None (from `gcs.composition`);
    `view_solids` are the simulator world's solids for the live view's map (`--view`).
    """
    if options.connect is None and embedded is None:
        print("aerograsp run: no embedded simulator to fly; give --connect URL", file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        identity_from_args(options.system_id, options.component_id, onboard=options.onboard)
    except IdentityError as exc:
        print(f"aerograsp run: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    flight = Flight(mission, options, embedded, profile=profile)
    view = None
    if options.view is not None:  # the live view (gcs.view), same loop
        from gcs.view.live import start_view

        if (view := await start_view(flight, mission, options.view or None, view_solids)) is None:
            flight.outputs.close()
            return ExitCode.BAD_INPUT
        flight.attach_view(view)
    shutil.copy(options.mission, flight.log_dir / "mission.yaml")
    loop = asyncio.get_running_loop()
    # no signal handlers on Windows' event loop (NotImplementedError) or off the main thread (RuntimeError): Ctrl-C then ends the process without the clean stop
    with contextlib.suppress(NotImplementedError, RuntimeError):
        loop.add_signal_handler(signal.SIGINT, _on_sigint(flight))
    progress, stop_progress = _progress_printer(flight.lockstep)
    link_ok, link_error = True, None
    try:
        link_ok = await _run(flight, progress)
    except asyncio.CancelledError:
        if (stall := flight.stall_reason()) is None:
            _abort(flight, "operator abort (second Ctrl-C)")
        else:  # the stall watch cancelled the run, not the operator: the safe action still runs
            if (task := asyncio.current_task()) is not None:
                task.uncancel()
            log.error("lockstep stalled: %s", stall)
            await flight.stalled(stall)
    except (LinkError, OSError) as exc:  # the link cannot open (or its device is gone): exit 3, a complete log
        link_ok, link_error = False, f"link failure: {exc}"
    finally:
        stop_progress()
        # none was added where the loop cannot (see above)
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.remove_signal_handler(signal.SIGINT)
        summary = _summary(flight, link_ok, link_error)
        await flight.close()
        if view is not None:
            await view.aclose(summary)
        write_summary(flight.log_dir / "summary.json", summary)
        if options.summary is not None:
            write_summary(Path(options.summary), summary)
    return _finish(flight, options, summary, link_ok)


def _finish(flight: Flight, options: RunOptions, summary: dict[str, Any], link_ok: bool) -> int:
    """Plots, the one-line verdict, the exit code."""
    if not options.no_plots and flight.connection is not None:  # a link that never opened: nothing to plot
        from gcs.flightlog.plots import draw_all

        draw_all(flight.log_dir)
    ok = bool(summary["success"])
    what = "dry run" if flight.dry_run else "mission"  # a dry run succeeds when the route was flown to the landing
    print(f"{what} {'succeeded' if ok else 'failed'}: {summary['aborted_reason'] or ''} log {flight.log_dir}",
          file=sys.stdout if ok else sys.stderr)
    if not link_ok or flight.exit_link or summary.get("abort_kind") == AbortKind.LINK_LOST:  # lost or saturated
        return ExitCode.LINK
    return ExitCode.OK if ok else ExitCode.FAILED
