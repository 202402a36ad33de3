"""The flight's side of the live view: one object the app holds, so its hooks stay one line each.

The app calls `row(...)` from its signal-table callback (every control tick), `frame(...)` for each
camera frame it feeds to perception, `mpc(...)` after an MPC solve and `preflight(...)` once; all
are O(1) (references into the feed). The server reads the feed at its own rate in the same loop.
`control` is the app's operator hook (the Ctrl-C path); the view never touches the vehicle itself.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from gcs.view.feed import ViewFeed
from gcs.view.scene import scene_from_mission
from gcs.view.server import ViewServer, parse_listen

__all__ = ["LiveView", "link_health"]


def link_health(conn: Any) -> dict[str, Any]:
    """Link counters for the page: heartbeat age (wall clock), losses, dropped frames. IO edge: duck-typed."""
    out: dict[str, Any] = {}
    try:
        st = conn.stats
    except AttributeError:
        return out
    mon = getattr(conn, "monitor", None)
    last = getattr(mon, "last_heartbeat_t_s", None)
    now = getattr(conn, "now", None)
    if last is not None and callable(now) and math.isfinite(float(last)):
        out["heartbeat_age_s"] = max(float(now()) - float(last), 0.0)
    out["link_up"] = bool(getattr(conn, "link_up", False))
    out["heartbeats_rx"] = st.peer_heartbeats
    out["link_losses"] = st.link_losses
    out["dropped_frames"] = st.dropped
    out["bad_crc_or_id"] = st.bad_frames
    out["tx_dropped"] = st.tx_dropped
    out["rx_messages"] = st.rx_messages
    out["tx_messages"] = st.tx_messages
    return out


class LiveView:
    """Feed + server for one flight.

    Args:
        mission: the validated mission (the map's static layer).
        listen: `--view`'s HOST:PORT text (None: 127.0.0.1:8765).
        control: action ("hold" | "land") -> message; the app's operator-abort path.
        solids: the simulator's solids (composition root; None on a real vehicle).
        link_stats: callable -> link counters (see link_health).
    """

    def __init__(self, mission: Any, listen: str | None, control: Callable[[str], str] | None, *,
                 solids: list[dict[str, Any]] | None = None,
                 link_stats: Callable[[], Mapping[str, Any]] | None = None, token: str | None = None) -> None:
        host, port = parse_listen(listen)
        self.feed = ViewFeed(scene=scene_from_mission(mission, solids, live=True, control=control is not None),
                             link_stats=link_stats)
        self.server = ViewServer(self.feed, host, port, control=control, token=token)

    async def start(self, announce: Callable[[str], None] | None = None) -> None:
        """Listen (raises gcs.view.server.ViewError) and print the URL and the token (stdout, flushed)."""
        await self.server.start()
        if announce is not None:
            announce(self.server.banner())
        else:
            print(self.server.banner(), flush=True)

    # ------------------------------------------------------------------------- hot-path hooks
    def row(self, row: Mapping[str, Any], abort_reason: str | None = None) -> None:
        self.feed.push_row(row, abort_reason)

    def frame(self, frame: Any, records: Sequence[Any] = ()) -> None:
        self.feed.push_frame(frame.t_s, frame.seq, frame.rgb, records)

    def mpc(self, t_s: float, predicted_states: Any) -> None:
        self.feed.push_mpc(t_s, predicted_states)

    def preflight(self, report: Any, verdict: str | None = None) -> None:
        """The preflight report (a dataclass or mapping) and the FSM's verdict."""
        data = dataclasses.asdict(report) if dataclasses.is_dataclass(report) and not isinstance(report, type) \
            else dict(report)
        flat: dict[str, Any] = {}
        for k, v in data.items():
            if isinstance(v, Mapping):
                flat.update({f"{k2}": v2 for k2, v2 in v.items()})
            else:
                flat[k] = v
        if verdict is not None:
            flat["verdict"] = verdict
        self.feed.set_preflight(flat)

    async def aclose(self, summary: Mapping[str, Any] | None = None) -> None:
        """The flight is over: show the outcome, let the browsers read it, stop listening."""
        self.feed.finish(summary)
        await self.server.aclose(flush_s=0.5)


def attach(flight: Any, listen: str | None, solids: list[dict[str, Any]] | None = None) -> LiveView:
    """A LiveView wired to a `gcs.flight.flight.Flight`: its operator commands take the Ctrl-C path.

    LAND: `OperatorAbort` to the runner, exactly what the first Ctrl-C does (abort_land: the vehicle
    lands, the log is written, exit 1). HOLD: the same abort, and the flight stops sending the
    runner's setpoints and commands and asks the autopilot to hold position once (`flight.operator_hold`),
    as when a pilot takes over; the run ends when the abort phase times out or the vehicle lands.
    """
    from gcs.planner import events as ev

    def control(action: str) -> str:
        runner = flight.runner
        if runner.done:
            msg = "the mission is already over"
            raise RuntimeError(msg)
        t = runner.stats.mission_time_s
        if action == "land":
            runner.handle(ev.OperatorAbort(t, "operator abort (live view LAND)"))
            return "abort: the vehicle lands"
        runner.handle(ev.OperatorAbort(t, "operator hold (live view HOLD): the autopilot holds position"))
        flight.operator_hold = True
        return "hold: the GCS stopped its setpoints; the autopilot holds position"

    view = LiveView(flight.m, listen, control, solids=solids, link_stats=lambda: _flight_link(flight))
    flight.view = view
    # the MPC's predicted horizon: the solver's own result, observed as it returns (a reference, O(1))
    mpc = flight.runner.mpc
    solve = mpc.solve

    def observed_solve(x0: Any, params: Any, t_s: float) -> Any:
        res = solve(x0, params, t_s)
        view.mpc(res.t_s, res.X)
        return res

    mpc.solve = observed_solve
    return view


def _flight_link(flight: Any) -> Mapping[str, Any]:
    conn = getattr(flight, "_conn", None)
    return link_health(conn) if conn is not None else {}


def mark_operator_abort(summary: dict[str, Any]) -> None:
    """`abort_kind: operator` for an operator abort, where the summary does not classify aborts itself."""
    reason = summary.get("aborted_reason") or ""
    if summary.get("abort_kind") is None and reason.startswith("operator "):
        summary["abort_kind"] = "operator"
    summary.setdefault("abort_kind", None)


async def start_view(flight: Any, args: Any) -> LiveView | None:
    """`aerograsp run --view`: attach and start; None (after saying why on stderr) if it cannot listen."""
    import sys

    from gcs.view.server import ViewError

    try:
        view = attach(flight, args.view or None, getattr(args, "view_solids", None))
        await view.start()
    except ViewError as exc:
        print(f"aerograsp run: {exc}", file=sys.stderr)
        flight.view = None
        return None
    return view
