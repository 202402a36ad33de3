"""The live view's data feed: sans-IO, no sockets, no clocks.

The flight pushes what it already produces (signal-table rows, the MPC's prediction, camera frames
with their detection records, preflight results, the event log's records); the web server pulls
decimated snapshots from it.

Hot-path contract: `push_row` runs once per control tick (100 Hz vehicle time) and does O(1) work:
it keeps a reference to the newest row and, every `1 / history_hz` vehicle seconds, appends one
short tuple to a bounded ring buffer. Everything costly (JSON, JPEG) happens on the reader's side,
at the reader's rate, and only while a browser is connected.

`push_event` (one events.jsonl record, gcs.flight.event_log) is O(1) too: one small dict appended.

Snapshot protocol (what `snapshot(cursor)` returns, JSON-ready; NaN becomes null):
  {"seq": last sample seq, "samples": [[seq, *SAMPLE_KEYS values], ...] newer than the cursor,
   "state": the newest row (subset), "events": [...] newer than the cursor, in arrival order,
   "mpc": {"t_s", "X": [[x, y, z], ...]} or null, "preflight": {...} or null, "done": bool}
Events (t_s: vehicle time; an event-log record's is the newest row's when it came, null before one):
  {t_s, phase, from, reason}: a phase change (no "kind"; reason: the abort's); the last has phase "end"
      with abort_kind and success;
  {t_s, "kind": "statustext", severity (MAV_SEVERITY name), text, system_id, component_id, complete};
  {t_s, "kind": "mode", mode, previous, by ("gcs" or the attribution's kind), cause, reason};
  {t_s, "kind": "command", command, result (MAV_RESULT name), reason (the autopilot's, for a denial)};
  {t_s, "kind": "foreign", what}: another station's command (or its ack) seen on the link.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.perception import DetectionRecord

__all__ = ["EVENT_KINDS", "SAMPLE_KEYS", "STATE_KEYS", "FrameRecord", "ViewCursor", "ViewFeed", "json_safe"]

# One decimated sample: what the map's path and the plots need.
SAMPLE_KEYS: tuple[str, ...] = (
    "t_s", "x_m", "y_m", "z_m", "yaw_rad", "vx_m_s", "vy_m_s", "vz_m_s",
    "cmd_vx_m_s", "cmd_vy_m_s", "cmd_vz_m_s", "f_m_n", "f_ref_n", "beta", "zeta", "mpc_solve_ms", "c_lock",
)
# The newest row's fields shown as text / markers (carrot, camera estimate, detection).
STATE_KEYS: tuple[str, ...] = (
    "t_s", "phase", "zeta", "c_lock", "x_m", "y_m", "z_m", "yaw_rad", "ref_x_m", "ref_y_m", "ref_z_m",
    "vis_x_m", "vis_y_m", "vis_z_m", "det_x_m", "det_y_m", "det_z_m", "f_m_n", "beta", "gripper_state",
    "payload_attached", "mass_est_kg", "mpc_status", "payload_x_m", "payload_y_m", "payload_z_m",
)

# The event-log kinds the page lists (phases come from the rows, the outcome from `finish`).
EVENT_KINDS = frozenset({"statustext", "mode", "command", "foreign"})


def json_safe(v: Any) -> Any:
    """A value JSON (and the browser's JSON.parse) accepts: non-finite floats become None."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, bool | int | str) or v is None:
        return v
    if isinstance(v, Mapping):
        return {str(k): json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_safe(x) for x in v]
    try:  # numpy scalars
        return json_safe(float(v))
    except (TypeError, ValueError):
        return str(v)


@dataclass(frozen=True, slots=True)
class FrameRecord:
    """The newest camera frame and what perception made of it (kept by reference, encoded by the reader)."""

    t_s: float
    seq: int
    rgb: NDArray[np.uint8]  # HxWx3; not copied on the hot path
    detections: tuple[Mapping[str, Any], ...]


@dataclass
class ViewCursor:
    """How far one reader (one browser connection) has read."""

    sample_seq: int = 0
    event_idx: int = 0
    frame_seq: int = -1
    mpc_t_s: float = -math.inf
    preflight_sent: bool = False


@dataclass
class ViewFeed:
    """Bounded, decimated store between the flight (writer) and the web server (reader).

    Args:
        history_hz: samples kept per vehicle second (the browser's plot/path resolution).
        max_samples: ring-buffer length (default: 30 min of flight at 20 Hz).
        max_log_events: event-log records kept (later ones are counted in `log_events_dropped`).
    """

    history_hz: float = 20.0
    max_samples: int = 36_000
    max_log_events: int = 2_000
    scene: dict[str, Any] = field(default_factory=dict)
    link_stats: Callable[[], Mapping[str, Any]] | None = None  # read by the server at its own rate
    samples: deque[tuple[Any, ...]] = field(init=False)
    events: list[dict[str, Any]] = field(init=False, default_factory=list)
    latest: Mapping[str, Any] | None = field(init=False, default=None)
    frame: FrameRecord | None = field(init=False, default=None)
    mpc: tuple[float, NDArray[np.float64]] | None = field(init=False, default=None)
    preflight: dict[str, Any] | None = field(init=False, default=None)
    done: bool = field(init=False, default=False)
    rows_seen: int = field(init=False, default=0)
    log_events: int = field(init=False, default=0)
    log_events_dropped: int = field(init=False, default=0)
    _seq: int = field(init=False, default=0)
    _t_next: float = field(init=False, default=-math.inf)
    _phase: str = field(init=False, default="")

    def __post_init__(self) -> None:
        if not self.history_hz > 0:
            msg = f"ViewFeed: history_hz must be > 0 (got {self.history_hz})"
            raise ValueError(msg)
        self.samples = deque(maxlen=self.max_samples)
        self._dt = 1.0 / self.history_hz

    # ------------------------------------------------------------------ writer side (hot path)
    def push_row(self, row: Mapping[str, Any], reason: str | None = None) -> None:
        """One signal-table row (gcs.flightlog.signals.COLUMNS). O(1): a reference, maybe one tuple.

        `reason` is the FSM's abort reason, attached to a phase change seen in this row.
        """
        self.rows_seen += 1
        self.latest = row
        phase = row.get("phase", "")
        changed = phase != self._phase
        if changed:
            self.events.append({"t_s": row.get("t_s"), "phase": phase, "from": self._phase or None,
                                "reason": reason if phase in ("abort_land", "aborted") else None})
            self._phase = phase
        t = row.get("t_s", 0.0)
        if t >= self._t_next - 1e-3 * self._dt or changed:  # a sample at every phase change, so transitions show on plots
            # next slot on the grid, so a late tick does not shift every later sample
            nxt = self._t_next + self._dt
            self._t_next = nxt if nxt > t else t + self._dt
            self._seq += 1
            g = row.get
            self.samples.append((self._seq, *[g(k) for k in SAMPLE_KEYS]))

    def push_event(self, record: Mapping[str, Any], t_s: float | None = None) -> None:
        """One event-log record (gcs.flight.event_log): kept if its kind is in EVENT_KINDS. O(1).

        `t_s` is its vehicle time (default: the newest row's, None before the first row); the record's
        own `t_s` is on the event log's clock, which is not vehicle time off lockstep.
        """
        if record.get("kind") not in EVENT_KINDS:
            return
        if self.log_events >= self.max_log_events:
            self.log_events_dropped += 1
            return
        self.log_events += 1
        if t_s is None and self.latest is not None:
            t_s = self.latest.get("t_s")
        entry = dict(record)
        entry.pop("wall_s", None)
        entry["t_s"] = t_s
        self.events.append(entry)

    def push_mpc(self, t_s: float, predicted_xyz: NDArray[np.float64]) -> None:
        """The newest MPC prediction (N+1 x >= 3, ENU); kept by reference."""
        self.mpc = (t_s, predicted_xyz)

    def push_frame(self, t_s: float, seq: int, rgb: NDArray[np.uint8],
                   detections: Sequence[DetectionRecord | Mapping[str, Any]] = ()) -> None:
        """The newest camera frame and its detection records (records or their rows as mappings)."""
        dets = tuple(d.as_row() if isinstance(d, DetectionRecord) else d for d in detections)
        self.frame = FrameRecord(t_s, seq, rgb, dets)

    def set_preflight(self, result: Mapping[str, Any]) -> None:
        self.preflight = dict(result)

    def finish(self, summary: Mapping[str, Any] | None = None) -> None:
        """The flight is over (the page shows it; replay ends)."""
        self.done = True
        if summary is not None:
            self.events.append({"t_s": summary.get("mission_time_s"), "phase": "end", "from": self._phase or None,
                                "reason": summary.get("aborted_reason"),
                                "abort_kind": summary.get("abort_kind"), "success": summary.get("success")})

    # ------------------------------------------------------------------------- reader side
    def snapshot(self, cursor: ViewCursor, max_samples: int = 4000) -> dict[str, Any]:
        """What a reader has not seen yet (advances the cursor). JSON-ready."""
        new: list[tuple[Any, ...]] = []
        if self.samples and self.samples[-1][0] > cursor.sample_seq:
            # walk back from the newest: a live reader only ever needs the tail
            for s in reversed(self.samples):
                if s[0] <= cursor.sample_seq or len(new) >= max_samples:
                    break
                new.append(s)
            new.reverse()
        if new:
            cursor.sample_seq = new[-1][0]
        events = self.events[cursor.event_idx:]
        cursor.event_idx = len(self.events)
        out: dict[str, Any] = {"type": "tick", "seq": cursor.sample_seq, "samples": json_safe(new),
                               "events": json_safe(events), "done": self.done, "rows_seen": self.rows_seen}
        latest = self.latest
        if latest is not None:
            out["state"] = json_safe({k: latest.get(k) for k in STATE_KEYS})
        if self.mpc is not None and self.mpc[0] != cursor.mpc_t_s:
            t, xs = self.mpc
            cursor.mpc_t_s = t
            out["mpc"] = {"t_s": json_safe(t), "X": json_safe([[float(p[0]), float(p[1]), float(p[2])] for p in xs])}
        if self.preflight is not None and not cursor.preflight_sent:
            cursor.preflight_sent = True
            out["preflight"] = json_safe(self.preflight)
        if self.link_stats is not None:
            out["link"] = json_safe(dict(self.link_stats()))
        return out

    def new_frame(self, cursor: ViewCursor) -> FrameRecord | None:
        """The newest frame if this reader has not had it yet (advances the cursor)."""
        f = self.frame
        if f is None or f.seq == cursor.frame_seq:
            return None
        cursor.frame_seq = f.seq
        return f
