"""`aerograsp view LOG_DIR [--speed X]`: replay a finished flight's signal table on the live page.

Reads what `aerograsp run` leaves in the log directory: `mission.yaml` (the map: obstacles, prior,
drop-off; the simulator's solids from its `sim:` section), `signals.csv` (the path and the plots,
paced at X times vehicle time), `events.jsonl` (the autopilot's STATUSTEXT, mode changes, command acks,
if present; paced with the rows) and `summary.json` (the abort reason and the outcome, if present).
The page is read-only (no control). Ctrl-C ends it. `main(args)` builds `ViewOptions` from the parsed
command line once; `view(options)` serves.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from aerocommon.constants import ExitCode
from gcs.view.feed import ViewFeed
from gcs.view.scene import scene_from_mission, solids_from_sim_section

__all__ = ["EVENTS_FILE", "ReplayData", "ViewOptions", "load_events", "load_log", "main", "replay_rows", "view"]

EVENTS_FILE = "events.jsonl"  # gcs.flight.event_log.EVENT_LOG_NAME (gcs.view does not import gcs.flight)


class ReplayData:
    """One flight log, loaded: the scene, the rows (dicts in COLUMNS order), the summary and the event-log
    records as (vehicle time, record), in the log's order."""

    def __init__(self, scene: dict[str, Any], rows: list[dict[str, Any]], summary: dict[str, Any] | None,
                 events: list[tuple[float, dict[str, Any]]] | None = None) -> None:
        self.scene, self.rows, self.summary = scene, rows, summary
        self.events = events or []


def load_events(path: Path, rows: list[dict[str, Any]]) -> list[tuple[float, dict[str, Any]]]:
    """events.jsonl's records with their vehicle time ([] without the file; unreadable lines are skipped).

    The event log's clock is vehicle time in lockstep only; the first phase it logged, and the first
    row in that phase, give the offset to the signal table's vehicle time (0 without a phase).
    """
    records: list[dict[str, Any]] = []
    with contextlib.suppress(OSError, UnicodeDecodeError):
        for line in path.read_text(encoding="utf-8").splitlines():
            with contextlib.suppress(json.JSONDecodeError):
                rec = json.loads(line)
                if isinstance(rec, dict) and isinstance(rec.get("t_s"), int | float):
                    records.append(rec)
    offset = 0.0
    first = next((r for r in records if r.get("kind") == "phase"), None)
    if first is not None:
        row = next((r for r in rows if r.get("phase") == first.get("name")), None)
        if row is not None and math.isfinite(row["t_s"]):
            offset = row["t_s"] - first["t_s"]
    return [(float(r["t_s"]) + offset, r) for r in records]


def load_log(log_dir: Path) -> ReplayData:
    """Load a log directory. Raises ValueError naming the file when something is missing or broken."""
    from gcs.flightlog.signals import read_signals
    from gcs.mission.schema import load_mission

    log_dir = Path(log_dir)
    mission_file, signals_file = log_dir / "mission.yaml", log_dir / "signals.csv"
    for f in (mission_file, signals_file):
        if not f.is_file():
            msg = f"{f}: not found (is {log_dir} a flight log directory from `aerograsp run`?)"
            raise ValueError(msg)
    mission = load_mission(mission_file)
    raw = yaml.safe_load(mission_file.read_text(encoding="utf-8")) or {}
    solids = solids_from_sim_section(raw.get("sim") if isinstance(raw, dict) else None)
    try:
        cols = read_signals(signals_file)
    except (StopIteration, ValueError) as exc:
        msg = f"{signals_file}: unreadable signal table ({exc or 'empty'})"
        raise ValueError(msg) from exc
    names = list(cols)
    n = len(cols["t_s"]) if "t_s" in cols else 0
    if n == 0:
        msg = f"{signals_file}: no rows"
        raise ValueError(msg)
    lists = [cols[k].tolist() for k in names]
    rows = [dict(zip(names, vals, strict=True)) for vals in zip(*lists, strict=True)]
    summary = None
    with contextlib.suppress(OSError, json.JSONDecodeError):
        summary = json.loads((log_dir / "summary.json").read_text(encoding="utf-8"))
    return ReplayData(scene_from_mission(mission, solids, live=False), rows, summary,
                      load_events(log_dir / EVENTS_FILE, rows))


async def replay_rows(feed: ViewFeed, data: ReplayData, speed: float,
                      clock: Callable[[], float] = time.monotonic, tick_s: float = 0.02) -> None:
    """Push the rows and the events into the feed at `speed` times vehicle time, then mark the feed done."""
    reason = (data.summary or {}).get("aborted_reason")
    t0 = data.rows[0]["t_s"]
    start = clock()
    i, n = 0, len(data.rows)
    events, j = data.events, 0

    def events_until(t_s: float) -> None:  # in time order with the rows
        nonlocal j
        while j < len(events) and events[j][0] <= t_s:
            feed.push_event(events[j][1], events[j][0])
            j += 1

    while i < n:
        t_now = t0 + (clock() - start) * speed
        while i < n and not (data.rows[i]["t_s"] > t_now):  # NaN times are pushed at once
            events_until(data.rows[i]["t_s"])
            feed.push_row(data.rows[i], reason)
            i += 1
        events_until(t_now)
        await asyncio.sleep(tick_s)
    events_until(math.inf)  # after the last row: the landing's words, say
    feed.finish(data.summary)


@dataclass(frozen=True)
class ViewOptions:
    """The typed `view` command line."""

    log_dir: Path
    speed: float = 1.0  # X times vehicle time, > 0
    listen: str | None = None  # HOST:PORT (default 127.0.0.1:8765)

    @classmethod
    def from_namespace(cls, ns: argparse.Namespace) -> ViewOptions:
        return cls(log_dir=Path(ns.log_dir), speed=float(ns.speed), listen=ns.listen)


def main(args: argparse.Namespace) -> ExitCode:
    """The `aerograsp view` handler (`gcs.cli.HANDLERS`): typed options, then `view`."""
    return view(ViewOptions.from_namespace(args))


def view(options: ViewOptions) -> ExitCode:
    """Serve the replay of `options.log_dir` until Ctrl-C; the exit code."""
    from gcs.view.server import ViewError, ViewServer, parse_listen

    speed = options.speed
    if not (math.isfinite(speed) and speed > 0):
        print(f"aerograsp view: --speed must be > 0 (got {speed})", file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        data = load_log(options.log_dir)
        host, port = parse_listen(options.listen)
    except (ValueError, ViewError) as exc:
        print(f"aerograsp view: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT

    async def serve() -> ExitCode:
        feed = ViewFeed(scene=data.scene)
        server = ViewServer(feed, host, port)
        try:
            await server.start()
        except ViewError as exc:
            print(f"aerograsp view: {exc}", file=sys.stderr)
            return ExitCode.BAD_INPUT
        print(server.banner(), flush=True)
        print(f"replaying {options.log_dir} at {speed:g}x ({data.rows[-1]['t_s'] - data.rows[0]['t_s']:.1f} s of "
              "flight); Ctrl-C to stop", flush=True)
        try:
            await replay_rows(feed, data, speed)
            print("replay finished; the page stays up until Ctrl-C", flush=True)
            await asyncio.Event().wait()
        finally:
            await server.aclose(flush_s=0.0)
        return ExitCode.OK

    try:
        return asyncio.run(serve())
    except KeyboardInterrupt:
        return ExitCode.OK
