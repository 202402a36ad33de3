"""The summary JSON of one flight (DESIGN.md's contract): a pure function of values.

`flight_summary` takes the run's statistics (with the simulator truth already judged into them,
`TruthJudge.judge`), how the mission ended, the link's counters (`LinkFacts`) and the vehicle's last
state (`EndOfFlight`), and the camera's own summary keys; it reads no object of the flight.

`dry_run` (`aerograsp run --no-grasp`) follows the contract's keys: for a dry run `success` means the
route was flown to the landing (`done`) without an abort, `grasped` and `delivered` are false, and the
figures only a grasp can give (`DRY_RUN_NULL`: the payload's final error, the contact's force and
speed, the weighed mass) are null.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gcs.flightlog.summary import make_summary
from gcs.planner.abort import AbortKind
from gcs.planner.stats import RunStats

__all__ = ["DRY_RUN_NULL", "EndOfFlight", "LinkFacts", "flight_summary"]

# what a dry run cannot measure: it never touches or carries the payload
DRY_RUN_NULL = ("payload_final_error_m", "contact_force_mean_n", "contact_force_rms_error_n", "contact_force_max_n",
                "contact_speed_m_s", "payload_mass_estimate_kg")


@dataclass(frozen=True, slots=True)
class LinkFacts:
    """The link's counters at the end: frames dropped, frames of the vehicle that never arrived (its
    sequence-number gaps) and their share (None: the vehicle was never identified)."""

    messages_dropped: int
    messages_lost: int | None
    downlink_loss_fraction: float | None


@dataclass(frozen=True, slots=True)
class EndOfFlight:
    """The vehicle as last seen, and what its state tracker absorbed or rejected over the flight."""

    mode: str
    armed: bool
    estimator_resets: int  # the estimator's position resets the mission frame absorbed (ODOMETRY.reset_counter)
    telemetry_rejected: int  # implausible values dropped
    telemetry_last_rejection: str | None


def flight_summary(stats: RunStats, phases: list[dict[str, Any]], *, finished: bool, abort_reason: str | None,
                   abort_kind: AbortKind | None, wall_time_s: float, log_dir: Path, metrics_source: str,
                   link: LinkFacts | None, end: EndOfFlight | None, camera: Mapping[str, Any],
                   dry_run: bool = False, end_known: bool | None = None) -> dict[str, Any]:
    """The summary: the contract's keys (`make_summary`), then the flight's own (dry run, vehicle, link, camera).

    `end_known`: the vehicle was heard to the end (None: unless the abort is `link_lost`; a saturated
    radio is `link_lost` with the vehicle still heard, True)."""
    st = dataclasses.replace(stats, wall_time_s=wall_time_s,
                             messages_dropped=link.messages_dropped if link is not None else 0)
    out = make_summary(st, phases=phases, finished=finished, aborted_reason=abort_reason, log_dir=log_dir,
                       abort_kind=abort_kind, metrics_source=metrics_source)
    out["dry_run"] = dry_run
    if dry_run:  # the route flown to the landing is the whole of a dry run's success
        out.update(success=bool(finished and abort_reason is None), grasped=False, delivered=False)
        out.update(dict.fromkeys(DRY_RUN_NULL))
    # After a link loss the vehicle's state at the end is unknown (its failsafe acts unseen): null,
    # never the stale last-seen mode; that one is `last_seen_mode`.
    known = end if (abort_kind is not AbortKind.LINK_LOST if end_known is None else end_known) else None
    out["final_mode"] = known.mode if known is not None else None
    out["armed_at_end"] = known.armed if known is not None else None
    out["last_seen_mode"] = end.mode if end is not None else None
    out["messages_lost"] = link.messages_lost if link is not None else None
    out["downlink_loss_fraction"] = link.downlink_loss_fraction if link is not None else None
    out["estimator_resets"] = end.estimator_resets if end is not None else 0
    out["telemetry_rejected"] = end.telemetry_rejected if end is not None else 0
    out["telemetry_last_rejection"] = end.telemetry_last_rejection if end is not None else None
    out.update(camera)
    return out
