"""The summary JSON of one flight (DESIGN.md's contract), from the runner's statistics, the link's
counters and the vehicle's last state; figures from simulator truth come from `TruthJudge`."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from gcs.flightlog.summary import make_summary
from gcs.planner.fsm import Phase

if TYPE_CHECKING:
    from gcs.flight.flight import Flight

__all__ = ["flight_summary"]


def flight_summary(f: Flight) -> dict[str, Any]:
    """The summary of `f` now (wall time up to this call)."""
    st = f.runner.stats
    st.wall_time_s = time.monotonic() - f.wall_start
    st.messages_dropped = int(f.conn_if_open.stats.dropped) if f.conn_if_open is not None else 0
    if f.judge is not None:
        est = f.runner.estimate_at_contact_m if f.runner.perception.confirmed else None
        f.judge.judge(st, f.m.payload.position_m, est)
    truth = f.judge is not None and f.sim is not None and f.sim.truth is not None
    out = make_summary(st, phases=f.runner.fsm.phases(st.mission_time_s),
                       finished=f.runner.phase is Phase.DONE, aborted_reason=f.runner.fsm.abort_reason,
                       log_dir=f.log_dir, abort_kind=f.runner.fsm.abort_kind,
                       metrics_source="simulator_truth" if truth else "vehicle_estimate")
    state = f.vehicle_if_open.state if f.vehicle_if_open is not None else None
    # After a link loss the vehicle's state at the end is unknown (its failsafe acts unseen): null,
    # never the stale last-seen mode; that one is `last_seen_mode`.
    known = state is not None and f.runner.fsm.abort_kind != "link_lost"
    out["final_mode"] = state.mode.value if known and state is not None else None
    out["armed_at_end"] = bool(state.armed) if known and state is not None else None
    out["last_seen_mode"] = state.mode.value if state is not None else None
    tracker = f.vehicle_if_open.tracker if f.vehicle_if_open is not None else None  # implausible values dropped
    # frames the vehicle sent that never arrived (its sequence-number gaps), and their share
    seq = f.conn_if_open.sequence if f.conn_if_open is not None else None
    target = f.vehicle_if_open.target.system_id if f.vehicle_if_open is not None else None
    out["messages_lost"] = seq.lost.get(target, 0) if seq is not None and target is not None else None
    out["downlink_loss_fraction"] = (round(seq.loss_fraction(target), 4)
                                     if seq is not None and target is not None else None)
    # the estimator's position resets the mission frame absorbed (ODOMETRY.reset_counter)
    out["estimator_resets"] = tracker.estimator_resets if tracker is not None else 0
    out["telemetry_rejected"] = sum(tracker.rejected.values()) if tracker is not None else 0
    out["telemetry_last_rejection"] = tracker.last_rejection if tracker is not None else None
    out.update(f.camera.summary())
    return out
