"""`aerograsp run`: asyncio wiring of link, camera and the mission core under one TaskGroup.

The parts: `gcs.flight.flight.Flight` (one run's IO around the `MissionRunner`), `gcs.flight.lockstep`
(the lockstep clock), `gcs.flight.executor` (runner commands -> vehicle), `gcs.flight.frame_feed`
(the camera task over a `FrameSource`), `gcs.flight.embedded` (what the GCS needs from an embedded
simulator, as protocols). This module runs them and writes the outputs.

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
  newest telemetry to `MissionRunner.step`, send the setpoint at once (so it applies from this tick),
  and run discrete commands (arm, mode, gripper, land) as tasks with their own ack/retry.
* Ctrl-C (SIGINT): an OperatorAbort (the vehicle lands), the log is still written; a second Ctrl-C
  stops at once. Exit codes: 0 success, 1 failed/aborted safely, 2 bad input, 3 link failure.
"""

from __future__ import annotations

import argparse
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

from gcs.flight.embedded import EmbeddedSimFactory
from gcs.flight.flight import Flight, Progress
from gcs.flightlog.summary import make_summary, write_summary
from gcs.mission.schema import Mission
from gcs.planner import events as ev

__all__ = ["fly", "run_mission"]

log = logging.getLogger(__name__)
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_LINK = 0, 1, 2, 3


def run_mission(mission: Mission, args: argparse.Namespace, embedded: EmbeddedSimFactory | None = None) -> int:
    """Entry from the composition root (`gcs.composition.run_main`): returns the exit code."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        return asyncio.run(fly(mission, args, embedded))
    except KeyboardInterrupt:
        return EXIT_FAILED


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


async def fly(mission: Mission, args: argparse.Namespace, embedded: EmbeddedSimFactory | None = None) -> int:
    """Fly the mission; write tlog, signals.csv, summary.json, plots; return the exit code.

    `embedded` builds the simulator when `args.connect` is None (from `gcs.composition`).
    """
    if args.connect is None and embedded is None:
        print("aerograsp run: no embedded simulator to fly; give --connect URL", file=sys.stderr)
        return EXIT_BAD_INPUT
    flight = Flight(mission, args, embedded)
    view = None
    if getattr(args, "view", None) is not None:  # the live view (gcs.view), same loop
        from gcs.view.live import mark_operator_abort, start_view

        if (view := await start_view(flight, args)) is None:
            flight.signals.close()
            return EXIT_BAD_INPUT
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
            cam = tg.create_task(_supervised("camera feed", flight.feed.run(), flight)) \
                if flight.feed is not None else None
            link_ok = await flight.preflight()
            if link_ok:
                try:
                    await flight.loop(progress)
                except Exception as exc:  # outside the supervised tick (IO layer): still the safe action
                    log.exception("control loop failed")
                    await flight.emergency(f"{type(exc).__name__} in the control loop: {exc}")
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
                                   log_dir=flight.log_dir, abort_kind="internal_error")
        if not link_ok:
            summary["aborted_reason"] = "link failure: no heartbeat from the vehicle within 10 s"
            summary["abort_kind"] = "link_lost"
        await flight.close()
        if view is not None:
            mark_operator_abort(summary)
            await view.aclose(summary)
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
