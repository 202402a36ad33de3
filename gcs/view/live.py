"""The flight's side of the live view: an observer of the ticks, and the operator's two buttons.

`LiveView` is what a flight shows (`gcs.flight.outputs.TickView`): `row(...)` every control tick,
`frame(...)` for each perceived camera frame, `mpc(...)` for the MPC's prediction of a solve,
`preflight(...)` once and `event(...)` for each record of the flight's event log (STATUSTEXT, mode
changes and who made them, command acks); all are O(1) (references into the feed). The server reads the feed at its own
rate in the same loop. The page's LAND / HOLD go to the flight's `operator(action)` (the Ctrl-C path);
the view never touches the vehicle or the planner itself.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from gcs.link import MavConnection
from gcs.mission.schema import Mission
from gcs.perception import CameraFrame, DetectionRecord
from gcs.planner.observation import PreflightReport
from gcs.view.feed import ViewFeed
from gcs.view.scene import scene_from_mission
from gcs.view.server import ViewError, ViewServer, parse_listen

__all__ = ["FlightControls", "LiveView", "link_health", "start_view"]


class FlightControls(Protocol):
    """What the live view asks of a flight (`gcs.flight.flight.Flight` is one)."""

    @property
    def connection(self) -> MavConnection | None:
        """The link, once open."""
        ...

    def operator(self, action: str) -> str:
        """The operator's "land" or "hold": what happens now (RuntimeError once the mission is over)."""
        ...


def link_health(conn: MavConnection) -> dict[str, Any]:
    """Link counters for the page: heartbeat age (wall clock), losses, dropped frames."""
    st = conn.stats
    out: dict[str, Any] = {}
    last = conn.monitor.last_heartbeat_t_s if conn.monitor is not None else None
    if last is not None and math.isfinite(last):
        out["heartbeat_age_s"] = max(conn.now() - last, 0.0)
    out["link_up"] = conn.link_up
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
        control: action ("hold" | "land") -> message; the flight's operator path.
        solids: the simulator's solids (composition root; None on a real vehicle).
        link_stats: callable -> link counters (see link_health).
    """

    def __init__(self, mission: Mission, listen: str | None, control: Callable[[str], str] | None, *,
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

    def frame(self, frame: CameraFrame, records: Sequence[DetectionRecord] = ()) -> None:
        self.feed.push_frame(frame.t_s, frame.seq, frame.rgb, records)

    def mpc(self, t_s: float, predicted_states: NDArray[np.float64]) -> None:
        self.feed.push_mpc(t_s, predicted_states)

    def event(self, record: Mapping[str, Any]) -> None:
        self.feed.push_event(record)

    def preflight(self, report: PreflightReport, verdict: str | None = None) -> None:
        """The preflight report and the FSM's verdict (its parameters flattened beside the other fields)."""
        flat: dict[str, Any] = {}
        for k, v in dataclasses.asdict(report).items():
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


async def start_view(flight: FlightControls, mission: Mission, listen: str | None,
                     solids: list[dict[str, Any]] | None = None) -> LiveView | None:
    """`aerograsp run --view`: a LiveView whose LAND/HOLD take the flight's operator path, listening;
    None (after saying why on stderr) if it cannot listen."""

    def link_stats() -> Mapping[str, Any]:
        conn = flight.connection
        return link_health(conn) if conn is not None else {}

    try:
        view = LiveView(mission, listen, flight.operator, solids=solids, link_stats=link_stats)
        await view.start()
    except ViewError as exc:
        print(f"aerograsp run: {exc}", file=sys.stderr)
        return None
    return view
