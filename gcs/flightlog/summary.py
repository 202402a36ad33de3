"""The run summary (`summary.json`), exactly the keys of DESIGN.md's contract, in that order.

`RunStats` is filled by the mission runner while it flies (sans-IO: it only sees ticks) and by the
truth judge at the end (simulator only); the flight's summary (`gcs.flight.summary`) adds the wall
time and the link's counters; `make_summary` turns it into the JSON object. Values that a run cannot know (e.g. the payload's true position on a real vehicle) are null.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from gcs.planner.abort import ABORT_KINDS, AbortKind
from gcs.planner.stats import RunStats

__all__ = ["ABORT_KINDS", "METRICS_SOURCES", "SUMMARY_KEYS", "RunStats", "make_summary", "percentiles_ms", "write_summary"]

SUMMARY_KEYS: tuple[str, ...] = (
    "success", "grasped", "delivered", "aborted_reason", "abort_kind", "phases", "mission_time_s", "wall_time_s",
    "payload_final_error_m", "min_obstacle_clearance_m", "collisions", "contact_force_mean_n",
    "contact_force_rms_error_n", "contact_force_max_n", "contact_speed_m_s", "landing_speed_m_s",
    "payload_mass_estimate_kg", "payload_prior_error_m", "payload_estimate_error_m",
    "first_detection_t_s", "mpc_solve_ms", "messages_dropped", "log_dir", "metrics_source",
)
METRICS_SOURCES = ("simulator_truth", "vehicle_estimate")


def _r(v: float | None, nd: int = 4) -> float | None:
    if v is None or not math.isfinite(v):
        return None
    return round(float(v), nd)


def percentiles_ms(samples_s: list[float]) -> dict[str, float | None]:
    """p50, p99 and max of solve times, in milliseconds."""
    if not samples_s:
        return {"p50": None, "p99": None, "max": None}
    a = np.asarray(samples_s, dtype=float) * 1e3
    return {"p50": _r(float(np.percentile(a, 50)), 3), "p99": _r(float(np.percentile(a, 99)), 3),
            "max": _r(float(a.max()), 3)}


def make_summary(stats: RunStats, *, phases: list[dict[str, Any]], finished: bool,
                 aborted_reason: str | None, log_dir: Path | str | None,
                 include_wall_time: bool = True, abort_kind: AbortKind | None = None,
                 metrics_source: str = "vehicle_estimate") -> dict[str, Any]:
    """Build the summary object (DESIGN.md contract). `finished` = the FSM reached `done`.

    `metrics_source` says where `delivered`, `payload_final_error_m`, `min_obstacle_clearance_m` and
    `collisions` come from: `simulator_truth` when the composition root provided the simulator's
    truth, else `vehicle_estimate` (the release point and clearance from telemetry; collisions null).
    """
    if metrics_source not in METRICS_SOURCES:
        msg = f"metrics_source {metrics_source!r} is not one of {METRICS_SOURCES}"
        raise ValueError(msg)
    if aborted_reason is not None and abort_kind is None:
        abort_kind = AbortKind.INTERNAL_ERROR  # an abort nobody classified is ours
    final = stats.payload_final_xy_m or stats.released_xy_m
    error = None
    if final is not None and stats.released_xy_m is not None:
        error = math.dist(final, stats.dropoff_xy_m)
    delivered = error is not None and error <= stats.dropoff_radius_m
    if stats.collisions and aborted_reason is None:  # touching an obstacle is a failure of its own (issue 27)
        clearance = (f", min clearance {stats.min_clearance_m:.3f} m"
                     if math.isfinite(stats.min_clearance_m) else "")
        aborted_reason = (f"the vehicle touched an obstacle ({stats.collisions} contact"
                          f"{'s' if stats.collisions != 1 else ''}{clearance}; the simulator's judge)")
        abort_kind = AbortKind.COLLISION
    f = np.asarray(stats.contact_forces_n, dtype=float)
    out: dict[str, Any] = {
        "success": bool(finished and delivered and aborted_reason is None),
        "grasped": stats.grasped,
        "delivered": delivered,
        "aborted_reason": aborted_reason,
        "abort_kind": abort_kind if aborted_reason is not None else None,
        "phases": phases,
        "mission_time_s": _r(stats.mission_time_s, 3),
        "wall_time_s": _r(stats.wall_time_s, 3) if include_wall_time else None,
        "payload_final_error_m": _r(error),
        "min_obstacle_clearance_m": _r(stats.min_clearance_m),
        "collisions": int(stats.collisions) if stats.collisions is not None else None,
        "contact_force_mean_n": _r(float(f.mean())) if f.size else None,
        "contact_force_rms_error_n": _r(float(np.sqrt(np.mean((f - stats.nominal_force_n) ** 2))))
        if f.size else None,
        "contact_force_max_n": _r(max(float(f.max()) if f.size else -math.inf,
                                      stats.contact_force_peak_n if stats.contact_force_peak_n is not None
                                      else -math.inf)),
        "contact_speed_m_s": _r(stats.contact_speed_m_s),
        "landing_speed_m_s": _r(stats.landing_speed_m_s),
        "payload_mass_estimate_kg": _r(stats.payload_mass_kg),
        "payload_prior_error_m": _r(stats.payload_prior_error_m),
        "payload_estimate_error_m": _r(stats.payload_estimate_error_m),
        "first_detection_t_s": _r(stats.first_detection_t_s, 3),
        "mpc_solve_ms": percentiles_ms(stats.mpc_solve_s),
        "messages_dropped": int(stats.messages_dropped),
        "log_dir": str(log_dir) if log_dir is not None else None,
        "metrics_source": metrics_source,
    }
    if tuple(out) != SUMMARY_KEYS:  # the contract's order, kept in one place
        msg = f"summary keys drifted from the contract: {tuple(out)}"
        raise RuntimeError(msg)
    return out


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write the summary as indented JSON (NaN never appears: unknowns are null)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_finite(summary), indent=2, allow_nan=False) + "\n", encoding="utf-8")


def _finite(v: Any) -> Any:
    """Non-finite floats anywhere (extra keys added by the app) become null: a summary is always written."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    return v
