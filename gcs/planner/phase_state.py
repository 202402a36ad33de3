"""The runner's per-phase timers and counters, grouped by who owns them and when they reset.

Vehicle times [s]; `-inf` means "never", None "not yet in this phase".
  reset on every phase entry   LiftTimers, ReleaseTimers, LandTimers
  reset on a new flight leg    LegProgress (in `guidance.py`; entry to approach/transit/return,
                               not when a FunnelLeft sends descend back to approach)
  reset on a grasp retry       GraspAttempt
  mission-long                 CommandPacing, Supervision
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gcs.autopilot import FlightMode
from gcs.force import PayloadWeigher

__all__ = ["CommandPacing", "GraspAttempt", "LandTimers", "LiftTimers", "ReleaseTimers", "Supervision"]

_NEVER = -math.inf


@dataclass(slots=True)
class CommandPacing:
    """When each discrete command was last sent: a re-send waits (never reset, so never bursts)."""

    mode_t: float = _NEVER
    arm_t: float = _NEVER
    land_t: float = _NEVER
    disarm_t: float = _NEVER


@dataclass(slots=True)
class Supervision:
    """Failsafe watch (did the autopilot leave external control?) and the phase-group clock."""

    external_seen: bool = False  # external control was granted once: a disarm now is a failsafe
    in_control: bool = False  # we commanded a mode or an arm: from now on an uncommanded mode is a yield
    armed_seen: bool = False
    last_mode: FlightMode = FlightMode.UNKNOWN
    commanded_modes: set[FlightMode] = field(default_factory=set)
    group_start_t: float = 0.0  # start of the current timeout group (e.g. approach + descend)
    clearance_next_t: float = _NEVER  # next 10 Hz clearance sample


@dataclass(slots=True)
class GraspAttempt:
    """One grasp attempt: the height at contact and whether the contact force has settled."""

    z_contact_m: float = math.nan
    settled: bool = False  # |f - f_ref| came within 10 %: from now on the force counts in the stats
    unloaded_since: float | None = None  # contact: the load cell under the contact threshold since
    descent_ref: tuple[float, float] | None = None  # force-mode approach: (t, z) of the last 3 cm of progress


@dataclass(slots=True)
class LiftTimers:
    """Lift: climbing until `hover_since`, then hovering at `hold_xy` and weighing."""

    hover_since: float | None = None
    hold_xy: tuple[float, float] = (math.nan, math.nan)
    weigher: PayloadWeigher | None = None


@dataclass(slots=True)
class ReleaseTimers:
    """Release: OPEN was sent at `opened_t`; hold `z_m` until the payload is let go."""

    opened_t: float | None = None
    z_m: float = math.nan


@dataclass(slots=True)
class LandTimers:
    """Land: on the ground (land detector) and still since."""

    still_since: float | None = None
