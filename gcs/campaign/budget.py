"""The default `--run-timeout`: a run's own time budget, from the limits in its mission's `timeouts:`.

The planner aborts any phase group that overruns its limit (`gcs.planner.watch`), so a flight that
goes through every phase at its limit still ends within the sum below, in vehicle seconds:

    preflight + takeoff
    + grasp.max_attempts x (approach + search_s + search_budget_s + 3 x contact_s)
    + 2 x transit_s + land_s

(a retry flies the approach again; contact_s bounds CONTACT, CLOSE and LIFT each; transit_s bounds
lift->release and release->home). Lockstep flies several times faster than real time, so taken as
wall seconds this bounds a healthy flight with a wide margin: one still flying after it is stuck.
`START_UP_S` covers the process start (imports, the MPC build on a cold cache, the simulator's boot).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from gcs.mission.schema import Grasp, Timeouts

__all__ = ["START_UP_S", "describe_timeouts", "flight_budget_s", "run_timeout_s"]

START_UP_S = 60.0


def flight_budget_s(mission: Mapping[str, Any]) -> float:
    """The sum of the phase limits of a mission mapping (absent sections at their defaults) [s]."""
    to = Timeouts.model_validate(mission.get("timeouts") or {})
    attempts = Grasp.model_validate(mission.get("grasp") or {}).max_attempts
    per_attempt = to.approach_s + to.search_s + to.search_budget_s + 3.0 * to.contact_s
    return to.preflight_s + to.takeoff_s + attempts * per_attempt + 2.0 * to.transit_s + to.land_s


def run_timeout_s(mission: Mapping[str, Any]) -> float:
    """The wall seconds after which a campaign kills this run: its budget plus the start-up allowance."""
    return flight_budget_s(mission) + START_UP_S


def describe_timeouts(timeouts_s: Iterable[float], explicit: bool) -> str:
    """The closing line's words for the time-outs the runs were given."""
    values = sorted(set(timeouts_s))
    if not values:
        return "run time-out: no run flown"
    span = f"{values[0]:.0f} s" if len(values) == 1 else f"{values[0]:.0f}-{values[-1]:.0f} s (per run)"
    if explicit:
        return f"run time-out: {span} (--run-timeout)"
    return (f"run time-out: {span} (the mission's time budget, taken at real time, + {START_UP_S:.0f} s "
            "start-up; --run-timeout overrides)")
