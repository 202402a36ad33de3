"""What the planner measures over a run for the summary (DESIGN.md's contract): `RunStats`.

The runner and its phase handlers fill it while they fly (sans-IO: they only see ticks); the truth
judge overwrites the figures only the simulator knows at the end (`gcs.flight.embedded.TruthJudge`);
`gcs.flightlog.summary.make_summary` turns it into the summary's JSON values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["RunStats"]


@dataclass
class RunStats:
    """Everything the summary needs, collected during and after the run."""

    grasped: bool = False
    released_xy_m: tuple[float, float] | None = None
    payload_final_xy_m: tuple[float, float] | None = None  # truth (simulator) if known
    dropoff_xy_m: tuple[float, float] = (0.0, 0.0)
    dropoff_radius_m: float = 0.5
    min_clearance_m: float = math.inf  # vehicle hull to obstacle surface
    collisions: int | None = None  # known only from simulator truth: null on a real vehicle, never 0
    contact_forces_n: list[float] = field(default_factory=list)  # over the settled force-control window
    contact_force_peak_n: float | None = None  # max over the whole contact (incl. the first transient)
    nominal_force_n: float = 2.0
    contact_speed_m_s: float | None = None
    landing_speed_m_s: float | None = None
    payload_mass_kg: float | None = None
    payload_prior_error_m: float | None = None
    payload_estimate_error_m: float | None = None
    first_detection_t_s: float | None = None
    mpc_solve_s: list[float] = field(default_factory=list)
    messages_dropped: int = 0
    mission_time_s: float = 0.0
    wall_time_s: float = 0.0
