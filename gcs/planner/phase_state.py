"""The planner's state, grouped by who owns it and when it resets (each a small mutable dataclass).

Vehicle times [s]; `-inf` means "never", None "not yet in this phase".
  reset on every phase entry   PhaseTimers (LiftTimers, ReleaseTimers, LandTimers), by the runner
  reset on a new flight leg    LegProgress (in `guidance.py`; entry to approach/transit/return,
                               not when a FunnelLeft sends descend back to approach)
  reset on leaving the funnel  DescentState's look hover (`leave`), by the descend/contact handlers
  reset on a grasp retry       GraspAttempt (`retry`), by the lift handler
  mission-long                 ControlMode, CommandPacing, Supervision, DryRunState (a dry run only)
The runner owns the objects and hands them to the phase handlers in a context
(`gcs.planner.context`); a handler changes their fields, never replaces them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from aerocommon.types import Vec3
from gcs.autopilot import FlightMode
from gcs.force import ForceCommand, PayloadWeigher
from gcs.planner.attribution import Attribution
from gcs.planner.sway import SwayMeter

__all__ = ["CommandPacing", "ControlMode", "DescentState", "DryLook", "DryRunState", "GraspAttempt", "LandTimers",
           "LiftTimers", "LookPoint", "PhaseTimers", "ReleaseTimers", "Supervision"]

_NEVER = -math.inf


@dataclass(slots=True)
class ControlMode:
    """The paper's mode switch zeta (0: trajectory mode, MPC; 1: force mode) and the newest force
    command (for the signal table)."""

    zeta: int = 0
    force_cmd: ForceCommand | None = None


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
    # who changed the mode, from the link's evidence (gcs.flight.event_log.FlightEvents); None: the mode decides
    attribute: Callable[[str, bool], Attribution | None] | None = None


@dataclass(slots=True)
class LookPoint:
    """Where the look hover takes its fresh camera fix, and when the vehicle got there (NaN: not yet)."""

    x_m: float
    y_m: float
    arrived_t_s: float = math.nan


@dataclass(slots=True)
class DescentState:
    """The hover before the final descent: the tare hover's start, the look point and the fix it gave."""

    hover_t_s: float | None = None  # start of the tare hover before the final descent
    look: LookPoint | None = None  # hover point for a fresh camera fix (None: no look, or it is done)
    look_fix: Vec3 | None = None  # the payload as the look saw it
    estimate_at_contact_m: Vec3 | None = None  # the camera estimate force mode started on (summary)
    sway: SwayMeter = field(default_factory=SwayMeter)  # the hover's xy hold error (issue 27)
    sway_on: bool = False  # the vehicle has reached the current hold point: its error is sway now
    short_since_t_s: float | None = None  # over the payload, the sway margin not kept since (waiting for a lull)
    engage_xy: tuple[float, float] | None = None  # where the hover ended: the final descent holds it
    inside_since_t_s: float | None = None  # in the engage window since (the dwell)
    hold_xy: tuple[float, float] | None = None  # the hover's hold point over the payload (slewed, `sway.slewed`)
    hold_t_s: float | None = None  # when it was last moved

    def leave(self) -> None:
        """Out of the funnel: the next descent hovers again, with a fresh look."""
        self.hover_t_s, self.look, self.look_fix = None, None, None
        self.sway.reset()
        self.sway_on, self.short_since_t_s, self.engage_xy, self.inside_since_t_s = False, None, None, None
        self.hold_xy, self.hold_t_s = None, None


@dataclass(frozen=True, slots=True)
class DryLook:
    """Where the dry run's look hover is (ENU [m], heading [rad]) and whether a camera fix placed it."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    confirmed: bool  # computed on the camera's confirmed estimate (else on the mission's prior)


@dataclass(slots=True)
class DryRunState:
    """The dry run's look hover and its hover over the drop-off (`phases/dry_run.py`); each phase is
    flown once, so nothing resets it."""

    look: DryLook | None = None
    near_t_s: float | None = None  # within the final, vertical part of the way to the look point since
    arrived_t_s: float | None = None  # at the look point (position, height, heading, still) since
    climb_xy: tuple[float, float] | None = None  # transit: climbing straight up from the look hover, here
    climbed: bool = False  # transit: at cruise altitude
    over_dropoff_t_s: float | None = None  # over the drop-off centre, still, since


@dataclass(slots=True)
class GraspAttempt:
    """One grasp attempt (`number` from 1): the height at contact and whether the contact force has settled."""

    number: int = 1
    z_contact_m: float = math.nan
    settled: bool = False  # |f - f_ref| came within 10 %: from now on the force counts in the stats
    unloaded_since: float | None = None  # contact: the load cell under the contact threshold since
    descent_ref: tuple[float, float] | None = None  # force-mode approach: (t, z) of the last 3 cm of progress

    def retry(self) -> None:
        """The next attempt: its number up, everything else as new."""
        fresh = GraspAttempt(number=self.number + 1)
        self.number, self.z_contact_m, self.settled = fresh.number, fresh.z_contact_m, fresh.settled
        self.unloaded_since, self.descent_ref = fresh.unloaded_since, fresh.descent_ref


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


@dataclass(slots=True)
class PhaseTimers:
    """The timers that every phase entry resets (`reset`, by the runner)."""

    lift: LiftTimers = field(default_factory=LiftTimers)
    release: ReleaseTimers = field(default_factory=ReleaseTimers)
    landing: LandTimers = field(default_factory=LandTimers)

    def reset(self) -> None:
        self.lift, self.release, self.landing = LiftTimers(), ReleaseTimers(), LandTimers()
